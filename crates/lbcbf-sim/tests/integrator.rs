//! The integrator against closed-form solutions, and its convergence order.

use lbcbf_sim::{Dopri5, Dopri5Settings};
use nalgebra::{Vector1, Vector2};

#[test]
fn harmonic_oscillator_matches_closed_form() {
    let mut ode = Dopri5::new(Dopri5Settings {
        rtol: 1e-10,
        atol: 1e-12,
        h_max: 1.0,
        ..Default::default()
    })
    .unwrap();
    let w = 3.0;
    let y = ode
        .integrate(
            |_, y: &Vector2<f64>| Vector2::new(y[1], -w * w * y[0]),
            0.0,
            10.0,
            &Vector2::new(1.0, 0.0),
            |_, _, _| false,
        )
        .unwrap();
    let exact = Vector2::new((w * 10.0).cos(), -w * (w * 10.0).sin());
    assert!((y - exact).norm() < 1e-8, "{y:?} vs {exact:?}");
    assert!(ode.stats().accepted > 10);
}

#[test]
fn exponential_decay_matches_closed_form() {
    let mut ode = Dopri5::new(Dopri5Settings {
        h_max: 1.0,
        ..Default::default()
    })
    .unwrap();
    let mut samples = Vec::new();
    let y = ode
        .integrate(
            |_, y: &Vector1<f64>| -2.0 * y,
            0.0,
            3.0,
            &Vector1::new(5.0),
            |t, y, _| {
                samples.push((t, y[0]));
                false
            },
        )
        .unwrap();
    assert!((y[0] - 5.0 * (-6.0f64).exp()).abs() < 1e-9);
    for (t, v) in samples {
        assert!((v - 5.0 * (-2.0 * t).exp()).abs() < 1e-8 * 5.0, "t {t}");
    }
}

/// Halving the step divides the error by about `2^5`.
#[test]
fn convergence_order_is_five() {
    let f = |t: f64, y: &Vector2<f64>| Vector2::new(y[1], -y[0] + 0.1 * t.sin());
    let reference = Dopri5::integrate_fixed(f, 0.0, 2.0, &Vector2::new(1.0, 0.0), 4096);
    let e1 = (Dopri5::integrate_fixed(f, 0.0, 2.0, &Vector2::new(1.0, 0.0), 16) - reference).norm();
    let e2 = (Dopri5::integrate_fixed(f, 0.0, 2.0, &Vector2::new(1.0, 0.0), 32) - reference).norm();
    let order = (e1 / e2).log2();
    assert!(
        (4.6..5.6).contains(&order),
        "observed order {order} (errors {e1:e}, {e2:e})"
    );
}

#[test]
fn bad_settings_are_rejected() {
    assert!(
        Dopri5::new(Dopri5Settings {
            rtol: 0.0,
            ..Default::default()
        })
        .is_err()
    );
    assert!(
        Dopri5::new(Dopri5Settings {
            h_min: 1.0,
            h_max: 0.1,
            ..Default::default()
        })
        .is_err()
    );
}
