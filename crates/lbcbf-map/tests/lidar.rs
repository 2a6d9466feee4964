//! The simulated LiDAR against a brute force over every cell (the ray's
//! entry into each obstacle square), and
//! people as disks.

use lbcbf_map::{Cell, Disk, Lidar, LidarSettings, OccupancyGrid};
use nalgebra::Vector2;
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn map(seed: u64) -> OccupancyGrid {
    let (w, h) = (40, 30);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut cells = vec![Cell::Free; w * h];
    for c in cells.iter_mut() {
        let s: u64 = rng.random();
        if s.is_multiple_of(17) {
            *c = Cell::Occupied;
        } else if s.is_multiple_of(53) {
            *c = Cell::Unknown;
        }
    }
    OccupancyGrid::new(w, h, 0.1, [-1.0, 2.0], cells).unwrap()
}

/// The entry `t >= 0` of the ray `p + t d` into the box `[lo, hi]` (slab
/// method), `inf` when it misses.
fn ray_box(p: &Vector2<f64>, d: &Vector2<f64>, lo: &Vector2<f64>, hi: &Vector2<f64>) -> f64 {
    let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
    for k in 0..2 {
        if d[k] == 0.0 {
            if p[k] < lo[k] || p[k] > hi[k] {
                return f64::INFINITY;
            }
            continue;
        }
        let (a, b) = ((lo[k] - p[k]) / d[k], (hi[k] - p[k]) / d[k]);
        t0 = t0.max(a.min(b));
        t1 = t1.min(a.max(b));
    }
    if t0 <= t1 { t0 } else { f64::INFINITY }
}

/// The first obstacle cell along the beam by brute force over every cell
/// (the slab test against each closed square); `inf` if the ray leaves the
/// map or passes `max` first.
fn brute(grid: &OccupancyGrid, p: &Vector2<f64>, a: f64, max: f64) -> f64 {
    let d = Vector2::new(a.cos(), a.sin());
    let res = grid.resolution();
    let mut best = f64::INFINITY;
    for j in 0..grid.height() {
        for i in 0..grid.width() {
            if grid.blocked(i, j, true) {
                let lo = grid.origin() + Vector2::new(i as f64, j as f64) * res;
                best = best.min(ray_box(p, &d, &lo, &(lo + Vector2::new(res, res))));
            }
        }
    }
    // where the ray leaves the map (the exit of the map's box)
    let (o, hi) = (grid.origin(), grid.upper());
    let exit = (0..2)
        .map(|k| {
            if d[k] > 0.0 {
                (hi[k] - p[k]) / d[k]
            } else if d[k] < 0.0 {
                (o[k] - p[k]) / d[k]
            } else {
                f64::INFINITY
            }
        })
        .fold(f64::INFINITY, f64::min);
    if best <= max && best <= exit {
        best
    } else {
        f64::INFINITY
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 32,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x0008_0003),
        ..ProptestConfig::default()
    })]

    #[test]
    fn ranges_match_a_brute_force_over_the_cells(seed in any::<u64>(), px in 0.1f64..3.9, py in 0.1f64..2.9, heading in -4.0f64..4.0) {
        let grid = map(seed);
        let p = Vector2::new(-1.0 + px, 2.0 + py);
        let settings = LidarSettings { beams: 36, range_std: 0.0, max_range: 2.5, ..Default::default() };
        let mut lidar = Lidar::new(settings).unwrap();
        let ranges = lidar.scan(&grid, true, &p, heading, &[], &mut || 0.0).to_vec();
        for (k, r) in ranges.iter().enumerate() {
            let b = brute(&grid, &p, heading + lidar.beam_angle(k), 2.5);
            if b.is_finite() && r.is_finite() {
                prop_assert!((r - b).abs() <= 1e-9, "beam {k}: cast {r} vs brute force {b}");
            } else {
                prop_assert!(r.is_finite() == b.is_finite(), "beam {k}: cast {r} vs brute force {b}");
            }
        }
        // every return is a point on a blocked cell's boundary
        for h in lidar.hits() {
            prop_assert!(grid.clearance(h, 0.01, true) <= 1e-9, "hit {h:?} not on an obstacle");
        }
    }
}

#[test]
fn people_are_seen_and_noise_is_applied() {
    let grid = OccupancyGrid::new(60, 60, 0.1, [0.0, 0.0], vec![Cell::Free; 3600]).unwrap();
    let p = Vector2::new(3.0, 3.0);
    let person = Disk {
        centre: Vector2::new(4.0, 3.0),
        radius: 0.25,
    };
    let mut lidar = Lidar::new(LidarSettings {
        beams: 4,
        range_std: 0.0,
        ..Default::default()
    })
    .unwrap();
    let r = lidar
        .scan(&grid, true, &p, 0.0, &[person], &mut || 0.0)
        .to_vec();
    // beam angles -pi, -pi/2, 0, pi/2: the beam at 0 hits the person at 0.75
    let k0 = (0..4).find(|&k| lidar.beam_angle(k).abs() < 1e-12).unwrap();
    assert!((r[k0] - 0.75).abs() < 1e-12, "{r:?}");
    assert!(
        r.iter()
            .enumerate()
            .all(|(k, v)| k == k0 || v.is_infinite()),
        "free space returns nothing within 6 m: {r:?}"
    );
    let mut lidar = Lidar::new(LidarSettings {
        beams: 4,
        range_std: 0.1,
        ..Default::default()
    })
    .unwrap();
    let r = lidar
        .scan(&grid, true, &p, 0.0, &[person], &mut || 1.0)
        .to_vec();
    assert!((r[k0] - 0.85).abs() < 1e-12);
    for bad in [
        LidarSettings {
            beams: 0,
            ..Default::default()
        },
        LidarSettings {
            fov: 7.0,
            ..Default::default()
        },
        LidarSettings {
            max_range: f64::NAN,
            ..Default::default()
        },
        LidarSettings {
            range_std: -1.0,
            ..Default::default()
        },
        LidarSettings {
            rate_hz: 0.5,
            ..Default::default()
        },
    ] {
        assert!(Lidar::new(bad).is_err());
    }
}
