//! Continuous mode with the naive switching (14) is converged in the
//! integrator: the switching instants are located inside the steps, so the
//! multirotor (V-A, world 1) and the rover (V-C, world 2) at the scenarios'
//! tolerances and at tolerances 1000x tighter agree in position (before
//! the event location they drifted apart by metres on the multirotor).

use lbcbf::sim::scenario::{self, FamilySettings, RunOutput, ScenarioOptions};

/// The largest position gap between two runs at the times both recorded
/// (the reference-hold instants, where every run ends a segment); the
/// position is state components `ix`, `iy`.
fn gap(a: &RunOutput, b: &RunOutput, (ix, iy): (usize, usize)) -> (f64, usize) {
    let mut worst: f64 = 0.0;
    let mut shared = 0;
    let mut j = 0;
    for s in &a.filtered.samples {
        while j < b.filtered.samples.len() && b.filtered.samples[j].t < s.t - 1e-9 {
            j += 1;
        }
        let Some(r) = b.filtered.samples.get(j) else {
            break;
        };
        if (r.t - s.t).abs() <= 1e-9 {
            let d = ((s.x[ix] - r.x[ix]).powi(2) + (s.x[iy] - r.x[iy]).powi(2)).sqrt();
            worst = worst.max(d);
            shared += 1;
        }
    }
    (worst, shared)
}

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
    let (g, n) = gap(&coarse, &fine, (0, 2));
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
    let (g, n) = gap(&coarse, &fine, (0, 1));
    println!(
        "rover: {n} shared times, largest gap {g:.2e} m, {} switches",
        coarse.filtered.switches
    );
    assert!(n > 50 && coarse.filtered.switches > 10);
    assert!(g <= 1e-5, "rover positions apart by {g} m");
}
