//! Margin-map tests: W(q) against a direct evaluation, margin soundness
//! against the parry collision ground truth, the fast argmax against brute
//! force, incremental updates against rebuilds, typed errors.

use lbcbf_geometry::{
    Boundary, Inflation, Metric, Obstacle, RandomDiskWorld, RandomGridWorld, World,
};
use lbcbf_grid::{
    ArgmaxIndex, GridError, HullKind, InvalidSetting, MarginMap, MarginSettings, NonFinite,
};
use lbcbf_lyapunov::{Clf, RoverClf, RoverClfParams};
use lbcbf_testkit::{cartpole_clf, multirotor_clf};
use nalgebra::{SVector, Vector2};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

fn cartpole_world() -> World {
    World::new(
        [-3.0, -1.0],
        [3.0, 1.0],
        vec![],
        0.0,
        None,
        None,
        Boundary::WallsX,
    )
    .unwrap()
}

/// `W(q)` evaluated without pruning: every inflated obstacle and wall.
fn direct_w(
    world: &World,
    bound: &lbcbf_lyapunov::PositionBound,
    s: &MarginSettings,
    q: &Vector2<f64>,
) -> f64 {
    let metric = Metric::new(bound.t).unwrap();
    let dmin = world
        .inflated(s.inflation)
        .iter()
        .map(|o| metric.distance(q, o))
        .fold(f64::INFINITY, f64::min);
    bound.phi.eval(dmin).min(s.b) - s.epsilon
}

fn assert_w_matches_direct<C: Clf<N>, const N: usize>(world: &World, clf: &C, map: &MarginMap) {
    let s = map.settings();
    for k in 0..map.grid().len() {
        let q = map.q(k);
        let rho = map.regularization(k);
        assert!(
            (0.0..=s.lift_regularization * s.epsilon).contains(&rho),
            "k {k}: rho {rho}"
        );
        let direct = direct_w(world, clf.position_bound(), s, &q) - rho;
        if direct > 0.0 || map.w(k) > 0.0 {
            assert!(
                (map.w(k) - direct).abs() <= 1e-12,
                "k {k}: {} vs {direct}",
                map.w(k)
            );
        }
    }
}

