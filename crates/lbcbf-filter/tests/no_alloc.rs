//! `SwitchingFilter::step` performs no heap allocation (exact backend),
//! checked with a counting global allocator.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use lbcbf_dynamics::{CartPole, Rover, RoverParams};
use lbcbf_filter::{
    Fallback, FilterSettings, LinearAlpha, ModelError, Selection, SwitchingFilter, TimingSettings,
};
use lbcbf_geometry::{Boundary, RandomDiskWorld, World};
use lbcbf_grid::{MarginMap, MarginSettings};
use lbcbf_lyapunov::{CareSettings, QuadraticClf, RoverClf, RoverClfParams};
use nalgebra::{SMatrix, Vector1, Vector2, Vector4};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator, only counting calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn step_does_not_allocate() {
    // rover hardware world, every selection rule
    let world = RandomDiskWorld::default().generate(1).unwrap();
    let clf = RoverClf::new(RoverClfParams {
        a_m: 0.18,
        ..Default::default()
    })
    .unwrap();
    let map = MarginMap::build(
        &world,
        &clf,
        0.02,
        MarginSettings {
            b: 0.1,
            ..Default::default()
        },
    )
    .unwrap();
    // the sampled-data filter too: prediction over a 20 ms delay with a
    // 50 ms lag, the lag-aware hold row, the slew box, moving obstacles
    let sampled = TimingSettings {
        slew: 0.5,
        ..TimingSettings::sampled(100.0, 0.02, 0.05)
    };
    // and a model-error bound, continuous and sampled
    let none = ModelError::NONE;
    let err = ModelError::new(&[0.0, 0.0, 0.05, 0.1]).unwrap();
    // and the braking fallback, and the braking look-ahead
    let (ascent, brake) = (Fallback::Ascent, Fallback::Brake);
    let looked = TimingSettings {
        lookahead: 0.27,
        ..sampled
    };
    for (selection, timing, obstacle_speed, model_error, fallback) in [
        (
            Selection::MaxH,
            TimingSettings::CONTINUOUS,
            0.0,
            none,
            ascent,
        ),
        (
            Selection::Hysteresis { eta: 0.01 },
            TimingSettings::CONTINUOUS,
            0.0,
            none,
            ascent,
        ),
        (
            Selection::LeastIntervention { window: 2 },
            TimingSettings::CONTINUOUS,
            0.0,
            none,
            ascent,
        ),
        (
            Selection::MaxH,
            TimingSettings::CONTINUOUS,
            0.0,
            err,
            ascent,
        ),
        (Selection::MaxH, sampled, 0.1, none, ascent),
        (Selection::MaxH, sampled, 0.1, err, ascent),
        (Selection::MaxH, sampled, 0.1, none, brake),
        (Selection::MaxH, looked, 0.1, none, ascent),
    ] {
        let settings = FilterSettings {
            alpha: LinearAlpha { gamma: 1.0 },
            delta_t: 0.0,
            selection,
            timing,
            obstacle_speed,
            fallback,
            ..Default::default()
        };
        let mut f = SwitchingFilter::new(
            Rover::new(RoverParams::HARDWARE).unwrap(),
            clf.clone(),
            map.clone(),
            settings,
        )
        .unwrap();
        f.set_model_error(model_error);
        let mut x = Vector4::new(0.5, 0.5, 0.1, 0.7);
        f.step(0.0, &x, &Vector2::new(0.18, 0.3)).unwrap();
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        for k in 1..2000 {
            let t = k as f64 * 0.01;
            if k % 10 == 0 {
                f.set_map_time(t).unwrap();
            }
            let out = f.step(t, &x, &Vector2::new(0.18, (t * 1.3).sin())).unwrap();
            x[0] += 0.01 * x[2] * x[3].cos();
            x[1] += 0.01 * x[2] * x[3].sin();
            x[2] += 0.01 * out.u[0];
            x[3] += 0.01 * out.u[1];
        }
        let after = ALLOCATIONS.load(Ordering::SeqCst);
        assert_eq!(
            after - before,
            0,
            "{selection:?}: {} allocations in 1999 steps",
            after - before
        );
    }

    // cart-pole (m = 1)
    let cp = CartPole::new(Default::default()).unwrap();
    let (clf, _) = QuadraticClf::from_lqr(
        &cp,
        &SMatrix::<f64, 4, 4>::identity(),
        &SMatrix::<f64, 1, 1>::identity(),
        &CareSettings::default(),
    )
    .unwrap();
    let track = World::new(
        [-3.0, -1.0],
        [3.0, 1.0],
        vec![],
        0.0,
        None,
        None,
        Boundary::WallsX,
    )
    .unwrap();
    let map = MarginMap::build(
        &track,
        &clf,
        0.01,
        MarginSettings {
            b: 0.5,
            ..Default::default()
        },
    )
    .unwrap();
    let settings = FilterSettings {
        alpha: LinearAlpha { gamma: 2.0 },
        delta_t: 0.01,
        ..Default::default()
    };
    let mut f = SwitchingFilter::new(cp, clf, map, settings).unwrap();
    let x = Vector4::new(0.5, 0.0, 0.5, 0.0);
    f.step(0.0, &x, &Vector1::new(2.0)).unwrap();
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    for k in 1..1000 {
        f.step(k as f64 * 0.001, &x, &Vector1::new(2.0)).unwrap();
    }
    assert_eq!(ALLOCATIONS.load(Ordering::SeqCst) - before, 0);
}
