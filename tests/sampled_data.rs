//! Sampled data, the documented known limitation: a zero-order hold enforces
//! the CBF condition at the ticks only, so `h` dips between them. This test
//! reports the most negative `h` of the rover hardware scenario at 100 Hz
//! and 1 kHz (no delay, no lag, static obstacles: the sampling effect alone,
//! then with the hardware mismatch) and checks what the margin `epsilon`
//! promises: the dip stays inside `-epsilon`, there is no collision, and the
//! faster loop dips less.

use lbcbf::sim::Mismatch;
use lbcbf::sim::scenario::{
    HARDWARE_MISMATCH, ObstacleMotion, SAMPLED_DATA_EPSILON, ScenarioOptions, rover_hw_with,
};

#[test]
fn sampled_data_dips_stay_inside_the_margin_and_shrink_with_the_rate() {
    // the full 60 s horizon: the operator has time to push against C
    let opts = ScenarioOptions {
        seed: 0,
        quick: false,
    };
    let still = ObstacleMotion {
        amplitude: 0.0,
        ..Default::default()
    };
    let mut dips = Vec::new();
    for (label, mismatch) in [
        ("ideal", Mismatch::default()),
        ("delay 20 ms + lag 50 ms", HARDWARE_MISMATCH),
    ] {
        for rate in [100.0, 1000.0] {
            let run = rover_hw_with(&opts, still, mismatch, rate).unwrap();
            let m = &run.metrics;
            println!(
                "sampled data, {label}, {rate} Hz: most negative h = {:.3e}, time h < 0 = {:.2} s, min clearance {:.4} m",
                m.most_negative_h, m.time_h_negative, m.min_clearance
            );
            assert!(!m.collided, "{label} {rate} Hz: collision");
            assert!(
                m.min_h >= -SAMPLED_DATA_EPSILON,
                "{label} {rate} Hz: dip {} beyond -epsilon",
                m.min_h
            );
            dips.push(m.most_negative_h);
        }
    }
    // ideal zero-order hold: 1 kHz dips no more than 100 Hz
    assert!(
        dips[1] >= dips[0],
        "1 kHz dip {} deeper than 100 Hz dip {}",
        dips[1],
        dips[0]
    );
}
