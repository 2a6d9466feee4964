//! Continuous mode with the naive switching (14) is converged in the
//! integrator: the switching instants are located inside the steps, so the
//! multirotor (V-A, world 1) and the rover (V-C, world 2) at the scenarios'
//! tolerances and at tolerances 1000x tighter agree in position (before
//! the event location they drifted apart by metres on the multirotor).

use lbcbf::sim::scenario::{self, FamilySettings, ScenarioOptions};

fn opts(tolerance_scale: f64) -> ScenarioOptions {
    ScenarioOptions {
        seed: 0,
        quick: true,
        tolerance_scale,
        ..Default::default()
    }
}

#[test]
fn switching_instants_do_not_depend_on_the_step_size() {
    let b = FamilySettings::MULTIROTOR.b;
    let coarse = scenario::multirotor(1, b, &opts(1.0)).unwrap();
    let fine = scenario::multirotor(1, b, &opts(1e-3)).unwrap();
    // the multirotor's state is (px, vx, py, vy, theta, omega)
    let (g, n) = coarse.filtered.largest_position_gap(&fine.filtered, (0, 2));
    println!(
        "multirotor: {n} shared times, largest gap {g:.2e} m, {} switches",
        coarse.filtered.switches
    );
    assert!(n > 50 && coarse.filtered.switches > 10);
    assert!(g <= 1e-6, "multirotor positions apart by {g} m");
    assert!(
        coarse.metrics.min_h >= -1e-6,
        "min h {}",
        coarse.metrics.min_h
    );

    let coarse = scenario::rover(2, &opts(1.0)).unwrap();
    let fine = scenario::rover(2, &opts(1e-3)).unwrap();
    // the rover's state is (px, py, v, theta)
    let (g, n) = coarse.filtered.largest_position_gap(&fine.filtered, (0, 1));
    println!(
        "rover: {n} shared times, largest gap {g:.2e} m, {} switches",
        coarse.filtered.switches
    );
    assert!(n > 50 && coarse.filtered.switches > 10);
    assert!(g <= 1e-5, "rover positions apart by {g} m");
}
