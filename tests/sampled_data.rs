//! Sampled data, delay and lag: the rover hardware scenario with the filter
//! told its timing (predictor and hold tightening) keeps `h >= 0` on the
//! continuous trajectory (dense check between samples) at the hardware
//! timing and at a slower, laggier one, with the paper's `epsilon = 1e-6`;
//! the continuous-time filter under the same timing does not (the check can
//! fail). A delay and a lag told 50 % wrong, and the obstacles' speed bound.

use lbcbf::sim::Mismatch;
use lbcbf::sim::scenario::{HardwareTiming, ObstacleMotion, ScenarioOptions, rover_hw_with};

fn run(timing: HardwareTiming) -> lbcbf::sim::Metrics {
    run_at(timing, 1.0)
}

/// The run with the integrator's tolerances scaled by `tolerance_scale`.
fn run_at(timing: HardwareTiming, tolerance_scale: f64) -> lbcbf::sim::Metrics {
    let opts = ScenarioOptions {
        seed: 0,
        quick: false,
        tolerance_scale,
        ..Default::default()
    };
    rover_hw_with(&opts, ObstacleMotion::default(), &timing)
        .unwrap()
        .metrics
}

#[test]
fn told_timing_keeps_h_nonnegative_between_samples() {
    let slow = Mismatch {
        command_delay: 0.03,
        actuator_lag: 0.08,
    };
    let mut variation = Vec::new();
    for timing in [
        HardwareTiming::default(),
        HardwareTiming {
            rate_hz: 50.0,
            truth: slow,
            told: Some(slow),
            ..Default::default()
        },
    ] {
        let m = run(timing);
        println!(
            "{} Hz, delay {} s, lag {} s: min h {:.3e}, time h < 0 {:.3} s, variation {:.3}/s, guaranteed {:.3}",
            timing.rate_hz,
            timing.truth.command_delay,
            timing.truth.actuator_lag,
            m.min_h,
            m.time_h_negative,
            m.input_variation_per_s,
            m.guaranteed_fraction
        );
        assert!(!m.collided);
        assert_eq!(m.input_violations, 0);
        assert!(m.min_h >= 0.0, "{timing:?}: min h = {}", m.min_h);
        assert_eq!(m.time_h_negative, 0.0, "{timing:?}");
        variation.push(m.input_variation_per_s);
    }
    // the limit cycle is gone: at least 5x less input variation than the
    // continuous-time filter under the same timing
    let before = run(HardwareTiming {
        told: None,
        obstacle_speed: 0.0,
        ..Default::default()
    });
    assert!(
        variation[0] * 5.0 <= before.input_variation_per_s,
        "variation {} vs {} before",
        variation[0],
        before.input_variation_per_s
    );
}

#[test]
fn the_continuous_time_filter_leaves_c_under_the_same_timing() {
    // the paper's filter: continuous time, obstacles static between updates
    let m = run(HardwareTiming {
        told: None,
        obstacle_speed: 0.0,
        ..Default::default()
    });
    println!(
        "untold: min h {:.3e}, time h < 0 {:.2} s, variation {:.3}/s",
        m.min_h, m.time_h_negative, m.input_variation_per_s
    );
    assert!(m.min_h < 0.0 && m.time_h_negative > 0.0);
}

#[test]
fn a_delay_and_a_lag_told_50_percent_wrong_still_keep_h_nonnegative_here() {
    // the truth is the hardware's 20 ms and 50 ms; no guarantee covers a
    // wrong model, so this measures this run (docs/experiments.md)
    let truth = HardwareTiming::default().truth;
    for (d, l) in [(0.5, 0.5), (1.5, 1.5), (0.5, 1.5), (1.5, 0.5)] {
        let told = Mismatch {
            command_delay: truth.command_delay * d,
            actuator_lag: truth.actuator_lag * l,
        };
        let m = run(HardwareTiming {
            told: Some(told),
            ..Default::default()
        });
        println!(
            "told delay x{d}, lag x{l}: min h {:.3e}, min clearance {:.4} m, variation {:.3}/s",
            m.min_h, m.min_clearance, m.input_variation_per_s
        );
        assert!(!m.collided && m.input_violations == 0, "{told:?}");
        assert!(
            m.min_h >= 0.0 && m.time_h_negative == 0.0,
            "{told:?}: {}",
            m.min_h
        );
    }
}

