//! The simulated LiDAR against a brute-force march along each beam, and
//! people as disks.

use lbcbf_map::{Cell, Disk, Lidar, LidarSettings, OccupancyGrid};
use nalgebra::Vector2;
use proptest::prelude::*;

fn map(seed: u64) -> OccupancyGrid {
    let (w, h) = (40, 30);
    let mut s = seed | 1;
    let mut cells = vec![Cell::Free; w * h];
    for c in cells.iter_mut() {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        if s.is_multiple_of(17) {
            *c = Cell::Occupied;
        } else if s.is_multiple_of(53) {
            *c = Cell::Unknown;
        }
    }
    OccupancyGrid::new(w, h, 0.1, [-1.0, 2.0], cells).unwrap()
}

/// The first blocked point along the beam, marching in steps of `1e-4` m.
fn march(grid: &OccupancyGrid, p: &Vector2<f64>, a: f64, max: f64) -> f64 {
    let d = Vector2::new(a.cos(), a.sin());
    let mut t = 0.0;
    while t <= max {
        let q = p + d * t;
        let rel = (q - grid.origin()) / grid.resolution();
        if rel.x < 0.0
            || rel.y < 0.0
            || rel.x >= grid.width() as f64
            || rel.y >= grid.height() as f64
        {
            return f64::INFINITY;
        }
        if grid.blocked(rel.x as usize, rel.y as usize, true) {
            return t;
        }
        t += 1e-4;
    }
    f64::INFINITY
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    #[test]
    fn ranges_match_a_brute_force_march(seed in any::<u64>(), px in 0.1f64..3.9, py in 0.1f64..2.9, heading in -4.0f64..4.0) {
        let grid = map(seed);
        let p = Vector2::new(-1.0 + px, 2.0 + py);
        let settings = LidarSettings { beams: 36, range_std: 0.0, max_range: 2.5, ..Default::default() };
        let mut lidar = Lidar::new(settings).unwrap();
        let ranges = lidar.scan(&grid, true, &p, heading, &[], &mut || 0.0).to_vec();
        for (k, r) in ranges.iter().enumerate() {
            let b = march(&grid, &p, heading + lidar.beam_angle(k), 2.5);
            if b.is_finite() && r.is_finite() {
                prop_assert!((r - b).abs() <= 2e-4, "beam {k}: cast {r} vs march {b}");
            } else {
                // at the range limit either may miss by the march step
                prop_assert!(r.is_finite() == b.is_finite() || (b.min(*r) > 2.5 - 1e-3), "beam {k}: {r} vs {b}");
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