#[test]
fn margins_match_direct_evaluation_in_every_scenario_family() {
    let rover = RoverClf::new(Default::default()).unwrap();
    let world = RandomGridWorld::rover().generate(1).unwrap();
    for b in [f64::INFINITY, 0.5] {
        let s = MarginSettings {
            b,
            inflation: Inflation::InfNormBox,
            ..Default::default()
        };
        let map = MarginMap::build(&world, &rover, 0.25, s).unwrap();
        assert_w_matches_direct(&world, &rover, &map);
    }
    let mr = multirotor_clf(10.0, 10.0);
    let world = RandomGridWorld::multirotor().generate(2).unwrap();
    for inflation in [Inflation::InfNormBox, Inflation::Exact] {
        let s = MarginSettings {
            b: 6.0,
            inflation,
            ..Default::default()
        };
        let map = MarginMap::build(&world, &mr, 0.5, s).unwrap();
        assert_w_matches_direct(&world, &mr, &map);
    }
    let cp = cartpole_clf();
    let world = cartpole_world();
    let map = MarginMap::build(
        &world,
        &cp,
        0.01,
        MarginSettings {
            b: 0.5,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(map.grid().len(), 601);
    assert_w_matches_direct(&world, &cp, &map);
    assert!(!map.is_kept(0) && !map.is_kept(600) && map.is_kept(300));
}

fn rover_state() -> impl Strategy<Value = SVector<f64, 4>> {
    (0.0f64..10.0, 0.0f64..10.0, -2.0f64..2.0, -3.2f64..3.2)
        .prop_map(|(x, y, v, t)| SVector::<f64, 4>::new(x, y, v, t))
}

fn multirotor_state() -> impl Strategy<Value = SVector<f64, 6>> {
    (
        0.0f64..20.0,
        -3.0f64..3.0,
        0.0f64..20.0,
        -3.0f64..3.0,
        -0.8f64..0.8,
        -2.0f64..2.0,
    )
        .prop_map(|(a, b, c, d, e, f)| SVector::<f64, 6>::from([a, b, c, d, e, f]))
}

/// Both fast argmax methods (hull walk, branch and bound) attain the
/// brute-force maximum of `h` (the index may differ only in near-ties).
fn assert_argmax_matches<C: Clf<N>, const N: usize>(
    map: &MarginMap,
    clf: &C,
    x: &SVector<f64, N>,
    hint: Option<usize>,
) -> Result<(), TestCaseError> {
    let brute = map.argmax_brute(clf, x).unwrap();
    // 2-D grids walk on the flip mesh (Quickhull is only the fallback),
    // 1-D grids on the upper chain
    let (kind, n) = (map.hull_kind(), map.hull_vertices().unwrap_or(0));
    if map.grid().n_q() == 2 {
        prop_assert_eq!(kind, Some(HullKind::FlipMesh));
        prop_assert!(n >= map.kept() && n <= map.grid().len());
    } else {
        prop_assert_eq!(kind, Some(HullKind::Quickhull));
        prop_assert!(n > 0 && n <= map.kept());
    }
    for fast in [
        map.argmax(clf, x, hint).unwrap(),
        map.argmax_branch_and_bound(clf, x, hint).unwrap(),
    ] {
        prop_assert!(
            (fast.h - brute.h).abs() <= 1e-9 * (1.0 + brute.h.abs()),
            "fast {fast:?} brute {brute:?}"
        );
        prop_assert!(map.is_kept(fast.index));
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 48,
        rng_seed: RngSeed::Fixed(0x0003_0002),
        ..ProptestConfig::default()
    })]

    #[test]
    fn fast_argmax_equals_brute_force_rover(seed in 0u64..1000, xs in proptest::collection::vec(rover_state(), 8), b_inf in any::<bool>()) {
        let world = RandomGridWorld::rover().generate(seed).unwrap();
        let clf = RoverClf::new(Default::default()).unwrap();
        let s = MarginSettings { b: if b_inf { f64::INFINITY } else { 0.7 }, inflation: Inflation::Exact, ..Default::default() };
        let map = MarginMap::build(&world, &clf, 0.25, s).unwrap();
        let mut hint = None;
        for x in &xs {
            assert_argmax_matches(&map, &clf, x, hint)?;
            hint = Some(map.argmax(&clf, x, hint).unwrap().index);
        }
    }

    #[test]
    fn fast_argmax_equals_brute_force_rover_hw(seed in 0u64..1000, xs in proptest::collection::vec((0.0f64..3.0, 0.0f64..3.0, -0.5f64..0.5, -3.2f64..3.2), 8)) {
        let world = RandomDiskWorld::default().generate(seed).unwrap();
        let clf = RoverClf::new(RoverClfParams { a_m: 0.18, ..Default::default() }).unwrap();
        let map = MarginMap::build(&world, &clf, 0.02, MarginSettings { b: 0.1, ..Default::default() }).unwrap();
        for (a, b, c, d) in xs {
            assert_argmax_matches(&map, &clf, &SVector::<f64, 4>::new(a, b, c, d), None)?;
        }
    }

    #[test]
    fn fast_argmax_equals_brute_force_multirotor(seed in 0u64..1000, xs in proptest::collection::vec(multirotor_state(), 8)) {
        let world = RandomGridWorld::multirotor().generate(seed).unwrap();
        let clf = multirotor_clf(10.0, 10.0);
        let s = MarginSettings { b: 6.0, inflation: Inflation::InfNormBox, ..Default::default() };
        let map = MarginMap::build(&world, &clf, 0.5, s).unwrap();
        let mut hint = None;
        for x in &xs {
            assert_argmax_matches(&map, &clf, x, hint)?;
            hint = Some(map.argmax(&clf, x, hint).unwrap().index);
        }
    }

    #[test]
    fn fast_argmax_equals_brute_force_cartpole(xs in proptest::collection::vec((-3.0f64..3.0, -0.5f64..0.5, -2.0f64..2.0, -2.0f64..2.0), 16)) {
        let clf = cartpole_clf();
        let map = MarginMap::build(&cartpole_world(), &clf, 0.01, MarginSettings { b: 0.5, ..Default::default() }).unwrap();
        for (a, b, c, d) in xs {
            assert_argmax_matches(&map, &clf, &SVector::<f64, 4>::new(a, b, c, d), None)?;
        }
    }

    /// Margin soundness: `h_q(x) >= 0` puts the robot disk clear of every
    /// obstacle and wall (parry ground truth), for both inflation modes.
    #[test]
    fn nonnegative_h_means_no_collision(
        seed in 0u64..100, k_frac in 0.0f64..1.0, dx in -1.5f64..1.5, dy in -1.5f64..1.5,
        v in -2.0f64..2.0, th in -3.2f64..3.2, exact in any::<bool>(),
    ) {
        let world = RandomGridWorld::rover().generate(seed).unwrap();
        let clf = RoverClf::new(Default::default()).unwrap();
        let inflation = if exact { Inflation::Exact } else { Inflation::InfNormBox };
        let map = MarginMap::build(&world, &clf, 0.25, MarginSettings { b: f64::INFINITY, inflation, ..Default::default() }).unwrap();
        let kept = map.kept_indices();
        let k = kept[((k_frac * kept.len() as f64) as usize).min(kept.len() - 1)];
        let q = map.q(k);
        let x = SVector::<f64, 4>::new(q.x + dx, q.y + dy, v, th);
        if map.h(&clf, &x, k) >= 0.0 {
            prop_assert!(!world.in_collision(&Vector2::new(x[0], x[1])), "h >= 0 at a colliding state {x:?}");
        }
    }
}

