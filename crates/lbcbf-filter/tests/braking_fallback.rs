//! The braking fallback ([`Fallback::Brake`]): the rover's braking input
//! lowers every translate of its CLF (closed form), a rover that a scan
//! puts outside `C` brakes to rest, and a model that cannot brake is
//! refused.

use lbcbf_dynamics::{ControlAffine, PlanarMultirotor};
use lbcbf_filter::{
    Fallback, FilterBuilder, FilterError, FilterSettings, FilterStatus, LinearAlpha, TimingSettings,
};
use lbcbf_lyapunov::Clf;
use lbcbf_testkit::{rng, rover_hw_arena, rover_hw_filter_with, rover_hw_model, uniform};
use nalgebra::{Vector2, Vector4};

#[test]
fn braking_lowers_every_translate_of_the_rover_clf() {
    // Vdot along (a, omega) = (-sign(v) a_m, 0) is -mu_v a_m |v| (the
    // braking point and the heading stay fixed), for every q
    let (model, clf) = rover_hw_model();
    let a_m = model.params().a_m;
    let mu_v = clf.params().mu_v;
    let mut r = rng(7);
    for _ in 0..2000 {
        let x = Vector4::new(
            6.0 * uniform(&mut r) - 3.0,
            6.0 * uniform(&mut r) - 3.0,
            0.5 * uniform(&mut r) - 0.25,
            7.0 * uniform(&mut r) - 3.5,
        );
        let u = model.braking_input(&x, 0.0).unwrap();
        assert_eq!(u[1], 0.0);
        assert_eq!(u[0].abs(), if x[2] == 0.0 { 0.0 } else { a_m });
        let vdot = clf.gradient(&x).dot(&model.dynamics(&x, &u));
        let expected = -mu_v * a_m * x[2].abs();
        assert!(
            (vdot - expected).abs() <= 1e-12,
            "{vdot} vs {expected} at {x:?}"
        );
    }
    // within a hold it stops at rest, never past it
    let x = Vector4::new(0.0, 0.0, 0.001, 0.0);
    let u = model.braking_input(&x, 0.02).unwrap();
    assert!((x[2] + u[0] * 0.02).abs() <= 1e-15);
    assert!(
        model
            .braking_input(&Vector4::new(0.0, 0.0, f64::NAN, 0.0), 0.02)
            .is_none()
    );
}

#[test]
fn a_rover_that_a_scan_puts_outside_c_brakes_to_rest() {
    let period = 0.02;
    let settings = FilterSettings {
        alpha: LinearAlpha { gamma: 1.0 },
        timing: TimingSettings {
            period,
            ..TimingSettings::CONTINUOUS
        },
        fallback: Fallback::Brake,
        ..Default::default()
    };
    let mut f = rover_hw_filter_with(&rover_hw_arena(), settings).unwrap();
    let (model, clf) = rover_hw_model();
    let a_m = model.params().a_m;
    // heading +x at 0.15 m/s through free space
    let mut x = Vector4::new(0.5, 0.6, 0.15, 0.0);
    let u_ref = Vector2::new(a_m, 0.0);
    let first = f.step(0.0, &x, &u_ref).unwrap();
    assert!(first.h_active > 0.0 && first.status != FilterStatus::Fallback);
    // a person appears ahead, 0.1 m from the protected disk (radius 0.25),
    // beyond the braking distance (0.0625 m) but inside the CLF's margin
    f.map_mut()
        .set_scan(&[Vector2::new(0.95, 0.6)], 0.1)
        .unwrap();
    let mut fallbacks = 0;
    let (mut t, substeps) = (0.0, 200);
    let dt = period / substeps as f64;
    for _ in 0..200 {
        t += period;
        let out = f.step(t, &x, &u_ref).unwrap();
        if out.status == FilterStatus::Fallback {
            fallbacks += 1;
            assert_eq!(out.u, model.braking_input(&x, period).unwrap());
            assert!(!out.guaranteed);
        }
        // the zero-order hold, integrated finely (the model is the plant)
        let z = clf.lifted_point(&x);
        for _ in 0..substeps {
            x += model.dynamics(&x, &out.u) * dt;
        }
        if out.status == FilterStatus::Fallback {
            // braking keeps the braking point, up to a_m T^2 / 2 in the
            // last period
            let moved = (clf.lifted_point(&x) - z).norm();
            assert!(moved <= 0.5 * a_m * period * period + 1e-6, "{moved}");
        }
        if x[2].abs() < 1e-9 {
            break;
        }
    }
    assert!(fallbacks > 0);
    assert!(x[2].abs() < 1e-9, "not at rest: {x:?}");
    // short of the person's disk
    assert!(x[0] + 0.25 < 0.95 - 0.1, "{x:?}");
}

#[test]
fn brake_needs_a_model_that_can_stop() {
    let model = PlanarMultirotor::new(Default::default()).unwrap();
    assert!(
        model
            .braking_input(&nalgebra::SVector::zeros(), 0.01)
            .is_none()
    );
    let clf = lbcbf_testkit::multirotor_clf(10.0, 10.0);
    // the braking fallback, and the braking look-ahead
    let brake = FilterSettings {
        fallback: Fallback::Brake,
        ..Default::default()
    };
    let looked = FilterSettings {
        timing: lbcbf_filter::TimingSettings {
            lookahead: 0.1,
            ..lbcbf_filter::TimingSettings::sampled(50.0, 0.0, 0.0)
        },
        ..Default::default()
    };
    for settings in [brake, looked] {
        let built = FilterBuilder::new(model.clone(), clf.clone())
            .spacing(0.25)
            .b(6.0)
            .settings(settings)
            .build::<6, 2>(&rover_hw_arena());
        assert!(matches!(
            built,
            Err(FilterError::NoBrakingInput {
                model: "multirotor"
            })
        ));
    }
}
