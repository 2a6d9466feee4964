//! The filter on an occupancy map keeps the rover off every obstacle cell:
//! maps generated here (seeded rooms with posts and unknown patches, a
//! corridor), the sampled-data filter at 50 Hz; the robot disk's clearance
//! by brute force over the cells, `h` between samples.

use lbcbf::geometry::{Boundary, World};
use lbcbf::map::{Cell, MapSettings, OccupancyGrid, free_world, margin_map, window_map};
use lbcbf::sim::SimError;
use lbcbf::sim::scenario::{
    FamilySettings, Navigation, RunOutput, Window, multirotor_model, navigate_multirotor,
    navigate_rover, rover_hw_model,
};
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

/// The rover from `start` straight at `goal` on `grid` with the filter on
/// `map` (and the rolling window, if any) at 50 Hz; checks the safety
/// claims and returns the run.
fn drive(
    grid: &OccupancyGrid,
    map: lbcbf::grid::MarginMap,
    bounds: (Vector2<f64>, Vector2<f64>),
    ends: (Vector2<f64>, Vector2<f64>),
    horizon: f64,
    window: Option<Window<'_>>,
) -> RunOutput {
    drive_with(
        grid,
        map,
        bounds,
        ends,
        horizon,
        window,
        (navigate_rover, 50.0),
    )
}

/// A navigation run of one model at a rate.
type Navigate = (
    for<'a, 'w> fn(Navigation<'a, 'w>) -> Result<RunOutput, SimError>,
    f64,
);

/// [`drive`] with the model's navigation and the controller rate given.
fn drive_with(
    grid: &OccupancyGrid,
    map: lbcbf::grid::MarginMap,
    bounds: (Vector2<f64>, Vector2<f64>),
    (start, goal): (Vector2<f64>, Vector2<f64>),
    horizon: f64,
    window: Option<Window<'_>>,
    (navigate, rate_hz): Navigate,
) -> RunOutput {
    let r = 0.15;
    let (lo, hi) = bounds;
    let endpoints = (Some([start.x, start.y]), Some([goal.x, goal.y]));
    let world = World::new(
        [lo.x, lo.y],
        [hi.x, hi.y],
        Vec::new(),
        r,
        endpoints.0,
        endpoints.1,
        Boundary::Walls,
    )
    .unwrap();
    let truth = grid.clone();
    let clearance =
        move |_t: f64, p: &Vector2<f64>| truth.clearance(p, r + 1.0, true).min(r + 1.0) - r;
    let run = navigate(Navigation {
        world,
        map,
        offline_ms: 0.0,
        path: vec![start, goal],
        theta0: 0.0,
        horizon,
        rate_hz,
        clearance: &clearance,
        settings: serde_json::json!({}),
        window,
        scan: None,
    })
    .unwrap();
    let m = &run.metrics;
    assert!(
        !m.collided && m.min_clearance >= 0.0,
        "clearance {}",
        m.min_clearance
    );
    assert_eq!(m.input_violations, 0);
    // the sampled-data guarantee (no delay, no lag): h >= 0 between samples
    assert!(
        run.filtered.dense_min_h >= 0.0,
        "h dipped to {}",
        run.filtered.dense_min_h
    );
    run
}

const R: f64 = 0.15;

#[test]
fn the_rover_never_touches_a_cell() {
    let (_, clf) = rover_hw_model().unwrap();
    let margin = FamilySettings::ROVER_HW.margin();
    let mut reached = 0;
    for seed in 0..6u64 {
        let grid = room(seed);
        let (_, map) = margin_map(&grid, &clf, R, &MapSettings::default(), margin).unwrap();
        let (lo, hi) = free_world(&grid, R, true).unwrap().bounds();
        // from the left wall to the right one, straight through the posts
        let mid = 0.5 * (lo.y + hi.y);
        let ends = (Vector2::new(lo.x + 0.4, mid), Vector2::new(hi.x - 0.4, mid));
        let run = drive(&grid, map, (lo, hi), ends, 40.0, None);
        // it moved (the filter does not just hold the robot at the start)
        let last = run.filtered.samples.last().unwrap();
        assert!(
            last.x[0] - ends.0.x > 0.3,
            "seed {seed}: stayed at {:?}",
            &last.x[..2]
        );
        reached += usize::from(run.metrics.goal_reached);
    }
    println!(
        "goal reached in {reached} of 6 rooms (a straight path blocked by a post ends in front of it)"
    );
}

