//! A LiDAR scan into W(q): the 6 m window at 0.05 m of the rover-hw CLF
//! around a robot, 360 beams, three people the map does not hold; the scan
//! update (`MarginMap::set_scan`, two scans alternating as the people
//! move), the argmax right after it, and the baseline of the same run: W(q)
//! of the window built from scratch.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use lbcbf::grid::{ArgmaxIndex, MarginMap};
use lbcbf::map::{Cell, Disk, Lidar, LidarSettings, MapSettings, OccupancyGrid, margin_map};
use lbcbf::sim::scenario::{FamilySettings, rover_hw_model};
use nalgebra::{Vector2, Vector4};

/// A 6 m x 6 m room at 0.05 m with shelves.
fn room() -> OccupancyGrid {
    let n = 120;
    let mut cells = vec![Cell::Free; n * n];
    for j in 0..n {
        for i in 0..n {
            let wall = i == 0 || j == 0 || i == n - 1 || j == n - 1;
            let shelf = (20..100).contains(&i) && (j == 20 || j == 100)
                || (i == 20 && (40..80).contains(&j));
            if wall || shelf {
                cells[j * n + i] = Cell::Occupied;
            }
        }
    }
    OccupancyGrid::new(n, n, 0.05, [0.0, 0.0], cells).unwrap()
}

/// The returns of a scan from the robot that the map does not explain.
fn scan(
    lidar: &mut Lidar,
    grid: &OccupancyGrid,
    robot: &Vector2<f64>,
    shift: f64,
) -> Vec<Vector2<f64>> {
    let people: Vec<Disk> = [(1.8, 3.0), (4.2, 2.2), (3.6, 4.4)]
        .iter()
        .map(|&(x, y)| Disk {
            centre: Vector2::new(x + shift, y),
            radius: 0.25,
        })
        .collect();
    let mut z = 0.3f64;
    let mut normal = move || {
        z = (z * 7.3 + 0.1).fract();
        2.0 * z - 1.0
    };
    lidar.scan(grid, true, robot, 0.0, &people, &mut normal);
    lidar
        .hits()
        .iter()
        .copied()
        .filter(|h| grid.clearance(h, 0.1, true) > 0.1)
        .collect()
}

fn bench(c: &mut Criterion) {
    let grid = room();
    let (_, clf) = rover_hw_model().unwrap();
    let robot = Vector2::new(3.0, 3.0);
    let mut lidar = Lidar::new(LidarSettings::default()).unwrap();
    let rho = 3.0 * 0.01 + 0.025;
    let scans = [
        scan(&mut lidar, &grid, &robot, 0.0),
        scan(&mut lidar, &grid, &robot, 0.025),
    ];
    println!(
        "scan hits the map does not explain: {} and {} (of 360 beams)",
        scans[0].len(),
        scans[1].len()
    );
    let x = Vector4::new(robot.x, robot.y, 0.1, 0.3);
    for (name, index) in [
        ("branch_and_bound", ArgmaxIndex::BranchAndBound),
        ("hull", ArgmaxIndex::Hull),
    ] {
        let margin = lbcbf::grid::MarginSettings {
            argmax_index: index,
            ..FamilySettings::ROVER_HW.margin()
        };
        let build = || {
            margin_map(&grid, &clf, 0.2, &MapSettings::default(), margin)
                .unwrap()
                .1
        };
        let mut g = c.benchmark_group(format!("scan/{name}"));
        g.bench_function("window_build (baseline)", |b| b.iter_with_large_drop(build));
        let mut map: MarginMap = build();
        let mut k = 0usize;
        g.bench_function("scan_update", |b| {
            b.iter(|| {
                k += 1;
                map.set_scan(black_box(&scans[k % 2]), rho).unwrap()
            })
        });
        let mut hint = None;
        g.bench_function("argmax_after_scan", |b| {
            b.iter(|| {
                let a = map.argmax(&clf, black_box(&x), hint).unwrap();
                hint = Some(a.index);
                a.h
            })
        });
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
