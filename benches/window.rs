//! Re-centring a rolling window on a warehouse-sized map: a synthetic 30 m
//! x 50 m map at 0.03 m (1000 x 1667 cells, rows of shelves), an 8 m window
//! of the rover-hw CLF. The one-shot `window_map` (the window's own
//! distance transform, the baseline of the same run) against
//! `RollingWindow::at` (the whole map's field, computed once), hot and
//! after an idle pause.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use lbcbf::map::{Cell, MapSettings, OccupancyGrid, RollingWindow, window_map};
use lbcbf::sim::scenario::{FamilySettings, rover_hw_model};
use nalgebra::Vector2;

/// Walls, and shelves 0.6 m deep every 3 m with an aisle across the middle.
fn warehouse() -> OccupancyGrid {
    let (w, h) = (1000, 1667);
    let mut cells = vec![Cell::Free; w * h];
    for j in 0..h {
        for i in 0..w {
            let wall = i == 0 || j == 0 || i == w - 1 || j == h - 1;
            let shelf =
                j % 100 < 20 && j > 50 && j < h - 50 && (i > 60 && i < 460 || i > 540 && i < 940);
            if wall || shelf {
                cells[j * w + i] = Cell::Occupied;
            }
        }
    }
    OccupancyGrid::new(w, h, 0.03, [-15.0, -25.0], cells).unwrap()
}

fn bench(c: &mut Criterion) {
    let grid = warehouse();
    let (_, clf) = rover_hw_model().unwrap();
    let margin = FamilySettings::ROVER_HW.margin();
    let settings = MapSettings::default();
    let t = std::time::Instant::now();
    let rolling = RollingWindow::new(grid.clone(), &clf, 0.2, 8.0, settings, margin).unwrap();
    println!(
        "the whole map's field (once, offline): {:.0} ms",
        t.elapsed().as_secs_f64() * 1e3
    );
    // centres along the middle aisle (a re-centre every 2 m)
    let centres: Vec<Vector2<f64>> = (0..10)
        .map(|k| Vector2::new(-10.0 + 2.0 * k as f64, 0.5))
        .collect();
    // `iter`: each map is dropped inside the timing, as on a robot, where
    // the window a swap retires is freed and its memory reused by the next
    // (`iter_with_large_drop` keeps a batch of maps alive, so every build
    // first touches fresh pages)
    let mut g = c.benchmark_group("window_recentre");
    let mut k = 0usize;
    g.bench_function("window_map (baseline)", |b| {
        b.iter(|| {
            k += 1;
            window_map(
                &grid,
                &clf,
                0.2,
                black_box(&centres[k % centres.len()]),
                8.0,
                &settings,
                margin,
            )
            .unwrap()
            .1
        })
    });
    g.bench_function("rolling_window_at", |b| {
        b.iter(|| {
            k += 1;
            rolling
                .at(&clf, black_box(&centres[k % centres.len()]))
                .unwrap()
                .1
        })
    });
    // the same after 3 ms idle (as between a robot's re-centres, or a
    // navigate run's): the pool's second worker sleeps and the caches go
    // cold, so this is the time a re-centre takes in practice
    g.bench_function("rolling_window_at after idle", |b| {
        b.iter_custom(|n| {
            let mut t = std::time::Duration::ZERO;
            for _ in 0..n {
                std::thread::sleep(std::time::Duration::from_millis(3));
                k += 1;
                let s = std::time::Instant::now();
                black_box(
                    rolling
                        .at(&clf, black_box(&centres[k % centres.len()]))
                        .unwrap(),
                );
                t += s.elapsed();
            }
            t
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