#[test]
fn an_obstacle_speed_bound_keeps_h_nonnegative_and_the_input_smooth() {
    // the scenario's obstacles move at up to 0.1 m/s between 10 Hz
    // updates; told that bound (the default), the filter keeps W(q) - L v_o
    // (t - t_map) >= V: h >= 0 on every tolerance, every tick certified,
    // and, with the standing row, an input about as smooth as the untold
    // run's, a little farther from the obstacles
    let untold = run_at(
        HardwareTiming {
            obstacle_speed: 0.0,
            ..Default::default()
        },
        1.0,
    );
    assert_eq!(
        HardwareTiming::default().obstacle_speed,
        ObstacleMotion::default().max_speed
    );
    for scale in [1.0, 0.1] {
        let m = run_at(HardwareTiming::default(), scale);
        println!(
            "obstacle speed told, tolerance x{scale}: min h {:.3e}, min clearance {:.3} m, \
             variation {:.2}/s (untold {:.2}/s, clearance {:.3} m)",
            m.min_h,
            m.min_clearance,
            m.input_variation_per_s,
            untold.input_variation_per_s,
            untold.min_clearance
        );
        assert!(!m.collided && m.input_violations == 0);
        assert!(
            m.min_h >= 0.0 && m.time_h_negative == 0.0,
            "x{scale}: {}",
            m.min_h
        );
        assert_eq!(m.guaranteed_fraction, 1.0);
        assert!(m.input_variation_per_s <= 1.5 * untold.input_variation_per_s);
        assert!(m.min_clearance > untold.min_clearance);
    }
}

#[test]
fn the_paper_scenarios_sampled_at_50_hz_keep_h_nonnegative() {
    use lbcbf::sim::scenario::{FamilySettings, multirotor, rover};
    let opts = ScenarioOptions {
        sampled_rate_hz: Some(50.0),
        ..Default::default()
    };
    let mut runs = vec![(
        "multirotor-1".to_string(),
        multirotor(1, FamilySettings::MULTIROTOR.b, &opts)
            .unwrap()
            .metrics,
    )];
    for w in 1..=4 {
        runs.push((format!("rover-{w}"), rover(w, &opts).unwrap().metrics));
    }
    for (name, m) in runs {
        println!(
            "{name} at 50 Hz: min h {:.3e}, fallbacks {}, goal {:?}",
            m.min_h, m.fallbacks, m.goal_time
        );
        assert!(!m.collided && m.input_violations == 0, "{name}");
        assert!(
            m.min_h >= 0.0 && m.time_h_negative == 0.0,
            "{name}: {}",
            m.min_h
        );
    }
}

#[test]
fn the_rover_sampled_at_50_hz_without_the_slew_limit_keeps_h_nonnegative() {
    // without the slew limit and without the braking look-ahead, the held
    // rover drives into a corner of C and comes to a standstill at its
    // edge (rover-3), where no input of U is certifiable: the ascent
    // fallback once crept out of C there (h < 0 for seconds); the braking
    // box certifies an input, and the look-ahead (the default) and braking
    // on fallback keep h >= 0 as well
    use lbcbf::filter::Fallback;
    use lbcbf::sim::scenario::{HardwareTiming, rover};
    let opts = |fallback, lookahead| ScenarioOptions {
        sampled_rate_hz: Some(50.0),
        hardware: Some(HardwareTiming {
            slew: 0.0,
            lookahead,
            ..Default::default()
        }),
        fallback,
        ..Default::default()
    };
    let one_hold = rover(3, &opts(Fallback::Ascent, false)).unwrap().metrics;
    println!(
        "rover-3 at 50 Hz, no slew limit, one hold: min h {:.3e}, fallbacks {}",
        one_hold.min_h, one_hold.fallbacks
    );
    assert!(
        one_hold.min_h < 1e-3,
        "the run reaches the edge of C: {}",
        one_hold.min_h
    );
    for w in 1..=4 {
        for (name, fallback, lookahead) in [
            ("one hold", Fallback::Ascent, false),
            ("look-ahead", Fallback::Ascent, true),
            ("braking", Fallback::Brake, false),
        ] {
            let m = rover(w, &opts(fallback, lookahead)).unwrap().metrics;
            println!(
                "rover-{w} at 50 Hz, no slew limit, {name}: min h {:.3e}, fallbacks {}",
                m.min_h, m.fallbacks
            );
            assert!(!m.collided && m.input_violations == 0, "rover-{w} {name}");
            assert!(
                m.min_h >= 0.0 && m.time_h_negative == 0.0,
                "rover-{w} {name}: {}",
                m.min_h
            );
        }
    }
}
