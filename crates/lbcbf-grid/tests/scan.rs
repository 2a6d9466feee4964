//! The scan layer against a fresh build with the hits as ball obstacles
//! (exact for the rover's Euclidean bound), scan after scan, and the
//! argmax against brute force after each scan.

use lbcbf_geometry::{Boundary, Obstacle, World};
use lbcbf_grid::{ArgmaxIndex, MarginMap, MarginSettings};
use lbcbf_lyapunov::{RoverClf, RoverClfParams};
use nalgebra::{Vector2, Vector4};
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn world(extra: Vec<Obstacle>) -> World {
    let mut obstacles = vec![Obstacle::square([1.0, 2.2], 0.4)];
    obstacles.extend(extra);
    World::new(
        [0.0, 0.0],
        [3.0, 3.0],
        obstacles,
        0.2,
        None,
        None,
        Boundary::Walls,
    )
    .unwrap()
}

/// `n` hits uniform in `[0.3, 2.7)^2` (seeded ChaCha8).
fn hits_from(seed: u64, n: usize) -> Vec<Vector2<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            Vector2::new(
                0.3 + 2.4 * rng.random::<f64>(),
                0.3 + 2.4 * rng.random::<f64>(),
            )
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 24,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x0003_0003),
        ..ProptestConfig::default()
    })]

    #[test]
    fn scans_equal_a_fresh_build_with_the_hits_as_balls(
        seeds in proptest::collection::vec(any::<u64>(), 1..4), n in 0usize..30,
        rho in 0.0f64..0.08, bnb in any::<bool>(),
    ) {
        let clf = RoverClf::new(RoverClfParams { a_m: 0.18, ..Default::default() }).unwrap();
        let margin = MarginSettings {
            b: 0.1,
            argmax_index: if bnb { ArgmaxIndex::BranchAndBound } else { ArgmaxIndex::Hull },
            ..Default::default()
        };
        let mut map = MarginMap::build(&world(vec![]), &clf, 0.05, margin).unwrap();
        for (t, seed) in seeds.iter().enumerate() {
            let hits = hits_from(*seed, n);
            map.set_scan(&hits, rho).unwrap();
            let balls = hits.iter().map(|p| Obstacle::ball([p.x, p.y], rho.max(1e-9))).collect();
            let Ok(fresh) = MarginMap::build(&world(balls), &clf, 0.05, margin) else {
                prop_assert_eq!(map.kept(), 0);
                continue;
            };
            for k in 0..map.grid().len() {
                prop_assert!((map.w(k) - fresh.w(k)).abs() <= 1e-12,
                    "scan {t}, point {k}: {} vs {}", map.w(k), fresh.w(k));
            }
            prop_assert_eq!(map.kept(), fresh.kept());
            if map.kept() == 0 {
                continue;
            }
            for x in [Vector4::new(1.5, 1.5, 0.1, 0.3), Vector4::new(0.5, 0.6, -0.05, 2.0)] {
                let a = map.argmax(&clf, &x, None).unwrap();
                let b = map.argmax_brute(&clf, &x).unwrap();
                prop_assert!((a.h - b.h).abs() <= 1e-12, "argmax {} vs brute {}", a.h, b.h);
            }
        }
        // an empty scan restores the map without hits
        map.set_scan(&[], rho).unwrap();
        let fresh = MarginMap::build(&world(vec![]), &clf, 0.05, margin).unwrap();
        prop_assert_eq!(map.w_values(), fresh.w_values());
    }
}

#[test]
fn bad_scans_are_typed_errors() {
    let clf = RoverClf::new(RoverClfParams::default()).unwrap();
    let mut map = MarginMap::build(
        &world(vec![]),
        &clf,
        0.1,
        MarginSettings {
            b: 0.1,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(map.set_scan(&[Vector2::new(f64::NAN, 1.0)], 0.01).is_err());
    assert!(map.set_scan(&[Vector2::new(1.0, 1.0)], -0.1).is_err());
    assert!(
        map.set_scan(&[Vector2::new(1.0, 1.0)], f64::INFINITY)
            .is_err()
    );
}
