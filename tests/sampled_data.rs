//! Sampled data, delay and lag: the rover hardware scenario with the filter
//! told its timing (predictor and hold tightening) keeps `h >= 0` on the
//! continuous trajectory (dense check between samples) at the hardware
//! timing and at a slower, laggier one, with the paper's `epsilon = 1e-6`;
//! the continuous-time filter under the same timing does not (the check can
//! fail).

use lbcbf::sim::Mismatch;
use lbcbf::sim::scenario::{HardwareTiming, ObstacleMotion, ScenarioOptions, rover_hw_with};

fn run(timing: HardwareTiming) -> lbcbf::sim::Metrics {
    let opts = ScenarioOptions {
        seed: 0,
        quick: false,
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
    let m = run(HardwareTiming {
        told: None,
        ..Default::default()
    });
    println!(
        "untold: min h {:.3e}, time h < 0 {:.2} s, variation {:.3}/s",
        m.min_h, m.time_h_negative, m.input_variation_per_s
    );
    assert!(m.min_h < 0.0 && m.time_h_negative > 0.0);
}