/// The planar multirotor (the map's `y` as height) through the same rooms
/// at 200 Hz: no cell touched, `h >= 0` between samples, and it moves.
#[test]
fn the_multirotor_never_touches_a_cell() {
    let (_, clf, _) = multirotor_model().unwrap();
    let margin = FamilySettings::MULTIROTOR.margin();
    for seed in 0..3u64 {
        let grid = room(seed);
        let (_, map) = margin_map(&grid, &clf, R, &MapSettings::default(), margin).unwrap();
        let (lo, hi) = free_world(&grid, R, true).unwrap().bounds();
        let mid = 0.5 * (lo.y + hi.y);
        let ends = (Vector2::new(lo.x + 0.4, mid), Vector2::new(hi.x - 0.4, mid));
        let run = drive_with(
            &grid,
            map,
            (lo, hi),
            ends,
            30.0,
            None,
            (navigate_multirotor, 200.0),
        );
        let last = run.filtered.samples.last().unwrap();
        println!(
            "seed {seed}: goal {:?}, min clearance {:.3} m, at ({:.2}, {:.2})",
            run.metrics.goal_time, run.metrics.min_clearance, last.x[0], last.x[2]
        );
        assert!(
            last.x[0] - ends.0.x > 0.3,
            "seed {seed}: stayed near the start"
        );
    }
}

/// The rolling window: a 12 m corridor with posts, a 3 m window re-centred
/// every 0.75 m. The rover crosses several windows; every swap happens
/// where the state is in the new window's C, so h >= 0 between samples
/// throughout and no cell is touched.
#[test]
fn the_rolling_window_keeps_the_guarantee_across_recentres() {
    let (w, h) = (240, 50);
    let mut cells = vec![Cell::Free; w * h];
    for j in 0..h {
        for i in 0..w {
            let wall = i == 0 || j == 0 || i == w - 1 || j == h - 1;
            // posts every 2 m, alternating sides, 1 m of corridor between
            let side = if (i / 40) % 2 == 0 { j < 18 } else { j >= 32 };
            if wall || ((i % 40) >= 18 && (i % 40) < 22 && side) {
                cells[j * w + i] = Cell::Occupied;
            }
        }
    }
    let grid = OccupancyGrid::new(w, h, 0.05, [0.0, 0.0], cells).unwrap();
    let (_, clf) = rover_hw_model().unwrap();
    let margin = FamilySettings::ROVER_HW.margin();
    let settings = MapSettings::default();
    let (start, goal) = (Vector2::new(0.5, 1.25), Vector2::new(11.5, 1.25));
    let (_, map) = window_map(&grid, &clf, R, &start, 3.0, &settings, margin).unwrap();
    let mut rebuild = |p: &Vector2<f64>| {
        window_map(&grid, &clf, R, p, 3.0, &settings, margin)
            .ok()
            .map(|(_, m)| m)
    };
    let window = Window {
        centre: start,
        recentre: 0.75,
        period: 0.1,
        rebuild: &mut rebuild,
    };
    let bounds = (Vector2::new(0.0, 0.0), Vector2::new(12.0, 2.5));
    let run = drive(&grid, map, bounds, (start, goal), 90.0, Some(window));
    let m = &run.metrics;
    let last = run.filtered.samples.last().unwrap();
    println!(
        "window: {} re-centres offered, the rover got to x = {:.2} (goal reached: {})",
        m.map_update_ms.count, last.x[0], m.goal_reached
    );
    assert!(
        m.map_update_ms.count >= 4,
        "too few re-centres: {}",
        m.map_update_ms.count
    );
    assert!(
        last.x[0] > 3.5,
        "the rover must cross windows (x = {})",
        last.x[0]
    );
}