/// The largest drop of any `W(q)` when obstacle `k` of `world` moves to
/// `moved`, over the whole grid (brute force: two full builds).
fn largest_drop<C: Clf<N>, const N: usize>(
    world: &World,
    clf: &C,
    s: MarginSettings,
    k: usize,
    moved: Obstacle,
) -> f64 {
    let before = MarginMap::build(world, clf, 0.05, s).unwrap();
    let after = MarginMap::build(&world.with_obstacle(k, moved).unwrap(), clf, 0.05, s).unwrap();
    before
        .w_values()
        .iter()
        .zip(after.w_values())
        .map(|(a, b)| a - b)
        .fold(f64::NEG_INFINITY, f64::max)
}

#[test]
fn w_lipschitz_bounds_every_drop_when_an_obstacle_moves_and_is_nearly_attained() {
    // the rover (Huber phi, T = I) and the multirotor (quadratic phi, an
    // anisotropic T), a finite level b; each obstacle moved by delta in 8
    // directions
    let rover = RoverClf::new(RoverClfParams {
        a_m: 0.18,
        ..Default::default()
    })
    .unwrap();
    let world = RandomDiskWorld::default().generate(3).unwrap();
    let multirotor = multirotor_clf(10.0, 10.0);
    let mworld = RandomDiskWorld::default().generate(4).unwrap();
    let delta = 0.03;
    let mut cases: Vec<(f64, f64)> = Vec::new();
    for (b, is_rover) in [(0.1, true), (0.5, true), (0.4, false)] {
        let s = MarginSettings {
            b,
            ..Default::default()
        };
        let (w, l) = if is_rover {
            (
                &world,
                MarginMap::build(&world, &rover, 0.05, s)
                    .unwrap()
                    .w_lipschitz(),
            )
        } else {
            (
                &mworld,
                MarginMap::build(&mworld, &multirotor, 0.05, s)
                    .unwrap()
                    .w_lipschitz(),
            )
        };
        assert!(l > 0.0 && l.is_finite(), "{l}");
        let mut worst = f64::NEG_INFINITY;
        for (k, o) in w.obstacles().iter().enumerate().take(3) {
            for dir in 0..8 {
                let a = std::f64::consts::TAU * dir as f64 / 8.0;
                let c = [o.center[0] + delta * a.cos(), o.center[1] + delta * a.sin()];
                let moved = Obstacle::ball(c, 0.25);
                let drop = if is_rover {
                    largest_drop(w, &rover, s, k, moved)
                } else {
                    largest_drop(w, &multirotor, s, k, moved)
                };
                assert!(
                    drop <= l * delta * (1.0 + 1e-12) + 1e-15,
                    "b {b}: drop {drop} > L delta {}",
                    l * delta
                );
                worst = worst.max(drop);
            }
        }
        cases.push((worst, l * delta));
    }
    // the bound is nearly attained (measured: 99.999 % for the rover, 92 %
    // for the multirotor's anisotropic metric)
    println!("largest drop vs L delta: {cases:?}");
    for (worst, bound) in &cases {
        assert!(*worst >= 0.85 * bound, "{cases:?}");
    }
    // without a level (b = inf) a quadratic phi has no finite constant
    let s = MarginSettings {
        b: f64::INFINITY,
        ..Default::default()
    };
    let unbounded = MarginMap::build(&mworld, &multirotor, 0.1, s).unwrap();
    assert!(unbounded.settings().b.is_infinite() && unbounded.w_lipschitz().is_infinite());
}

