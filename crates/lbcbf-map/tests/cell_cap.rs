//! A map too large for `MarginSettings::max_cells` is refused before its
//! distance field is allocated, checked with a counting global allocator.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use lbcbf_grid::{GridError, MarginSettings};
use lbcbf_lyapunov::RoverClf;
use lbcbf_map::{Cell, MapError, MapSettings, OccupancyGrid, margin_map};

struct Counting;

static BYTES: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator, only counting bytes.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        BYTES.fetch_add(layout.size(), Ordering::SeqCst);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        BYTES.fetch_add(new_size, Ordering::SeqCst);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn a_map_over_the_cell_cap_is_refused_before_its_field_is_allocated() {
    // 2000 x 2000 free cells: its distance field alone is 4 M entries
    let (w, h) = (2000, 2000);
    let grid = OccupancyGrid::new(w, h, 0.05, [0.0, 0.0], vec![Cell::Free; w * h]).unwrap();
    let clf = RoverClf::new(Default::default()).unwrap();
    let margin = MarginSettings {
        b: 0.1,
        max_cells: 10_000,
        ..Default::default()
    };
    let before = BYTES.load(Ordering::SeqCst);
    let result = margin_map(&grid, &clf, 0.2, &MapSettings::default(), margin);
    let spent = BYTES.load(Ordering::SeqCst) - before;
    assert!(
        matches!(
            result,
            Err(MapError::Grid(GridError::TooManyCells { limit: 10_000, cells })) if cells > 3_900_000
        ),
        "{result:?}"
    );
    assert!(
        spent < 64 * 1024,
        "{spent} bytes allocated before the refusal"
    );
}
