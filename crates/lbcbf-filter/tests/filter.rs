//! Switching-filter tests: statuses, the switching clock, selection rules,
//! typed errors with the state left unchanged, inputs always inside U.

use lbcbf_dynamics::{ControlAffine, PlanarMultirotor, Rover, RoverParams};
use lbcbf_filter::{
    Controller, FilterError, FilterSettings, FilterStatus, LinearAlpha, QpBackend, SafetyFiltered,
    Selection, SwitchingFilter,
};
use lbcbf_geometry::{Inflation, RandomGridWorld};
use lbcbf_grid::{MarginMap, MarginSettings};
use lbcbf_lyapunov::{CareSettings, QuadraticClf, RoverClf};
use nalgebra::{SMatrix, SVector, Vector2, Vector4};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

use lbcbf_testkit::RoverFilter;

fn rover_hw_filter(delta_t: f64, selection: Selection, backend: QpBackend) -> RoverFilter {
    lbcbf_testkit::rover_hw_filter(
        &lbcbf_testkit::rover_hw_arena(),
        delta_t,
        selection,
        backend,
    )
}

#[test]
fn statuses_nominal_and_modified() {
    let mut f = rover_hw_filter(0.0, Selection::MaxH, QpBackend::Exact);
    // at rest in open space, a gentle command is nominal
    let x = Vector4::new(0.6, 2.4, 0.0, 0.0);
    let out = f.step(0.0, &x, &Vector2::new(0.01, 0.0)).unwrap();
    assert_eq!(out.status, FilterStatus::Nominal);
    assert_eq!(out.u, Vector2::new(0.01, 0.0));
    assert!(out.h_active >= 0.0 && out.h_max.unwrap() >= out.h_active - 1e-15);
    // full speed at the obstacle: modified, braking
    let x = Vector4::new(0.7, 1.5, 0.15, 0.0);
    let out = f.step(0.1, &x, &Vector2::new(0.18, 0.0)).unwrap();
    assert_eq!(out.status, FilterStatus::Modified);
    assert!(out.h_active >= 0.0);
    assert!(out.u[0] < 0.18);
    // a reference outside U is always projected into U
    let out = f.step(0.2, &x, &Vector2::new(50.0, -9.0)).unwrap();
    assert!(f.model().input_set().contains(&out.u, 0.0));
}

#[test]
fn switching_happens_only_on_the_delta_t_clock() {
    let mut f = rover_hw_filter(0.05, Selection::MaxH, QpBackend::Exact);
    let mut x = Vector4::new(0.5, 0.5, 0.15, 0.3);
    let mut t = 0.0;
    let dt = 0.01;
    let mut last = None;
    while t < 3.0 {
        let out = f.step(t, &x, &Vector2::new(0.18, 0.2)).unwrap();
        if let Some(prev) = last
            && out.index != prev
        {
            let k = (t / 0.05).round();
            assert!(
                (t - k * 0.05).abs() < 1e-9,
                "switched at t = {t}, not on the clock"
            );
        }
        assert_eq!(
            out.h_max.is_some(),
            (t / 0.05 - (t / 0.05).round()).abs() < 1e-9 || t == 0.0
        );
        last = Some(out.index);
        // explicit Euler, only to move the state along
        let xdot = f.model().dynamics(&x, &out.u);
        x += xdot * dt;
        t += dt;
        t = (t * 100.0).round() / 100.0;
    }
}

