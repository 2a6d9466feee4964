//! `SwitchingFilter::offer_map`: an offered map (a re-centred window) is
//! swapped in only at a step whose state lies in its `C`, and the filter
//! then tracks a CBF of the new map with `h_j >= 0`.

use lbcbf_dynamics::{Rover, RoverParams};
use lbcbf_filter::{FilterSettings, LinearAlpha, SwitchingFilter};
use lbcbf_geometry::{Boundary, Obstacle, World};
use lbcbf_grid::{MarginMap, MarginSettings};
use lbcbf_lyapunov::{RoverClf, RoverClfParams};
use nalgebra::{Vector2, Vector4};

fn window(x0: f64) -> World {
    World::new(
        [x0, 0.0],
        [x0 + 3.0, 3.0],
        vec![Obstacle::ball([x0 + 1.5, 0.6], 0.2)],
        0.2,
        None,
        None,
        Boundary::Walls,
    )
    .unwrap()
}

/// The rover's CLF, the margin settings, and the maps of the windows at
/// `x = 0` and `x = 2`.
fn windows() -> (RoverClf, MarginSettings, MarginMap, MarginMap) {
    let clf = RoverClf::new(RoverClfParams {
        a_m: 0.18,
        ..Default::default()
    })
    .unwrap();
    let margin = MarginSettings {
        b: 0.1,
        ..Default::default()
    };
    let a = MarginMap::build(&window(0.0), &clf, 0.05, margin).unwrap();
    let b = MarginMap::build(&window(2.0), &clf, 0.05, margin).unwrap();
    (clf, margin, a, b)
}

#[test]
fn swaps_only_where_the_state_is_in_the_new_c() {
    let (clf, margin, a, b) = windows();
    let model = Rover::new(RoverParams::HARDWARE).unwrap();
    let settings = FilterSettings {
        alpha: LinearAlpha { gamma: 1.0 },
        ..Default::default()
    };
    let mut f = SwitchingFilter::new(model, clf.clone(), a, settings).unwrap();
    let u_ref = Vector2::new(0.1, 0.0);
    // at x = 1 the new window (x >= 2) does not contain the robot: no swap
    let x = Vector4::new(1.0, 1.5, 0.0, 0.0);
    f.step(0.0, &x, &u_ref).unwrap();
    f.offer_map(b.clone()).unwrap();
    for k in 1..20 {
        let out = f.step(k as f64 * 0.01, &x, &u_ref).unwrap();
        assert!(out.h_active >= 0.0);
        assert_eq!(f.map_swaps(), 0);
        assert!(f.map_offered());
    }
    assert!(
        b.argmax(&clf, &x, None).unwrap().h < 0.0,
        "the test needs x outside the new C"
    );
    // at x = 2.8 it does: the next step swaps and selects h_j >= 0 there
    let x = Vector4::new(2.8, 1.5, 0.05, 0.0);
    let out = f.step(0.5, &x, &u_ref).unwrap();
    assert_eq!(f.map_swaps(), 1);
    assert!(!f.map_offered());
    assert!(out.h_active >= 0.0);
    assert!(
        (out.q.x - 2.0).abs() < 3.0 && out.q.x >= 2.0,
        "the active q is in the new window"
    );
    assert_eq!(f.map(), &b);
    // a map for another CLF is refused
    let other = RoverClf::new(RoverClfParams {
        a_m: 0.5,
        ..Default::default()
    })
    .unwrap();
    let c = MarginMap::build(&window(2.0), &other, 0.05, margin).unwrap();
    assert!(f.offer_map(c).is_err());
}

