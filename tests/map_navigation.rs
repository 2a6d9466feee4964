//! The filter on an occupancy map keeps the rover off every obstacle cell:
//! seeded random maps generated here (rooms with posts and unknown
//! patches), a straight-line path that runs through the obstacles, the
//! sampled-data filter at 50 Hz; the robot disk's clearance by brute force
//! over the cells, `h` between samples.

use lbcbf::geometry::{Boundary, World};
use lbcbf::grid::MarginSettings;
use lbcbf::map::{Cell, MapSettings, OccupancyGrid, free_world, margin_map};
use lbcbf::sim::scenario::{FamilySettings, Navigation, navigate_rover, rover_hw_model};
use nalgebra::Vector2;

/// A 4 m x 3 m room at 0.05 m: walls one cell thick, square posts and an
/// unknown patch placed by the seed.
fn room(seed: u64) -> OccupancyGrid {
    let (w, h) = (80, 60);
    let mut s = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut next = move |n: usize| {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s % n as u64) as usize
    };
    let mut cells = vec![Cell::Free; w * h];
    for j in 0..h {
        for i in 0..w {
            if i == 0 || j == 0 || i == w - 1 || j == h - 1 {
                cells[j * w + i] = Cell::Occupied;
            }
        }
    }
    for k in 0..5 {
        let (ci, cj, side) = (20 + next(40), 12 + next(36), 3 + next(5));
        let kind = if k == 4 {
            Cell::Unknown
        } else {
            Cell::Occupied
        };
        for j in cj..(cj + side).min(h - 1) {
            for i in ci..(ci + side).min(w - 1) {
                cells[j * w + i] = kind;
            }
        }
    }
    OccupancyGrid::new(w, h, 0.05, [-1.0, 0.5], cells).unwrap()
}

#[test]
fn the_rover_never_touches_a_cell() {
    let (_, clf) = rover_hw_model().unwrap();
    let margin = MarginSettings {
        ..FamilySettings::ROVER_HW.margin()
    };
    let r = 0.15;
    let mut reached = 0;
    for seed in 0..6u64 {
        let grid = room(seed);
        let (_, map) = margin_map(&grid, &clf, r, &MapSettings::default(), margin).unwrap();
        let world = free_world(&grid, r, true).unwrap();
        let (lo, hi) = world.bounds();
        // from the left wall to the right one, straight through the posts
        let (start, goal) = (
            Vector2::new(lo.x + 0.4, 0.5 * (lo.y + hi.y)),
            Vector2::new(hi.x - 0.4, 0.5 * (lo.y + hi.y)),
        );
        let world = World::new(
            [lo.x, lo.y],
            [hi.x, hi.y],
            Vec::new(),
            r,
            Some([start.x, start.y]),
            Some([goal.x, goal.y]),
            Boundary::Walls,
        )
        .unwrap();
        let truth = grid.clone();
        let clearance = move |p: &Vector2<f64>| truth.clearance(p, r + 1.0, true).min(r + 1.0) - r;
        let run = navigate_rover(Navigation {
            world,
            map,
            offline_ms: 0.0,
            path: vec![start, goal],
            theta0: 0.0,
            horizon: 40.0,
            rate_hz: 50.0,
            clearance: &clearance,
            settings: serde_json::json!({ "seed": seed }),
        })
        .unwrap();
        let m = &run.metrics;
        if let Some(bad) = run.filtered.samples.iter().find(|s| s.clearance < 0.0) {
            eprintln!(
                "seed {seed}: first contact at t = {} x = {:?} h = {} (start {:?}) fallbacks {} guaranteed {} dense {}",
                bad.t,
                bad.x,
                bad.h_max,
                run.filtered.samples[0].x,
                m.fallbacks,
                m.guaranteed_fraction,
                run.filtered.dense_min_h
            );
            for smp in run
                .filtered
                .samples
                .iter()
                .filter(|s| (s.t - bad.t).abs() < 0.3)
            {
                eprintln!(
                    "  t {:.3} x {:.4?} u {:.4?} uref {:.3?} h_active {:.3e} h_max {:.3e} q {:?} clr {:.4}",
                    smp.t,
                    smp.x,
                    smp.u,
                    smp.u_ref,
                    smp.h_active,
                    smp.h_max,
                    smp.q_active,
                    smp.clearance
                );
            }
        }
        assert!(
            !m.collided && m.min_clearance >= 0.0,
            "seed {seed}: clearance {}",
            m.min_clearance
        );
        assert_eq!(m.input_violations, 0, "seed {seed}");
        // the sampled-data guarantee (no delay, no lag): h >= 0 between samples
        assert!(
            run.filtered.dense_min_h >= 0.0,
            "seed {seed}: h dipped to {}",
            run.filtered.dense_min_h
        );
        // it moved (the filter does not just stop the robot at the start)
        let last = run.filtered.samples.last().unwrap();
        assert!(
            last.x[0] - start.x > 0.3,
            "seed {seed}: stayed at {:?}",
            &last.x[..2]
        );
        reached += usize::from(m.goal_reached);
    }
    println!(
        "goal reached in {reached} of 6 rooms (a straight path blocked by a post ends in front of it)"
    );
}