#[test]
fn bad_input_is_typed_and_leaves_the_state_unchanged() {
    let mut f = rover_hw_filter(0.0, Selection::MaxH, QpBackend::Exact);
    // inside an obstacle: outside C
    let e = f
        .step(0.0, &Vector4::new(1.5, 1.5, 0.0, 0.0), &Vector2::zeros())
        .unwrap_err();
    assert!(matches!(e, FilterError::StartOutsideSafeSet { h } if h < 0.0));
    assert_eq!(f.active(), None);
    let x = Vector4::new(0.6, 2.4, 0.0, 0.0);
    f.step(1.0, &x, &Vector2::zeros()).unwrap();
    let active = f.active();
    let e = f.step(0.5, &x, &Vector2::zeros()).unwrap_err();
    assert_eq!(
        e,
        FilterError::TimeWentBackwards {
            t: 0.5,
            previous: 1.0
        }
    );
    let e = f
        .step(
            1.1,
            &Vector4::new(0.6, f64::NAN, 0.0, 0.0),
            &Vector2::zeros(),
        )
        .unwrap_err();
    assert!(matches!(
        e,
        FilterError::NonFinite(lbcbf_validate::NonFinite {
            what: "state",
            index: 1,
            ..
        })
    ));
    let e = f
        .step(1.1, &x, &Vector2::new(f64::INFINITY, 0.0))
        .unwrap_err();
    assert!(matches!(
        e,
        FilterError::NonFinite(lbcbf_validate::NonFinite {
            what: "reference",
            index: 0,
            ..
        })
    ));
    let e = f.step(f64::NAN, &x, &Vector2::zeros()).unwrap_err();
    assert!(matches!(
        e,
        FilterError::NonFinite(lbcbf_validate::NonFinite { what: "time", .. })
    ));
    let e = f
        .step_slice(1.1, &[0.6, 2.4, 0.0], &[0.0, 0.0])
        .unwrap_err();
    assert_eq!(
        e,
        FilterError::DimensionMismatch {
            what: "state",
            expected: 4,
            got: 3
        }
    );
    let e = f
        .step_slice(1.1, &[0.6, 2.4, 0.0, 0.0], &[0.0])
        .unwrap_err();
    assert_eq!(
        e,
        FilterError::DimensionMismatch {
            what: "reference",
            expected: 2,
            got: 1
        }
    );
    assert_eq!(f.active(), active);
    // the clock still reads 1.0: 1.0 itself is accepted
    f.step(1.0, &x, &Vector2::zeros()).unwrap();
    let clf = RoverClf::new(Default::default()).unwrap();
    let world = RandomGridWorld::rover().generate(0).unwrap();
    let map = MarginMap::build(
        &world,
        &clf,
        0.25,
        MarginSettings {
            b: f64::INFINITY,
            ..Default::default()
        },
    )
    .unwrap();
    let d = FilterSettings::default();
    for (bad, field) in [
        (FilterSettings { delta_t: -1.0, ..d }, "delta_t"),
        (
            FilterSettings {
                obstacle_speed: -0.1,
                ..d
            },
            "obstacle_speed",
        ),
        (
            FilterSettings {
                map_interval: f64::NAN,
                ..d
            },
            "map_interval",
        ),
    ] {
        let model = Rover::new(RoverParams::SIMULATION).unwrap();
        let e = SwitchingFilter::new(model, clf.clone(), map.clone(), bad).unwrap_err();
        assert!(
            matches!(
                e,
                FilterError::InvalidSetting(lbcbf_validate::InvalidSetting { name, .. }) if name == field
            ),
            "{field}: {e:?}"
        );
    }
}

#[test]
fn safety_filtered_controller_wraps_a_reference() {
    let filter = rover_hw_filter(0.01, Selection::MaxH, QpBackend::Exact);
    let operator = |_t: f64, _x: &SVector<f64, 4>| Vector2::new(0.18, 0.0);
    let mut safe = SafetyFiltered::new(operator, filter);
    let u = safe.control(0.0, &Vector4::new(0.7, 1.5, 0.15, 0.0));
    assert!(safe.last_error().is_none(), "{:?}", safe.last_error());
    assert!(u[0] < 0.18);
    assert_eq!(safe.last_reference(), &Vector2::new(0.18, 0.0));
    assert!(safe.last_output().is_some() && safe.last_error().is_none());
    // a failing step returns the equilibrium input and keeps the error
    let u = safe.control(0.01, &Vector4::new(f64::NAN, 1.5, 0.2, 0.0));
    assert_eq!(u, Vector2::zeros());
    assert!(safe.last_error().is_some());
}

