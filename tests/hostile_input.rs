//! Hostile input: every public constructor and `step` given NaN/inf, wrong
//! sizes, non-positive parameters, empty or blocked worlds, starts in
//! collision or outside `C`, time going backwards, huge grids. Each case
//! must be a typed error naming the offending value (no panic), and a
//! failed call must leave no partial state behind. Plus a proptest-based
//! fuzz of world JSON loading and of `step`.

use lbcbf::dynamics::{
    CartPole, CartPoleParams, ControlAffine, Embedding, InputPolytope, Rover, RoverParams,
    linearize,
};
use lbcbf::filter::{FilterSettings, LinearAlpha, Selection, SwitchingFilter};
use lbcbf::geometry::{Boundary, Obstacle, RandomDiskWorld, RandomGridWorld, World};
use lbcbf::grid::{MarginMap, MarginSettings};
use lbcbf::lyapunov::{
    CareSettings, QuadraticClf, RoaSettings, RoverClf, RoverClfParams, certify_quadratic,
    solve_care,
};
use lbcbf::sim::{Connectivity, Dopri5, Dopri5Settings, GridPlanner};
use nalgebra::{Matrix1, Matrix2, SMatrix, SVector, Vector1, Vector2, Vector4};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

fn rover_hw_filter() -> lbcbf_testkit::RoverFilter {
    lbcbf_testkit::rover_hw_filter(
        &lbcbf_testkit::rover_hw_disks(0),
        0.01,
        Selection::MaxH,
        lbcbf::filter::QpBackend::Exact,
    )
}

/// Each case returns the error's message; the expected fragment must appear in it.
type Case = (&'static str, &'static str, Box<dyn Fn() -> Option<String>>);

fn err<T, E: std::fmt::Display>(r: Result<T, E>) -> Option<String> {
    r.err().map(|e| e.to_string())
}

/// The error of a rover margin map on random disk world 0 (spacing `d`).
fn rover_map_err(d: f64, settings: MarginSettings) -> Option<String> {
    let w = RandomDiskWorld::default().generate(0).unwrap();
    let c = RoverClf::new(Default::default()).unwrap();
    err(MarginMap::build(&w, &c, d, settings))
}

