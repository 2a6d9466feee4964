//! The footprint filter (a rectangle covered by disks in heading layers) in
//! BARN-like clutter at the Jackal's limits, told its 50 Hz hold: `h >= 0`
//! at every substep and the rectangle never touches a cylinder; with a
//! delay, every layer predicts the plant from the same sent inputs.

use lbcbf_dynamics::{Rover, RoverParams};
use lbcbf_filter::{FilterSettings, FilterStatus, FootprintFilter, LinearAlpha, TimingSettings};
use lbcbf_geometry::World;
use lbcbf_grid::{Footprint, MarginSettings};
use lbcbf_lyapunov::{RoverClf, RoverClfParams};
use nalgebra::{Rotation2, Vector2, Vector4};
use proptest::prelude::*;

const PERIOD: f64 = 0.02;
const SUBSTEPS: usize = 10;
const JACKAL: RoverParams = RoverParams::JACKAL;
const SIZE: [f64; 2] = [0.508, 0.430];

fn jackal(world: &World, delay: f64) -> (Rover, FootprintFilter<Rover>) {
    let model = Rover::new(JACKAL).unwrap();
    let clf = RoverClf::new(RoverClfParams {
        a_m: JACKAL.a_m,
        mu_v: 0.1,
        mu_theta: 0.05,
        ..Default::default()
    })
    .unwrap();
    let settings = FilterSettings {
        alpha: LinearAlpha { gamma: 1.0 },
        timing: TimingSettings::sampled(1.0 / PERIOD, delay, 0.0),
        ..Default::default()
    };
    let margin = MarginSettings {
        b: 10.0,
        ..Default::default()
    };
    let fp = Footprint::rectangle(SIZE[0], SIZE[1], 3).unwrap();
    let filter =
        FootprintFilter::build(model.clone(), &clf, world, fp, 16, 0.05, margin, settings).unwrap();
    (model, filter)
}

/// The rectangle at pose `(p, theta)` against a cylinder: signed clearance.
fn rect_clearance(p: Vector2<f64>, theta: f64, c: Vector2<f64>) -> f64 {
    let b = Rotation2::new(-theta) * (c - p);
    let q = Vector2::new(b.x.abs() - 0.5 * SIZE[0], b.y.abs() - 0.5 * SIZE[1]);
    q.sup(&Vector2::zeros()).norm() + q.x.max(q.y).min(0.0) - 0.075
}

