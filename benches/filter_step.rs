//! The whole filter step (argmax + QP) on states along closed-loop
//! trajectories, exact solver vs the clarabel path.

mod common;

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use lbcbf::dynamics::ControlAffine;
use lbcbf::filter::{QpBackend, SwitchingFilter};
use lbcbf::lyapunov::Clf;
use nalgebra::SVector;

fn bench_step<S, C, const N: usize, const M: usize>(
    c: &mut Criterion,
    name: &str,
    make: impl Fn(QpBackend) -> SwitchingFilter<S, C, N, M>,
    states: &[SVector<f64, N>],
    u_ref: SVector<f64, M>,
) where
    S: ControlAffine<N, M>,
    C: Clf<N>,
{
    let mut g = c.benchmark_group(format!("filter_step/{name}"));
    for (label, backend) in [
        ("exact", QpBackend::Exact),
        ("clarabel", QpBackend::Clarabel),
    ] {
        let mut f = make(backend);
        let mut t = 0.0;
        let mut k = 0;
        g.bench_function(label, |b| {
            b.iter(|| {
                t += 1e-3;
                k += 1;
                f.step(t, black_box(&states[k % states.len()]), black_box(&u_ref))
                    .map(|o| o.u[0])
                    .unwrap_or(f64::NAN)
            })
        });
    }
    g.finish();
}

fn filter_step(c: &mut Criterion) {
    bench_step(
        c,
        "multirotor",
        common::multirotor_filter,
        &common::trajectory_states::<6>("multirotor"),
        SVector::<f64, 2>::new(2.0, 0.0),
    );
    bench_step(
        c,
        "cartpole",
        common::cartpole_filter,
        &common::trajectory_states::<4>("cartpole"),
        SVector::<f64, 1>::new(2.0),
    );
    bench_step(
        c,
        "rover",
        common::rover_filter,
        &common::trajectory_states::<4>("rover"),
        SVector::<f64, 2>::new(1.0, 0.5),
    );
    bench_step(
        c,
        "rover_hw",
        common::rover_hw_filter,
        &common::trajectory_states::<4>("rover-hw"),
        {
            let p = lbcbf::dynamics::RoverParams::HARDWARE;
            SVector::<f64, 2>::new(p.a_m, p.omega_m)
        },
    );
}

/// The rover hardware step at 100 Hz: the continuous-time filter (the
/// baseline) against the one told the hardware timing (prediction over
/// the 20 ms delay with the 50 ms lag, hold tightening, slew box), each
/// without and with a model-error bound, and with the braking look-ahead
/// of the scenario (`lookahead`, against `predicted`: the one-hold step).
fn timed_step(c: &mut Criterion) {
    use lbcbf::filter::{ModelError, TimingSettings};
    use lbcbf::sim::scenario::{HARDWARE_RATE_HZ, HardwareTiming};
    let states = common::trajectory_states::<4>("rover-hw");
    let p = lbcbf::dynamics::RoverParams::HARDWARE;
    let u_ref = SVector::<f64, 2>::new(p.a_m, p.omega_m);
    // the scenario's own timing (delay, lag, slew, bound reuse, braking
    // look-ahead), and the same without the look-ahead (one hold)
    let looked = HardwareTiming::default().filter_timing();
    let told = TimingSettings {
        lookahead: 0.0,
        ..looked
    };
    // a model-error bound as the MuJoCo base's (sim/mujoco/identified.json)
    let err = ModelError::new(&[0.004, 0.004, 0.29, 0.42]).expect("a valid bound");
    let mut g = c.benchmark_group("filter_step/rover_hw_100hz");
    for (label, timing, model_error) in [
        ("continuous", TimingSettings::CONTINUOUS, ModelError::NONE),
        ("continuous_model_error", TimingSettings::CONTINUOUS, err),
        ("predicted", told, ModelError::NONE),
        ("predicted_model_error", told, err),
        ("lookahead", looked, ModelError::NONE),
    ] {
        let mut f = common::rover_hw_filter_timed(timing);
        f.set_model_error(model_error);
        let mut t = 0.0;
        let mut k = 0;
        g.bench_function(label, |b| {
            b.iter(|| {
                t += 1.0 / HARDWARE_RATE_HZ;
                k += 1;
                f.step(t, black_box(&states[k % states.len()]), black_box(&u_ref))
                    .map(|o| o.u[0])
                    .unwrap_or(f64::NAN)
            })
        });
    }
    g.finish();
}

criterion_group!(benches, filter_step, timed_step);
criterion_main!(benches);