/// With the braking look-ahead a swap also waits until braking from the
/// effect state keeps the new map's `h_j >= 0` over the look-ahead (the
/// delay and the lag acting): driving at the new window's wall at 0.2 m/s
/// under a 40 ms delay and a 100 ms lag, some places inside the new `C`
/// are not viable yet, and the offer is kept; without the look-ahead the
/// same places swap, and at rest every one of them swaps.
#[test]
fn with_the_lookahead_a_swap_waits_until_braking_can_keep_the_new_c() {
    use lbcbf_filter::TimingSettings;
    let (clf, _, a, b) = windows();
    let one_hold = TimingSettings::sampled(200.0, 0.04, 0.1);
    let swapped = |timing: TimingSettings, x: Vector4<f64>| {
        let model = Rover::new(RoverParams::HARDWARE).unwrap();
        let settings = FilterSettings {
            alpha: LinearAlpha { gamma: 1.0 },
            timing,
            ..Default::default()
        };
        let mut f = SwitchingFilter::new(model, clf.clone(), a.clone(), settings).unwrap();
        let Ok(first) = f.step(0.0, &x, &Vector2::zeros()) else {
            return None;
        };
        assert!(first.h_active >= 0.0);
        f.offer_map(b.clone()).unwrap();
        let out = f.step(0.005, &x, &Vector2::zeros()).unwrap();
        assert!(out.h_active >= 0.0, "{out:?}");
        assert_eq!(
            f.map_offered(),
            f.map_swaps() == 0,
            "the offer is kept until a swap"
        );
        Some(f.map_swaps() == 1)
    };
    let looked = TimingSettings {
        lookahead: 0.3,
        ..one_hold
    };
    let (mut waited, mut compared) = (0, 0);
    for k in 0..60 {
        // facing the new window's wall at x = 2
        let px = 2.05 + 0.01 * k as f64;
        let moving = Vector4::new(px, 1.5, 0.2, std::f64::consts::PI);
        let (Some(with), Some(without)) = (swapped(looked, moving), swapped(one_hold, moving))
        else {
            continue;
        };
        compared += 1;
        if without && !with {
            waited += 1;
            let rest = Vector4::new(px, 1.5, 0.0, std::f64::consts::PI);
            assert_eq!(swapped(looked, rest), Some(true), "at rest at x = {px}");
        }
        // the look-ahead only ever delays a swap
        assert!(
            without || !with,
            "x = {px}: swapped with the look-ahead only"
        );
    }
    assert!(compared > 0);
    assert!(
        waited > 0,
        "no swap waited for the look-ahead ({compared} places)"
    );
}

/// The scan layer goes with a map swap: a box that only the range sensor
/// sees (its hits set on the current map, the offered window built without
/// them) is in the new map's `C` from the swap on, and the rover driven at
/// it by full acceleration stops short of it after the swap although no
/// scan is set again.
#[test]
fn the_scan_layer_survives_a_map_swap() {
    let (clf, _, a, b) = windows();
    let model = Rover::new(RoverParams::HARDWARE).unwrap();
    let settings = FilterSettings {
        alpha: LinearAlpha { gamma: 1.0 },
        ..Default::default()
    };
    let mut f = SwitchingFilter::new(model.clone(), clf.clone(), a, settings).unwrap();
    // the box's face at x = 2.9, only in the scan
    let hits: Vec<Vector2<f64>> = (0..13)
        .map(|k| Vector2::new(2.9, 1.2 + 0.05 * k as f64))
        .collect();
    let rho = 0.02;
    f.map_mut().set_scan(&hits, rho).unwrap();
    assert!(f.map().scan_points() > 0);
    let mut x = Vector4::new(2.3, 1.5, 0.05, 0.0);
    let u_ref = Vector2::new(0.18, 0.0);
    let out = f.step(0.0, &x, &u_ref).unwrap();
    assert!(out.h_active >= 0.0);
    assert_eq!(
        b.scan_points(),
        0,
        "the offered window has no scan of its own"
    );
    let mut scanned = b.clone();
    scanned.set_scan(&hits, rho).unwrap();
    let (h_bare, h_scanned) = (
        b.argmax(&clf, &x, None).unwrap().h,
        scanned.argmax(&clf, &x, None).unwrap().h,
    );
    assert!(
        h_scanned >= 0.0,
        "the test needs x in the new C with the scan"
    );
    assert!(
        h_scanned < h_bare - 1e-3,
        "the test needs the scan to lower h at x: {h_scanned} vs {h_bare}"
    );
    f.offer_map(b).unwrap();
    let dt = 0.01;
    let mut t = 0.0;
    let mut clearance = f64::INFINITY;
    for k in 0..600 {
        t += dt;
        let out = f.step(t, &x, &u_ref).unwrap();
        if k == 0 {
            assert_eq!(f.map_swaps(), 1, "x is in the new C: the first step swaps");
            assert_eq!(f.map().scan_hits(), hits.as_slice());
            assert!(f.map().scan_points() > 0, "the swap kept the scan layer");
            let now = f.h_max(&x).unwrap().h;
            assert!(
                (now - h_scanned).abs() < 1e-9,
                "h after the swap counts the scan: {now} vs {h_scanned}"
            );
        }
        assert!(out.h_active >= -1e-9, "step {k}: {out:?}");
        // the plant: the model itself, RK4 over the step
        let u = out.u;
        x = lbcbf_testkit::rk4_held(&model, &x, &u, dt);
        let d = hits
            .iter()
            .map(|p| (p - x.fixed_rows::<2>(0)).norm())
            .fold(f64::INFINITY, f64::min);
        clearance = clearance.min(d - 0.2 - rho);
    }
    assert!(
        clearance >= 0.0,
        "the rover's disk reached the scanned box: clearance {clearance}"
    );
    assert!(x[0] > 2.4, "the rover moved toward the box: x = {x}");
}