fn pursue(x: &Vector4<f64>, carrot: &Vector2<f64>) -> Vector2<f64> {
    let to = carrot - Vector2::new(x[0], x[1]);
    let e = (to.y.atan2(to.x) - x[3] + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
        - std::f64::consts::PI;
    Vector2::new(
        (3.0 * (2.0 * e.cos().max(0.2) - x[2])).clamp(-JACKAL.a_m, JACKAL.a_m),
        (3.0 * e).clamp(-JACKAL.omega_m, JACKAL.omega_m),
    )
}

/// A loop's record.
#[derive(Debug, Default)]
struct Loop {
    min_h: f64,
    min_clearance: f64,
    fallbacks: usize,
    steps: usize,
    layer_switches: usize,
    moved: f64,
}

fn drive(
    model: &Rover,
    f: &mut FootprintFilter<Rover>,
    cylinders: &[[f64; 2]],
    mut x: Vector4<f64>,
    carrot: Vector2<f64>,
    seconds: f64,
) -> Loop {
    let mut run = Loop {
        min_h: f64::INFINITY,
        min_clearance: f64::INFINITY,
        ..Default::default()
    };
    let start = Vector2::new(x[0], x[1]);
    let dt = PERIOD / SUBSTEPS as f64;
    for k in 0..(seconds / PERIOD).round() as usize {
        let t = k as f64 * PERIOD;
        let out = f.step(t, &x, &pursue(&x, &carrot)).unwrap();
        run.steps += 1;
        run.fallbacks += usize::from(out.output.status == FilterStatus::Fallback);
        run.layer_switches += usize::from(out.layer_switched);
        // every layer predicts from the same history
        let predicted: Vec<_> = f
            .layers()
            .iter()
            .map(|l| l.predictor().predict(l.model(), t, &x))
            .collect();
        assert!(predicted.windows(2).all(|p| p[0] == p[1]), "{predicted:?}");
        let u = out.output.u;
        for _ in 0..SUBSTEPS {
            x = lbcbf_testkit::rk4_held(model, &x, &u, dt);
            run.min_h = run.min_h.min(f.h_max(&x).unwrap().1.h);
            let p = Vector2::new(x[0], x[1]);
            for c in cylinders {
                run.min_clearance =
                    run.min_clearance
                        .min(rect_clearance(p, x[3], Vector2::from(*c)));
            }
        }
    }
    run.moved = (Vector2::new(x[0], x[1]) - start).norm();
    run
}

/// With a 30 ms delay the active layer changes, and every layer's
/// predictor stays the plant's: `predict` agrees across the layers at
/// every step (checked in `drive`); the run keeps `h >= 0`.
#[test]
fn layers_share_the_sent_inputs_under_a_delay() {
    let cylinders = lbcbf_testkit::barn_like_field(3, 0.08);
    let w = lbcbf_testkit::barn_like_world(&cylinders, 0.0);
    let (model, mut f) = jackal(&w, 0.03);
    let mut r = lbcbf_testkit::rng(5);
    let x = (0..400)
        .map(|_| {
            let (a, b) = (
                lbcbf_testkit::uniform(&mut r),
                lbcbf_testkit::uniform(&mut r),
            );
            Vector4::new(1.5 * a, 1.5 * b, 0.0, 0.8)
        })
        .find(|x| f.h_max(x).unwrap().1.h >= 1e-3)
        .unwrap();
    let run = drive(&model, &mut f, &cylinders, x, Vector2::new(2.8, 2.8), 6.0);
    assert!(run.layer_switches > 0, "{run:?}");
    assert!(run.min_h >= 0.0 && run.min_clearance > 0.0, "{run:?}");
}

/// One BARN-like closed loop of `case` (`None`: no start in `C` found).
fn run_case(case: &lbcbf_testkit::BarnLikeCase) -> Option<Loop> {
    let cylinders = lbcbf_testkit::barn_like_field(case.seed, case.fill);
    let w = lbcbf_testkit::barn_like_world(&cylinders, 0.0);
    let (model, mut f) = jackal(&w, 0.0);
    let x = lbcbf_testkit::barn_like_start(case.seed, case.speed, case.heading, |x| {
        f.h_max(x).unwrap().1.h >= 1e-3
    })?;
    Some(drive(&model, &mut f, &cylinders, x, case.carrot, 6.0))
}

/// Over 64 seeded fields and starts, at most one step in 100 falls back
/// (a single start can fall back far more often: one reversing at the
/// edge of a layer's set in a dense field, the heading band holding the
/// robot where it would turn, falls back in a quarter of its steps, safely).
#[test]
fn fallbacks_are_rare_over_seeded_fields() {
    use proptest::strategy::{Strategy, ValueTree};
    use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
    let rng = TestRng::from_seed(RngAlgorithm::ChaCha, &[7; 32]);
    let mut runner = TestRunner::new_with_rng(Config::default(), rng);
    let (mut fallbacks, mut steps, mut runs) = (0, 0, 0);
    for _ in 0..64 {
        let case = lbcbf_testkit::barn_like_case(0.04..0.2)
            .new_tree(&mut runner)
            .unwrap()
            .current();
        if let Some(run) = run_case(&case) {
            assert!(run.min_h >= 0.0 && run.min_clearance > 0.0, "{run:?}");
            fallbacks += run.fallbacks;
            steps += run.steps;
            runs += 1;
        }
    }
    assert!(runs >= 48, "{runs} of 64 cases started in C");
    assert!(
        fallbacks * 100 <= steps,
        "{fallbacks} fallbacks in {steps} steps"
    );
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 24,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x00f0_07f1),
        ..ProptestConfig::default()
    })]

    /// From a state in `C` of a random field, pure pursuit of a point
    /// across it for 6 s: `h >= 0` at every substep and the rectangle clear
    /// of every cylinder, whatever the start.
    #[test]
    fn the_rectangle_never_touches_a_cylinder(case in lbcbf_testkit::barn_like_case(0.04..0.2)) {
        let run = run_case(&case);
        prop_assume!(run.is_some());
        let run = run.unwrap_or_default();
        prop_assert!(run.min_h >= 0.0, "{:?}", run);
        prop_assert!(run.min_clearance > 0.0, "{:?}", run);
    }
}