#[test]
fn incremental_updates_equal_rebuilds() {
    // (b, d, index, parallel_update_threshold): 0 runs the updates' rows in
    // parallel
    let cases = [
        (0.1, 0.02, ArgmaxIndex::Hull, 65_536),
        (0.1, 0.02, ArgmaxIndex::BranchAndBound, 0),
        (f64::INFINITY, 0.05, ArgmaxIndex::Hull, 0),
    ];
    for (b, d, argmax_index, parallel_update_threshold) in cases {
        let world = RandomDiskWorld::default().generate(7).unwrap();
        let clf = RoverClf::new(RoverClfParams {
            a_m: 0.18,
            ..Default::default()
        })
        .unwrap();
        let s = MarginSettings {
            b,
            argmax_index,
            parallel_update_threshold,
            ..Default::default()
        };
        let mut map = MarginMap::build(&world, &clf, d, s).unwrap();
        let moved = Obstacle::ball([2.2, 0.9], 0.25);
        let touched = map.set_obstacle(2, &moved).unwrap();
        assert!(
            touched > 0 && (b.is_infinite() || touched < map.grid().len() / 4),
            "{touched}"
        );
        // the flip mesh was repaired in place, not rebuilt
        assert_eq!(map.hull_rebuilds(), 0);
        let w2 = world.with_obstacle(2, moved.clone()).unwrap();
        let fresh = MarginMap::build(&w2, &clf, d, s).unwrap();
        assert_eq!(map, fresh, "the whole map (W, nearest, pyramid, hull)");
        let x = SVector::<f64, 4>::new(1.0, 1.0, 0.1, 0.3);
        assert_eq!(
            map.argmax(&clf, &x, None).unwrap(),
            fresh.argmax(&clf, &x, None).unwrap()
        );

        let added = map.add_obstacle(&Obstacle::ball([0.8, 2.3], 0.2)).unwrap();
        map.remove_obstacle(added).unwrap();
        assert_eq!(map.w_values(), fresh.w_values());
        map.remove_obstacle(0).unwrap();
        let mut obstacles = w2.obstacles().to_vec();
        obstacles.remove(0);
        let w3 = World::new(
            [0.0, 0.0],
            [3.0, 3.0],
            obstacles,
            0.25,
            None,
            None,
            Boundary::Walls,
        )
        .unwrap();
        let fresh3 = MarginMap::build(&w3, &clf, d, s).unwrap();
        assert_eq!(map.w_values(), fresh3.w_values());
        assert_eq!(map.kept(), fresh3.kept());
        assert!(matches!(
            map.remove_obstacle(0),
            Err(GridError::NoSuchObstacle { index: 0, .. })
        ));
        // indices whose slot would wrap past usize::MAX onto a wall's are
        // out of range too, and the walls stay (in debug and release)
        let before = map.w_values().to_vec();
        for index in [usize::MAX, usize::MAX - 1, usize::MAX - 3] {
            assert!(matches!(
                map.remove_obstacle(index),
                Err(GridError::NoSuchObstacle { index: i, .. }) if i == index
            ));
            assert!(matches!(
                map.set_obstacle(index, &Obstacle::ball([0.8, 2.3], 0.2)),
                Err(GridError::NoSuchObstacle { index: i, .. }) if i == index
            ));
        }
        assert_eq!(map.w_values(), before.as_slice());
    }
}

#[test]
fn bad_input_is_a_typed_error() {
    let world = RandomDiskWorld::default().generate(0).unwrap();
    let clf = RoverClf::new(Default::default()).unwrap();
    let s = MarginSettings::default();
    assert_eq!(
        MarginMap::build(&world, &clf, 0.0, s).unwrap_err(),
        GridError::InvalidSetting(InvalidSetting::new("spacing", 0.0, "> 0, finite"))
    );
    assert!(matches!(
        MarginMap::build(&world, &clf, f64::NAN, s),
        Err(GridError::InvalidSetting(InvalidSetting {
            name: "spacing",
            ..
        }))
    ));
    assert!(matches!(
        MarginMap::build(&world, &clf, 1e-4, s),
        Err(GridError::TooManyCells {
            limit: 4_000_000,
            ..
        })
    ));
    assert!(matches!(
        MarginMap::build(&world, &clf, 0.1, MarginSettings { b: -1.0, ..s }),
        Err(GridError::InvalidSetting(InvalidSetting { name: "b", .. }))
    ));
    assert!(matches!(
        MarginMap::build(&world, &clf, 0.1, MarginSettings { epsilon: 0.0, ..s }),
        Err(GridError::InvalidSetting(InvalidSetting {
            name: "epsilon",
            ..
        }))
    ));
    // a corridor narrower than the robot: no free point
    let blocked = World::new(
        [0.0, 0.0],
        [0.4, 0.4],
        vec![],
        0.25,
        None,
        None,
        Boundary::Walls,
    )
    .unwrap();
    assert!(matches!(
        MarginMap::build(&blocked, &clf, 0.05, s),
        Err(GridError::EmptyFreeSpace { .. })
    ));
    let mut map = MarginMap::build(&world, &clf, 0.1, s).unwrap();
    let x = SVector::<f64, 4>::new(1.0, f64::NAN, 0.0, 0.0);
    assert!(matches!(
        map.argmax(&clf, &x, None),
        Err(GridError::NonFinite(NonFinite { index: 1, .. }))
    ));
    let cp = cartpole_clf();
    assert!(matches!(
        map.argmax(&cp, &SVector::<f64, 4>::zeros(), None),
        Err(GridError::EmbeddingMismatch { grid: 2, clf: 1 })
    ));
    assert!(matches!(
        map.set_obstacle(0, &Obstacle::ball([1.0, 1.0], -1.0)),
        Err(GridError::Geometry(_))
    ));
}
