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