#[test]
fn multirotor_filter_uses_absolute_inputs_around_hover() {
    let m = PlanarMultirotor::new(Default::default()).unwrap();
    let (clf, _) = QuadraticClf::from_lqr(
        &m,
        &(SMatrix::<f64, 6, 6>::identity() * 10.0),
        &(SMatrix::<f64, 2, 2>::identity() * 10.0),
        &CareSettings::default(),
    )
    .unwrap();
    let world = RandomGridWorld::multirotor().generate(0).unwrap();
    let s = MarginSettings {
        b: 6.0,
        inflation: Inflation::InfNormBox,
        ..Default::default()
    };
    let map = MarginMap::build(&world, &clf, 0.5, s).unwrap();
    let settings = FilterSettings {
        alpha: LinearAlpha { gamma: 10.0 },
        ..Default::default()
    };
    let mut f = SwitchingFilter::new(m, clf, map, settings).unwrap();
    let start = world.start().unwrap();
    let x = SVector::<f64, 6>::from([start.x, 0.0, start.y, 0.0, 0.0, 0.0]);
    let hover = f.model().equilibrium_input();
    let out = f.step(0.0, &x, &hover).unwrap();
    assert_eq!(
        out.status,
        FilterStatus::Nominal,
        "hovering in free space is safe"
    );
    let out = f.step(0.0, &x, &Vector2::new(0.0, 0.0)).unwrap();
    assert!(f.model().input_set().contains(&out.u, 0.0));
}

fn rover_state() -> impl Strategy<Value = SVector<f64, 4>> {
    (0.3f64..2.7, 0.3f64..2.7, -0.3f64..0.3, -3.2f64..3.2)
        .prop_map(|(a, b, c, d)| Vector4::new(a, b, c, d))
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 64,
        rng_seed: RngSeed::Fixed(0x0004_0002),
        ..ProptestConfig::default()
    })]

    /// Whatever the state and reference, the input is finite and inside U;
    /// the exact and clarabel backends agree; inside C the QP is feasible
    /// (Theorem 2).
    #[test]
    fn input_always_inside_u_and_backends_agree(
        x in rover_state(), u_ref in (-5.0f64..5.0, -5.0f64..5.0), sel in 0usize..3,
    ) {
        let selection = [Selection::MaxH, Selection::Hysteresis { eta: 0.01 }, Selection::LeastIntervention { window: 2 }][sel];
        let mut exact = rover_hw_filter(0.0, selection, QpBackend::Exact);
        let mut clar = rover_hw_filter(0.0, selection, QpBackend::Clarabel);
        let u_ref = Vector2::new(u_ref.0, u_ref.1);
        match (exact.step(0.0, &x, &u_ref), clar.step(0.0, &x, &u_ref)) {
            (Ok(a), Ok(b)) => {
                prop_assert!(a.u.iter().all(|v| v.is_finite()));
                prop_assert!(exact.model().input_set().contains(&a.u, 0.0));
                if matches!(selection, Selection::LeastIntervention { .. }) {
                    // near-ties between candidates may resolve differently
                    prop_assert!(((a.u - u_ref).norm() - (b.u - u_ref).norm()).abs() <= 1e-6);
                } else {
                    prop_assert_eq!(a.index, b.index);
                }
                if a.index == b.index {
                    prop_assert!((a.u - b.u).norm() <= 1e-6, "exact {:?} clarabel {:?}", a.u, b.u);
                }
                prop_assert!(a.h_active >= 0.0);
                prop_assert_ne!(a.status, FilterStatus::Fallback, "Theorem 2: feasible inside C");
            }
            (Err(FilterError::StartOutsideSafeSet { .. }), Err(FilterError::StartOutsideSafeSet { .. })) => {}
            (a, b) => prop_assert!(false, "backends disagree: {a:?} vs {b:?}"),
        }
    }
}