/// Runs each case: it must return an error naming its fragment, not
/// accept the input and not panic.
fn check_cases(cases: Vec<Case>) {
    let mut failures = Vec::new();
    for (name, fragment, case) in &cases {
        match std::panic::catch_unwind(std::panic::AssertUnwindSafe(case)) {
            Ok(Some(msg)) if msg.contains(fragment) => {}
            Ok(Some(msg)) => {
                failures.push(format!("{name}: error `{msg}` does not name `{fragment}`"))
            }
            Ok(None) => failures.push(format!("{name}: accepted")),
            Err(_) => failures.push(format!("{name}: panicked")),
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

#[test]
fn hostile_models_inputs_are_typed_errors() {
    check_cases(vec![
        (
            "cart-pole negative mass",
            "m1",
            Box::new(|| {
                err(CartPole::new(CartPoleParams {
                    m1: -0.3,
                    ..Default::default()
                }))
            }),
        ),
        (
            "rover NaN bound",
            "a_m",
            Box::new(|| {
                err(Rover::new(RoverParams {
                    a_m: f64::NAN,
                    omega_m: 1.0,
                }))
            }),
        ),
        (
            "inverted box",
            "lower",
            Box::new(|| {
                err(InputPolytope::new_box(
                    Vector1::new(1.0),
                    Vector1::new(-1.0),
                ))
            }),
        ),
        (
            "embedding index past n",
            "position indices",
            Box::new(|| err(Embedding::new(4, &[0, 7]))),
        ),
        (
            "linearize NaN state",
            "state",
            Box::new(|| {
                err(linearize(
                    &Rover::new(RoverParams::SIMULATION).unwrap(),
                    &Vector4::new(f64::NAN, 0.0, 0.0, 0.0),
                    &Vector2::zeros(),
                ))
            }),
        ),
    ]);
}

#[test]
fn hostile_lyapunov_inputs_are_typed_errors() {
    check_cases(vec![
        (
            "CARE infinite A",
            "not finite",
            Box::new(|| {
                err(solve_care(
                    &Matrix1::new(f64::INFINITY),
                    &Matrix1::new(1.0),
                    &Matrix1::new(1.0),
                    &Matrix1::new(1.0),
                    &CareSettings::default(),
                ))
            }),
        ),
        (
            "CARE R = 0",
            "positive definite",
            Box::new(|| {
                err(solve_care(
                    &Matrix1::new(1.0),
                    &Matrix1::new(1.0),
                    &Matrix1::new(1.0),
                    &Matrix1::new(0.0),
                    &CareSettings::default(),
                ))
            }),
        ),
        (
            "quadratic CLF non-symmetric S",
            "symmetric",
            Box::new(|| {
                err(QuadraticClf::new(
                    Matrix2::new(1.0, 0.5, 0.0, 1.0),
                    Embedding::new(2, &[0]).unwrap(),
                ))
            }),
        ),
        (
            "rover CLF negative mu_v",
            "mu_v",
            Box::new(|| {
                err(RoverClf::new(RoverClfParams {
                    mu_v: -1.0,
                    ..Default::default()
                }))
            }),
        ),
        (
            "certify negative b",
            "b",
            Box::new(|| {
                let cp = CartPole::new(Default::default()).unwrap();
                let (clf, care) = QuadraticClf::from_lqr(
                    &cp,
                    &SMatrix::identity(),
                    &SMatrix::identity(),
                    &CareSettings::default(),
                )
                .unwrap();
                err(certify_quadratic(
                    &cp,
                    &clf,
                    &care,
                    -1.0,
                    &RoaSettings::default(),
                ))
            }),
        ),
        (
            "CARE settings zero sign tolerance",
            "sign_tolerance",
            Box::new(|| {
                err(solve_care(
                    &Matrix1::new(1.0),
                    &Matrix1::new(1.0),
                    &Matrix1::new(1.0),
                    &Matrix1::new(1.0),
                    &CareSettings {
                        sign_tolerance: 0.0,
                        ..Default::default()
                    },
                ))
            }),
        ),
        (
            "certificate settings NaN budget",
            "time_budget",
            Box::new(|| {
                let cp = CartPole::new(Default::default()).unwrap();
                let (clf, care) = QuadraticClf::from_lqr(
                    &cp,
                    &SMatrix::identity(),
                    &SMatrix::identity(),
                    &CareSettings::default(),
                )
                .unwrap();
                err(certify_quadratic(
                    &cp,
                    &clf,
                    &care,
                    0.1,
                    &RoaSettings {
                        time_budget: f64::NAN,
                        ..Default::default()
                    },
                ))
            }),
        ),
    ]);
}

#[test]
fn hostile_geometry_inputs_are_typed_errors() {
    check_cases(vec![
        (
            "world NaN bounds",
            "expected finite",
            Box::new(|| {
                err(World::new(
                    [f64::NAN, 0.0],
                    [1.0, 1.0],
                    vec![],
                    0.1,
                    None,
                    None,
                    Boundary::Walls,
                ))
            }),
        ),
        (
            "world empty bounds",
            "empty bounds",
            Box::new(|| {
                err(World::new(
                    [0.0, 0.0],
                    [0.0, 1.0],
                    vec![],
                    0.1,
                    None,
                    None,
                    Boundary::Walls,
                ))
            }),
        ),
        (
            "world negative robot radius",
            "robot radius",
            Box::new(|| {
                err(World::new(
                    [0.0, 0.0],
                    [1.0, 1.0],
                    vec![],
                    -0.1,
                    None,
                    None,
                    Boundary::Walls,
                ))
            }),
        ),
        (
            "degenerate polygon",
            "degenerate polygon",
            Box::new(|| {
                err(World::new(
                    [0.0, 0.0],
                    [5.0, 5.0],
                    vec![Obstacle::polygon(vec![[1.0, 1.0], [2.0, 2.0], [3.0, 3.0]])],
                    0.1,
                    None,
                    None,
                    Boundary::Walls,
                ))
            }),
        ),
        (
            "obstacle outside bounds",
            "outside the bounds",
            Box::new(|| {
                err(World::new(
                    [0.0, 0.0],
                    [5.0, 5.0],
                    vec![Obstacle::ball([5.0, 2.0], 1.0)],
                    0.1,
                    None,
                    None,
                    Boundary::Walls,
                ))
            }),
        ),
        (
            "start in collision",
            "start",
            Box::new(|| {
                err(World::new(
                    [0.0, 0.0],
                    [5.0, 5.0],
                    vec![Obstacle::ball([2.0, 2.0], 1.0)],
                    0.1,
                    Some([2.0, 2.5]),
                    None,
                    Boundary::Walls,
                ))
            }),
        ),
        (
            "world JSON garbage",
            "invalid world JSON",
            Box::new(|| err(World::from_json("{\"bounds_min\": [0, \"x\"]}"))),
        ),
    ]);
}

#[test]
fn hostile_grid_inputs_are_typed_errors() {
    /// The rover's margin map at spacing 0.05 over an empty walled room
    /// from the origin to `hi` for a robot of radius `r`.
    fn empty_room_map(hi: [f64; 2], r: f64) -> Option<String> {
        let w = World::new([0.0, 0.0], hi, vec![], r, None, None, Boundary::Walls).unwrap();
        let clf = RoverClf::new(Default::default()).unwrap();
        err(MarginMap::build(&w, &clf, 0.05, MarginSettings::default()))
    }
    check_cases(vec![
        (
            "grid spacing zero",
            "spacing",
            Box::new(|| rover_map_err(0.0, MarginSettings::default())),
        ),
        (
            "huge grid",
            "exceeds the limit",
            Box::new(|| {
                let (w, c) = (
                    RandomGridWorld::multirotor().generate(0).unwrap(),
                    RoverClf::new(Default::default()).unwrap(),
                );
                err(MarginMap::build(&w, &c, 1e-4, MarginSettings::default()))
            }),
        ),
        (
            "world narrower than one spacing",
            "at least one point",
            Box::new(|| empty_room_map([0.03, 2.0], 0.0)),
        ),
        (
            "all-blocked world",
            "no free grid point",
            Box::new(|| empty_room_map([0.4, 0.4], 0.3)),
        ),
        (
            "epsilon zero",
            "epsilon",
            Box::new(|| {
                rover_map_err(
                    0.1,
                    MarginSettings {
                        epsilon: 0.0,
                        ..Default::default()
                    },
                )
            }),
        ),
        (
            "lift regularization NaN",
            "lift_regularization",
            Box::new(|| {
                rover_map_err(
                    0.1,
                    MarginSettings {
                        lift_regularization: f64::NAN,
                        ..Default::default()
                    },
                )
            }),
        ),
    ]);
}

#[test]
fn hostile_filter_inputs_are_typed_errors() {
    check_cases(vec![
        (
            "filter NaN state",
            "state[2]",
            Box::new(|| {
                err(rover_hw_filter().step(
                    0.0,
                    &Vector4::new(0.5, 0.5, f64::NAN, 0.0),
                    &Vector2::zeros(),
                ))
            }),
        ),
        (
            "filter infinite reference",
            "reference[1]",
            Box::new(|| {
                err(rover_hw_filter().step(
                    0.0,
                    &Vector4::new(0.5, 0.5, 0.0, 0.0),
                    &Vector2::new(0.0, f64::INFINITY),
                ))
            }),
        ),
        (
            "filter wrong state length",
            "expected 4, got 5",
            Box::new(|| err(rover_hw_filter().step_slice(0.0, &[0.0; 5], &[0.0; 2]))),
        ),
        (
            "filter start inside an obstacle",
            "start outside the safe set",
            Box::new(|| {
                let mut f = rover_hw_filter();
                let inside = RandomDiskWorld::default().generate(0).unwrap().obstacles()[0].center;
                err(f.step(
                    0.0,
                    &Vector4::new(inside[0], inside[1], 0.0, 0.0),
                    &Vector2::zeros(),
                ))
            }),
        ),
        (
            "filter time backwards",
            "time went backwards",
            Box::new(|| {
                let mut f = rover_hw_filter();
                let x = Vector4::new(0.45, 0.45, 0.0, 0.0);
                f.step(1.0, &x, &Vector2::zeros()).unwrap();
                err(f.step(0.5, &x, &Vector2::zeros()))
            }),
        ),
        (
            "filter negative delta_t",
            "delta_t",
            Box::new(|| {
                let f = rover_hw_filter();
                let bad = FilterSettings {
                    delta_t: -0.1,
                    ..Default::default()
                };
                err(SwitchingFilter::new(
                    f.model().clone(),
                    f.clf().clone(),
                    f.map().clone(),
                    bad,
                ))
            }),
        ),
        (
            "filter zero gamma",
            "gamma",
            Box::new(|| {
                let f = rover_hw_filter();
                let bad = FilterSettings {
                    alpha: LinearAlpha { gamma: 0.0 },
                    ..Default::default()
                };
                err(SwitchingFilter::new(
                    f.model().clone(),
                    f.clf().clone(),
                    f.map().clone(),
                    bad,
                ))
            }),
        ),
        (
            "filter negative eta",
            "eta",
            Box::new(|| {
                let f = rover_hw_filter();
                let bad = FilterSettings {
                    selection: Selection::Hysteresis { eta: -1.0 },
                    ..Default::default()
                };
                err(SwitchingFilter::new(
                    f.model().clone(),
                    f.clf().clone(),
                    f.map().clone(),
                    bad,
                ))
            }),
        ),
        (
            "filter QP tolerance negative",
            "kkt_tolerance",
            Box::new(|| {
                let (model, clf) = lbcbf_testkit::rover_hw_model();
                err(lbcbf::filter::FilterBuilder::new(model, clf)
                    .spacing(0.05)
                    .b(0.1)
                    .settings(FilterSettings {
                        qp: lbcbf::filter::ExactQpSettings {
                            kkt_tolerance: -1.0,
                            ..Default::default()
                        },
                        ..Default::default()
                    })
                    .build::<4, 2>(&lbcbf_testkit::rover_hw_arena()))
            }),
        ),
        (
            "filter map built for another CLF",
            "CLF does not match",
            Box::new(|| {
                let (model, _) = lbcbf_testkit::rover_hw_model();
                let sim_clf = RoverClf::new(Default::default()).unwrap();
                let (_, hw_clf) = lbcbf_testkit::rover_hw_model();
                let map = MarginMap::build(
                    &lbcbf_testkit::rover_hw_arena(),
                    &sim_clf,
                    0.05,
                    MarginSettings {
                        b: 0.1,
                        ..Default::default()
                    },
                )
                .unwrap();
                err(SwitchingFilter::new(
                    model,
                    hw_clf,
                    map,
                    FilterSettings::default(),
                ))
            }),
        ),
    ]);
}

#[test]
fn hostile_sim_inputs_are_typed_errors() {
    check_cases(vec![
        (
            "integrator rtol zero",
            "rtol",
            Box::new(|| {
                err(Dopri5::new(Dopri5Settings {
                    rtol: 0.0,
                    ..Default::default()
                }))
            }),
        ),
        (
            "planner resolution NaN",
            "resolution",
            Box::new(|| {
                err(GridPlanner::new(
                    &RandomDiskWorld::default().generate(0).unwrap(),
                    f64::NAN,
                    0.0,
                    Connectivity::Four,
                ))
            }),
        ),
        (
            "loop negative command delay",
            "command_delay",
            Box::new(|| {
                let mut f = rover_hw_filter();
                let (model, _) = lbcbf_testkit::rover_hw_model();
                let mut world = lbcbf_testkit::rover_hw_disks(0);
                let mut reference = |_t: f64, _x: &SVector<f64, 4>| Vector2::new(0.1, 0.0);
                let settings = lbcbf::sim::LoopSettings {
                    mismatch: lbcbf::sim::Mismatch {
                        command_delay: -0.01,
                        ..Default::default()
                    },
                    ..Default::default()
                };
                let x0 = Vector4::new(0.5, 0.5, 0.0, 0.0);
                err(lbcbf::sim::simulate(
                    &model,
                    Some(&mut f),
                    &mut reference,
                    &mut world,
                    &x0,
                    &settings,
                    None,
                ))
            }),
        ),
    ]);
}

#[test]
fn failed_calls_leave_no_partial_state() {
    let mut f = rover_hw_filter();
    let x = Vector4::new(0.45, 0.45, 0.0, 0.0);
    f.step(1.0, &x, &Vector2::zeros()).unwrap();
    let active = f.active();
    assert!(f.step(0.5, &x, &Vector2::zeros()).is_err());
    assert!(
        f.step(
            1.1,
            &Vector4::new(f64::NAN, 0.0, 0.0, 0.0),
            &Vector2::zeros()
        )
        .is_err()
    );
    // a finite state far beyond the CLF's range (found by the
    // `constructors` fuzz target, which got u = NaN reported as
    // guaranteed): a typed error, nothing committed
    for far in [-7.59e298, f64::MAX, 1e200] {
        let e = f
            .step(1.05, &Vector4::new(far, 0.45, 0.0, 0.0), &Vector2::zeros())
            .unwrap_err();
        assert!(
            matches!(e, lbcbf::filter::FilterError::NonFiniteInput { .. }),
            "{e}"
        );
    }
    assert_eq!(f.active(), active);
    assert!(
        f.step(1.0, &x, &Vector2::zeros()).is_ok(),
        "the clock was not advanced by failed calls"
    );
    // a failed obstacle update leaves the margin map as it was
    let before = f.map().w_values().to_vec();
    assert!(
        f.map_mut()
            .set_obstacle(0, &Obstacle::ball([1.0, 1.0], f64::NAN))
            .is_err()
    );
    assert!(
        f.map_mut()
            .set_obstacle(99, &Obstacle::ball([1.0, 1.0], 0.2))
            .is_err()
    );
    assert_eq!(f.map().w_values(), &before[..]);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, rng_seed: RngSeed::Fixed(0x0007_0003), ..ProptestConfig::default() })]

    /// Fuzz: arbitrary (often malformed) JSON never panics the world loader.
    #[test]
    fn world_json_loading_never_panics(
        text in "\\PC{0,200}",
        nums in proptest::collection::vec(prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(-1.0), -1e6f64..1e6], 8),
    ) {
        let _ = World::from_json(&text);
        let doc = format!(
            "{{\"bounds_min\": [{}, {}], \"bounds_max\": [{}, {}], \"obstacles\": [{{\"shape\": {{\"type\": \"ball\", \"radius\": {}}}, \"center\": [{}, {}]}}], \"robot_radius\": {}}}",
            nums[0], nums[1], nums[2], nums[3], nums[4], nums[5], nums[6], nums[7]
        );
        let _ = World::from_json(&doc);
    }

    /// Fuzz: arbitrary states, references and times never panic `step`, and
    /// any input it returns is finite and inside U.
    #[test]
    fn step_never_panics_and_stays_in_u(
        calls in proptest::collection::vec((
            prop_oneof![Just(f64::NAN), Just(-1.0), 0.0f64..100.0],
            proptest::collection::vec(prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::MAX), Just(-1e300), -1e3f64..1e3, -3.0f64..3.0], 4),
            proptest::collection::vec(prop_oneof![Just(f64::NAN), -1e6f64..1e6], 2),
        ), 1..20),
    ) {
        let mut f = rover_hw_filter();
        for (t, x, u) in calls {
            if let Ok(out) = f.step(t, &SVector::<f64, 4>::from_column_slice(&x), &Vector2::new(u[0], u[1])) {
                prop_assert!(out.u.iter().all(|v| v.is_finite()));
                prop_assert!(f.model().input_set().contains(&out.u, 0.0));
            }
        }
    }
}
