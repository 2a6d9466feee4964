//! Property tests of invariance (Theorem 1), margin soundness (17) and
//! Theorem 2, on random worlds of every scenario family.
//!
//! Budgets: `PROPTEST_CASES` (CI sets 64); `LBCBF_LONG=1` runs 1,000 cases
//! per property (use `--release`). Seeds are fixed; failures are persisted
//! under `proptest-regressions/`.

use lbcbf::dynamics::{ControlAffine, Rover, RoverParams};
use lbcbf::filter::Selection;
use lbcbf::geometry::{Inflation, RandomDiskWorld, RandomGridWorld};
use lbcbf::grid::{GridAlignment, MarginMap, MarginSettings};
use lbcbf::lyapunov::{Clf, RoverClf, RoverClfParams, min_vdot};
use lbcbf::sim::episode::{EpisodeSettings, Family, random_episode};
use lbcbf::sim::scenario::ObstacleMotion;
use lbcbf_testkit::multirotor_clf;
use nalgebra::{SVector, Vector2};
use proptest::prelude::*;
use proptest::test_runner::{FileFailurePersistence, RngSeed};

fn config(seed: u64) -> ProptestConfig {
    let long = std::env::var_os("LBCBF_LONG").is_some();
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(if long { 1000 } else { 32 });
    ProptestConfig {
        cases,
        rng_seed: RngSeed::Fixed(seed),
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource("regressions"))),
        ..ProptestConfig::default()
    }
}

const FAMILIES: [Family; 4] = [
    Family::Multirotor,
    Family::CartPole,
    Family::Rover,
    Family::RoverHw,
];
const DELTA_T: [f64; 3] = [0.0, 0.01, 0.05];

fn selection(k: usize) -> Selection {
    [
        Selection::MaxH,
        Selection::Hysteresis { eta: 0.01 },
        Selection::LeastIntervention { window: 2 },
    ][k]
}

proptest! {
    #![proptest_config(config(0x0007_0001))]

    /// Theorem 1 along continuous closed loops with tight tolerances: random
    /// world, random start with h(x0) >= 0, random bang-bang reference beyond
    /// the input bounds, every selection rule, delta_t in {0, 0.01, 0.05}:
    /// `h >= -1e-6`, no collision (parry), `u` always in `U`. rover-hw's
    /// obstacles move, and the filter is told their speed bound.
    #[test]
    fn closed_loops_stay_in_c(family in 0usize..4, seed in 0u64..1_000_000, sel in 0usize..3, dt in 0usize..3) {
        let settings = EpisodeSettings {
            horizon: 2.0,
            delta_t: DELTA_T[dt],
            selection: selection(sel),
            obstacle_speed: ObstacleMotion::default().max_speed,
            ..Default::default()
        };
        let r = random_episode(FAMILIES[family], seed, &settings).unwrap();
        // a start the filter refuses (no input keeps it in C once the delay
        // and the lag have acted, or the obstacles' motion before the first
        // command takes it out) is not run
        let Some(m) = &r.metrics else {
            prop_assert!(r.refused.is_some());
            return Ok(());
        };
        prop_assert!(r.h0 >= 0.0, "start outside C: {}", r.h0);
        // rover-hw draws a hardware timing: with an actuator lag the
        // guarantee makes no claim on h (docs/method.md), only on collisions
        // and U; without one it does (r.covered)
        if r.covered {
            prop_assert!(m.min_h >= -1e-6, "{:?} seed {seed}: min h = {}", FAMILIES[family], m.min_h);
        }
        prop_assert!(!m.collided, "{:?} seed {seed}: collision at {:?}", FAMILIES[family], m.collision_time);
        prop_assert_eq!(m.input_violations, 0);
        prop_assert!(m.duration >= 2.0 - 1e-9 && m.samples > 100, "short run: {} s, {} samples", m.duration, m.samples);
    }
}

proptest! {
    #![proptest_config(config(0x0007_0002))]

    /// (17): `h_q(x) >= 0` puts the robot disk clear of every obstacle, in
    /// both inflation modes (multirotor metric `T = chol(S~)^T`, rover `T = I`).
    #[test]
    fn margins_are_sound(
        seed in 0u64..10_000, frac in 0.0f64..1.0, exact in any::<bool>(),
        dx in -1.0f64..1.0, dy in -1.0f64..1.0, rest in proptest::collection::vec(-1.0f64..1.0, 4),
    ) {
        let inflation = if exact { Inflation::Exact } else { Inflation::InfNormBox };
        let world = RandomGridWorld::multirotor().generate(seed).unwrap();
        let clf = multirotor_clf(10.0, 10.0);
        let map = MarginMap::build(&world, &clf, 0.5, MarginSettings { b: 6.0, inflation, ..Default::default() }).unwrap();
        let kept = map.kept_indices();
        let k = kept[((frac * kept.len() as f64) as usize).min(kept.len() - 1)];
        let q = map.q(k);
        let x = SVector::<f64, 6>::from([q.x + dx, rest[0], q.y + dy, rest[1], 0.3 * rest[2], rest[3]]);
        if map.h(&clf, &x, k) >= 0.0 {
            prop_assert!(!world.in_collision(&Vector2::new(x[0], x[2])));
        }
        let world = RandomDiskWorld::default().generate(seed).unwrap();
        let clf = RoverClf::new(RoverClfParams { a_m: 0.18, ..Default::default() }).unwrap();
        let map = MarginMap::build(&world, &clf, 0.05, MarginSettings { b: 0.1, inflation, ..Default::default() }).unwrap();
        let kept = map.kept_indices();
        let k = kept[((frac * kept.len() as f64) as usize).min(kept.len() - 1)];
        let q = map.q(k);
        let x = SVector::<f64, 4>::new(q.x + 0.3 * dx, q.y + 0.3 * dy, 0.3 * rest[0], 3.0 * rest[1]);
        if map.h(&clf, &x, k) >= 0.0 {
            prop_assert!(!world.in_collision(&Vector2::new(x[0], x[1])));
        }
    }

    /// Theorem 2: for `x` in `C_q`, `max_u hdot_q + gamma h_q >= 0`, i.e.
    /// `min_u Vdot(x - E q) <= gamma h_q(x)`: the QP is feasible inside `C`.
    #[test]
    fn qp_is_feasible_inside_c(seed in 0u64..10_000, frac in 0.0f64..1.0, rest in proptest::collection::vec(-1.0f64..1.0, 4)) {
        let world = RandomGridWorld::rover().generate(seed).unwrap();
        let model = Rover::new(RoverParams::SIMULATION).unwrap();
        let clf = RoverClf::new(RoverClfParams::default()).unwrap();
        let margin = MarginSettings { b: f64::INFINITY, inflation: Inflation::InfNormBox, alignment: GridAlignment::Nodes, ..Default::default() };
        let map = MarginMap::build(&world, &clf, 0.25, margin).unwrap();
        let kept = map.kept_indices();
        let k = kept[((frac * kept.len() as f64) as usize).min(kept.len() - 1)];
        let q = map.q(k);
        let x = SVector::<f64, 4>::new(q.x + 0.5 * rest[0], q.y + 0.5 * rest[1], rest[2], 3.0 * rest[3]);
        let h = map.h(&clf, &x, k);
        if h >= 0.0 {
            let y = clf.embedding().translate(&x, &q);
            let best = -min_vdot(&model, &clf, &y); // max_u hdot_q
            prop_assert!(best + 1.5 * h >= -1e-12, "max hdot {best} + gamma h {h}");
        }
        let _ = model.name();
    }
}
