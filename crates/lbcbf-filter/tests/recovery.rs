//! A start just outside `C` ([`FilterSettings::recovery_depth`]): refused
//! by default; within the depth, stepped with `guaranteed: false`, and the
//! closed loop (the model integrated by RK4 over each hold) brings `h`
//! back to `>= 0` and keeps it there: the rover at rest facing a disk
//! reverses out (the fallback's way back). Deeper starts are still refused.

use lbcbf_filter::{FilterError, FilterSettings, LinearAlpha, TimingSettings};
use lbcbf_testkit::{rk4_held, rover_hw_arena, rover_hw_filter_with, rover_hw_model};
use nalgebra::{Vector2, Vector4};

const PERIOD: f64 = 0.02;

fn settings(recovery_depth: f64) -> FilterSettings {
    FilterSettings {
        alpha: LinearAlpha { gamma: 1.0 },
        timing: TimingSettings::sampled(1.0 / PERIOD, 0.0, 0.0),
        recovery_depth,
        ..Default::default()
    }
}

/// A state at rest facing the disk at (1.5, 1.5), on the line y = 1.5,
/// where `h` is `target` (bisection between a point inside `C` and the
/// disk's surface).
fn at_depth(target: f64) -> Vector4<f64> {
    let f = rover_hw_filter_with(&rover_hw_arena(), settings(0.0)).unwrap();
    let state = |x: f64| Vector4::new(x, 1.5, 0.0, 0.0);
    let h = |x: f64| f.h_max(&state(x)).unwrap().h;
    let (mut lo, mut hi) = (0.6, 1.25);
    assert!(h(lo) > 0.0 && h(hi) < target, "{} {}", h(lo), h(hi));
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if h(mid) > target { lo = mid } else { hi = mid }
    }
    state(hi)
}

#[test]
fn a_start_just_outside_c_is_brought_back_in() {
    let depth = 1e-3;
    let x0 = at_depth(-0.5 * depth);
    // by default: refused, as ever
    let mut f = rover_hw_filter_with(&rover_hw_arena(), settings(0.0)).unwrap();
    let u_ref = Vector2::new(0.0, 0.0);
    assert!(matches!(
        f.step(0.0, &x0, &u_ref),
        Err(FilterError::StartOutsideSafeSet { .. })
    ));
    // told a depth: stepped, without a guarantee, and h comes back to 0
    let mut f = rover_hw_filter_with(&rover_hw_arena(), settings(depth)).unwrap();
    let (model, _) = rover_hw_model();
    let mut x = x0;
    let h0 = f.h_max(&x).unwrap().h;
    assert!(h0 < 0.0 && h0 >= -depth, "{h0}");
    let mut back_at = None;
    let mut lowest = h0;
    for k in 0..500 {
        let t = k as f64 * PERIOD;
        // the planner asks for rest (speed to 0)
        let rest = Vector2::new((-3.0 * x[2]).clamp(-0.18, 0.18), 0.0);
        let out = f.step(t, &x, &rest).unwrap();
        if k == 0 {
            assert!(!out.guaranteed);
        }
        x = rk4_held(&model, &x, &out.u, PERIOD);
        let h = f.h_max(&x).unwrap().h;
        lowest = lowest.min(h);
        if h >= 0.0 {
            back_at.get_or_insert(t + PERIOD);
        } else if back_at.is_some() {
            panic!("h = {h} at {t} s after coming back into C");
        }
    }
    let back_at = back_at.expect("h never came back to 0");
    assert!(back_at < 5.0, "back in C after {back_at} s");
    // the way back first dips (moving at all raises the CLF's v^2 term),
    // by less than the depth
    assert!(lowest >= h0 - depth, "{lowest} < {h0} - {depth}");
    // and ends at rest inside C
    assert!(x[2].abs() < 1e-3 && f.h_max(&x).unwrap().h >= 0.0, "{x:?}");
    // deeper than the depth: refused
    let mut f = rover_hw_filter_with(&rover_hw_arena(), settings(depth)).unwrap();
    assert!(matches!(
        f.step(0.0, &at_depth(-2.0 * depth), &u_ref),
        Err(FilterError::StartOutsideSafeSet { .. })
    ));
    // a negative or NaN depth is a settings error
    for bad in [-1e-3, f64::NAN] {
        assert!(rover_hw_filter_with(&rover_hw_arena(), settings(bad)).is_err());
    }
}
