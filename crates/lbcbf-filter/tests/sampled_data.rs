//! The sampled-data filter: the delay predictor against an independent
//! fine simulation of the actuator and the plant, and the guarantee
//! `h_j >= 0` between samples (checked on a fine grid inside every hold
//! interval), for zero-order hold, command delay and actuator lag.

use lbcbf_dynamics::{ControlAffine, Rover};
use lbcbf_filter::{FilterSettings, LinearAlpha, Predictor, SwitchingFilter, TimingSettings};
use lbcbf_lyapunov::{Clf, RoverClf};
use lbcbf_testkit::{rover_hw_arena, rover_hw_filter_with, rover_hw_model, uniform};
use nalgebra::{Vector2, Vector4};

/// The true plant of these tests, written independently of the predictor:
/// a queue of `(t_effect, command)`, the lag integrated by explicit Euler
/// with the state (fine steps), the state by RK4 with the input frozen per
/// fine step.
struct Plant {
    x: Vector4<f64>,
    ua: Vector2<f64>,
    uc: Vector2<f64>,
    queue: Vec<(f64, Vector2<f64>, usize)>,
    index: usize,
    t: f64,
    delay: f64,
    lag: f64,
}

impl Plant {
    fn send(&mut self, t: f64, u: Vector2<f64>, index: usize) {
        self.queue.push((t + self.delay, u, index));
    }

    /// Runs to `t1` in steps of `dt`; calls `each(t, x, index in effect)`.
    fn run(
        &mut self,
        model: &Rover,
        t1: f64,
        dt: f64,
        mut each: impl FnMut(f64, &Vector4<f64>, usize),
    ) {
        while self.t < t1 - 1e-12 {
            while let Some(k) = self
                .queue
                .iter()
                .position(|(te, _, _)| *te <= self.t + 1e-12)
            {
                let (_, u, j) = self.queue.remove(k);
                self.uc = u;
                self.index = j;
            }
            let next_event = self.queue.iter().map(|(te, _, _)| *te).fold(t1, f64::min);
            let h = dt.min(next_event - self.t).max(1e-12);
            // the plant and the lag as one ODE in (x, u_a), RK4
            let (uc, lag) = (self.uc, self.lag);
            let f = |z: &(Vector4<f64>, Vector2<f64>)| {
                let ud = if lag > 0.0 {
                    (uc - z.1) / lag
                } else {
                    Vector2::zeros()
                };
                (model.dynamics(&z.0, &z.1), ud)
            };
            let add = |z: &(Vector4<f64>, Vector2<f64>),
                       k: &(Vector4<f64>, Vector2<f64>),
                       c: f64| { (z.0 + k.0 * c, z.1 + k.1 * c) };
            if lag == 0.0 {
                self.ua = uc;
            }
            let z = (self.x, self.ua);
            let k1 = f(&z);
            let k2 = f(&add(&z, &k1, 0.5 * h));
            let k3 = f(&add(&z, &k2, 0.5 * h));
            let k4 = f(&add(&z, &k3, h));
            self.x += (k1.0 + (k2.0 + k3.0) * 2.0 + k4.0) * (h / 6.0);
            self.ua += (k1.1 + (k2.1 + k3.1) * 2.0 + k4.1) * (h / 6.0);
            self.t += h;
            each(self.t, &self.x, self.index);
        }
    }
}

fn plant(x: Vector4<f64>, delay: f64, lag: f64, u0: Vector2<f64>) -> Plant {
    Plant {
        x,
        ua: u0,
        uc: u0,
        queue: Vec::new(),
        index: usize::MAX,
        t: 0.0,
        delay,
        lag,
    }
}

#[test]
fn predictor_matches_a_fine_simulation() {
    let (model, _) = rover_hw_model();
    let (lo, hi) = {
        let (a, b) = model.input_set().bounds().unwrap();
        (*a, *b)
    };
    let mut s = lbcbf_testkit::rng(11);
    for (rate, delay, lag) in [
        (100.0, 0.02, 0.05),
        (50.0, 0.03, 0.08),
        (200.0, 0.0, 0.1),
        (100.0, 0.037, 0.0),
    ] {
        let timing = TimingSettings::sampled(rate, delay, lag);
        let period = 1.0 / rate;
        let u0 = model.equilibrium_input();
        let mut pred = Predictor::<2>::new(timing, u0).unwrap();
        let mut p = plant(Vector4::new(1.0, 1.0, 0.1, 0.3), delay, lag, u0);
        let mut worst = 0.0f64;
        for k in 0..100 {
            let t = k as f64 * period;
            p.run(&model, t, 1e-5, |_, _, _| {});
            pred.advance_to(t);
            let (xp, _) = pred.predict(&model, t, &p.x);
            // the truth: a copy of the plant run to t + delay
            let mut ahead = Plant {
                queue: p.queue.clone(),
                ..plant(p.x, delay, lag, u0)
            };
            ahead.ua = p.ua;
            ahead.uc = p.uc;
            ahead.t = p.t;
            ahead.run(&model, t + delay, 1e-5, |_, _, _| {});
            worst = worst.max((xp - ahead.x).norm());
            let u = Vector2::from_fn(|j, _| lo[j] + uniform(&mut s) * (hi[j] - lo[j]));
            pred.push(t, u).unwrap();
            p.send(t, u, 0);
        }
        println!("rate {rate}, delay {delay}, lag {lag}: prediction error {worst:.2e}");
        assert!(
            worst < 1e-7,
            "rate {rate}, delay {delay}, lag {lag}: prediction error {worst}"
        );
    }
}

fn filter_with(timing: TimingSettings) -> SwitchingFilter<Rover, RoverClf, 4, 2> {
    let settings = FilterSettings {
        alpha: LinearAlpha { gamma: 1.0 },
        delta_t: 0.0,
        timing,
        ..Default::default()
    };
    rover_hw_filter_with(&rover_hw_arena(), settings).unwrap()
}

/// What the closed loops of [`closed_loops`] saw.
#[derive(Debug, Default)]
struct Seen {
    /// `min h_j` of the CBF in effect, over the fine points of intervals
    /// whose command was `guaranteed`.
    min_guaranteed: f64,
    /// The same over all fine points.
    min_all: f64,
    /// Steps whose output was `guaranteed`, of all steps.
    guaranteed: usize,
    steps: usize,
}

/// Closed loops from random safe states with an aggressive reference
/// (full speed at the obstacle in the middle): the plant runs with the true
/// timing, the filter is told `told`.
fn closed_loops(told: TimingSettings, rate: f64, delay: f64, lag: f64, seed: u64) -> Seen {
    closed_loops_for(told, rate, delay, lag, seed, 400)
}

fn closed_loops_for(
    told: TimingSettings,
    rate: f64,
    delay: f64,
    lag: f64,
    seed: u64,
    steps: usize,
) -> Seen {
    let (model, clf) = rover_hw_model();
    let mut filter = filter_with(told);
    let period = 1.0 / rate;
    let mut s = lbcbf_testkit::rng(seed);
    let mut seen = Seen {
        min_guaranteed: f64::INFINITY,
        min_all: f64::INFINITY,
        ..Default::default()
    };
    for _ in 0..6 {
        filter.reset();
        // a random safe start: inside C, moving
        let x0 = loop {
            let x = Vector4::new(
                0.4 + 2.2 * uniform(&mut s),
                0.4 + 2.2 * uniform(&mut s),
                0.15 * uniform(&mut s),
                std::f64::consts::TAU * uniform(&mut s),
            );
            if filter.h_max(&x).is_ok_and(|a| a.h > 0.0) {
                break x;
            }
        };
        let mut p = plant(x0, delay, lag, model.equilibrium_input());
        let target = Vector2::new(1.5, 1.5);
        // per command sent: (its index j, guaranteed)
        let mut sent: Vec<(usize, bool)> = Vec::new();
        for k in 0..steps {
            let t = k as f64 * period;
            let map = filter.map();
            p.run(&model, t, period / 50.0, |_, x, tag| {
                let Some(&(j, ok)) = sent.get(tag) else {
                    return;
                };
                let h = map.w(j) - clf.value_at(x, &map.q(j));
                seen.min_all = seen.min_all.min(h);
                if ok {
                    seen.min_guaranteed = seen.min_guaranteed.min(h);
                }
            });
            let x = p.x;
            let bearing = (target.y - x[1]).atan2(target.x - x[0]);
            let turn = (bearing - x[3]).sin() * 3.0;
            let out = filter.step(t, &x, &Vector2::new(0.18, turn)).unwrap();
            seen.steps += 1;
            seen.guaranteed += usize::from(out.guaranteed);
            sent.push((out.index, out.guaranteed));
            p.send(t, out.u, sent.len() - 1);
        }
    }
    seen
}

#[test]
fn hold_and_delay_keep_h_nonnegative_between_samples() {
    for (rate, delay) in [(100.0, 0.0), (100.0, 0.02), (50.0, 0.03), (50.0, 0.0)] {
        let told = TimingSettings::sampled(rate, delay, 0.0);
        let seen = closed_loops(told, rate, delay, 0.0, 21);
        assert_eq!(
            seen.guaranteed, seen.steps,
            "{rate} Hz, {delay} s: {seen:?}"
        );
        assert!(seen.min_all >= 0.0, "{rate} Hz, {delay} s: {seen:?}");
    }
}

#[test]
fn with_lag_h_stays_nonnegative_where_guaranteed() {
    for (rate, delay, lag) in [(100.0, 0.02, 0.05), (50.0, 0.03, 0.08)] {
        let told = TimingSettings::sampled(rate, delay, lag);
        let seen = closed_loops(told, rate, delay, lag, 23);
        println!("{rate} Hz, {delay} s, {lag} s: {seen:?}");
        // claimed: where the lag-aware row was met
        assert!(seen.min_guaranteed >= 0.0, "{rate} Hz: {seen:?}");
        assert!(seen.min_all >= 0.0, "{rate} Hz: {seen:?}");
        // the lag-aware row (lag_bound.rs) is met on every step of these
        // runs (the check that u_hat_a meets (P), before it, on 60-70 %)
        assert_eq!(seen.guaranteed, seen.steps, "{seen:?}");
    }
}

/// The one-hold condition cannot see what the lag keeps in effect after the
/// next call: under the longest lag the rover-hw campaign draws (100 ms,
/// after a 40 ms delay), the one-hold filter loses its row and `h` goes
/// negative; with the braking look-ahead over five lag time constants,
/// `h` stays nonnegative at every fine point of the independent plant and
/// at most one tick in a thousand finds no input for the row.
#[test]
fn the_braking_lookahead_keeps_h_nonnegative_under_the_longest_lag() {
    let (rate, delay, lag) = (200.0, 0.04, 0.1);
    let one_hold = TimingSettings::sampled(rate, delay, lag);
    let looked = TimingSettings {
        lookahead: 5.0 * lag,
        ..one_hold
    };
    let mut lost = 0;
    for seed in [3, 5, 7] {
        let before = closed_loops_for(one_hold, rate, delay, lag, seed, 1600);
        let after = closed_loops_for(looked, rate, delay, lag, seed, 1600);
        println!("seed {seed}: one hold {before:?}, look-ahead {after:?}");
        lost += usize::from(before.min_all < 0.0 && before.guaranteed < before.steps);
        assert!(after.min_all >= 0.0, "seed {seed}: {after:?}");
        assert!(after.min_guaranteed >= 0.0, "seed {seed}: {after:?}");
        // the look-ahead runs on the model, not on the certified row: a
        // tick can still find no input for the row (measured: 1 of 9,600)
        assert!(
            after.guaranteed * 1000 >= after.steps * 999,
            "seed {seed}: {after:?}"
        );
        assert!(after.guaranteed >= before.guaranteed, "seed {seed}");
    }
    assert_eq!(lost, 3, "the one-hold filter kept h >= 0 on a seed");
}

/// The check can fail: the continuous-time filter under the same delay
/// leaves `C` between (or at) samples.
#[test]
fn the_untightened_filter_dips_below_zero() {
    let seen = closed_loops(TimingSettings::CONTINUOUS, 50.0, 0.03, 0.0, 21);
    assert!(seen.min_all < 0.0, "{seen:?}");
}

#[test]
fn bad_timing_settings_are_typed_errors() {
    use lbcbf_filter::FilterError;
    let bad = [
        TimingSettings::sampled(f64::NAN, 0.0, 0.0),
        TimingSettings::sampled(100.0, -0.01, 0.0),
        TimingSettings::sampled(100.0, 0.0, f64::INFINITY),
        TimingSettings {
            slew: -1.0,
            ..TimingSettings::sampled(100.0, 0.0, 0.0)
        },
        TimingSettings {
            predictor_step: 0.0,
            ..TimingSettings::sampled(100.0, 0.02, 0.0)
        },
        // a delay without a period
        TimingSettings {
            delay: 0.02,
            ..TimingSettings::CONTINUOUS
        },
        // more than 1000 pending commands
        TimingSettings::sampled(1000.0, 2.0, 0.0),
        // more than 1e5 predictor steps over the delay (found by the
        // `constructors` fuzz target: a step that never returned)
        TimingSettings {
            predictor_step: 1e-300,
            ..TimingSettings::sampled(100.0, 0.02, 0.0)
        },
        // a look-ahead in continuous time, negative, or beyond 1e4 periods
        TimingSettings {
            lookahead: 0.1,
            ..TimingSettings::CONTINUOUS
        },
        TimingSettings {
            lookahead: -0.1,
            ..TimingSettings::sampled(100.0, 0.0, 0.0)
        },
        TimingSettings {
            lookahead: 100.01,
            ..TimingSettings::sampled(100.0, 0.0, 0.0)
        },
    ];
    for timing in bad {
        let settings = FilterSettings {
            timing,
            ..Default::default()
        };
        let err = rover_hw_filter_with(&rover_hw_arena(), settings).unwrap_err();
        assert!(
            matches!(err, FilterError::InvalidSetting(lbcbf_validate::InvalidSetting { name, .. }) if name.starts_with("timing.")),
            "{timing:?}: {err:?}"
        );
        // the predictor alone validates as well: the `constructors` fuzz
        // target found it sizing its buffer from an unchecked delay
        let err = Predictor::<2>::new(timing, Vector2::zeros()).unwrap_err();
        assert!(
            matches!(err, FilterError::InvalidSetting(lbcbf_validate::InvalidSetting { name, .. }) if name.starts_with("timing.")),
            "{timing:?}: {err:?}"
        );
    }
    // a clock whose rounding swallows the period (found by the
    // `constructors` fuzz target: at t ~ 1e300 one prediction never ended)
    let mut f = filter_with(TimingSettings::sampled(100.0, 0.02, 0.0));
    let x = Vector4::new(0.5, 0.5, 0.0, 0.0);
    for t in [1e300, -1e17, 5e10] {
        assert!(
            matches!(
                f.step(t, &x, &Vector2::zeros()),
                Err(FilterError::TimeOutOfRange { .. })
            ),
            "t = {t}"
        );
    }
    assert!(
        f.step(1.7e9, &x, &Vector2::zeros()).is_ok(),
        "ROS time in seconds is resolved"
    );
    let p =
        Predictor::<2>::new(TimingSettings::sampled(100.0, 0.02, 0.0), Vector2::zeros()).unwrap();
    let (model, _) = rover_hw_model();
    let _ = p.predict(&model, 1e300, &x); // returns (bounded steps)
    // a delay of 1e300 periods would ask for a buffer no machine has
    let huge = TimingSettings::sampled(1e300, 1e300, 0.0);
    assert!(Predictor::<2>::new(huge, Vector2::zeros()).is_err());
    // calls more often than the period fill the pending buffer: a typed error
    let mut f = filter_with(TimingSettings::sampled(100.0, 0.05, 0.0));
    let x = Vector4::new(0.5, 0.5, 0.0, 0.0);
    let mut err = None;
    for k in 0..20 {
        if let Err(e) = f.step(k as f64 * 1e-4, &x, &Vector2::zeros()) {
            err = Some(e);
            break;
        }
    }
    assert!(
        matches!(
            err,
            Some(FilterError::InvalidSetting(
                lbcbf_validate::InvalidSetting {
                    name: "timing.period",
                    ..
                }
            ))
        ),
        "{err:?}"
    );
}

/// A start inside `C` that the committed input empties before the first
/// command acts (a lag of 100 ms after a delay of 40 ms, driving at the
/// obstacle): refused with a typed error, nothing committed; the same
/// places at rest are accepted.
#[test]
fn starts_the_lag_cannot_save_are_refused() {
    use lbcbf_filter::FilterError;
    let timing = TimingSettings::sampled(50.0, 0.04, 0.1);
    let (mut refused, mut accepted_at_rest) = (0, 0);
    // towards the disk at (1.5, 1.5): the protected disk's edge is 0.5 away
    for k in 0..40 {
        let x0 = 1.0 - 0.002 * k as f64;
        for v in [0.1, 0.2, 0.3] {
            let mut f = filter_with(timing);
            let moving = Vector4::new(x0, 1.5, v, 0.0);
            match f.step(0.0, &moving, &Vector2::zeros()) {
                Err(FilterError::StartNotViable { h }) => {
                    assert!(h >= 0.0, "refused as not viable but outside C: h = {h}");
                    assert_eq!(f.active(), None, "a refused start committed an index");
                    refused += 1;
                    // nothing committed: the same filter starts at rest there
                    let rest = Vector4::new(x0, 1.5, 0.0, 0.0);
                    if f.step(0.0, &rest, &Vector2::zeros()).is_ok() {
                        accepted_at_rest += 1;
                    }
                }
                Err(FilterError::StartOutsideSafeSet { .. }) | Ok(_) => {}
                Err(e) => panic!("{e}"),
            }
        }
    }
    assert!(refused > 0, "no start was refused");
    assert_eq!(
        accepted_at_rest, refused,
        "a place the robot can stand at was refused at rest"
    );
}

/// Told obstacle motion, the braking look-ahead lets every margin fall at
/// `L v_o` over its whole horizon (a new map's `W(q)` is no higher than the
/// bound's): a rover at rest, whose braking plan leaves `h_j` where it is,
/// is accepted where `h >= L v_o H` (plus the hold's tightening) and
/// refused below it, where an obstacle approaching at the told speed would
/// close the margin within the horizon. Untold, every place at rest is
/// accepted.
#[test]
fn the_lookahead_spends_the_told_obstacle_drop_over_its_horizon() {
    use lbcbf_filter::FilterError;
    let horizon = 0.5;
    let timing = TimingSettings {
        lookahead: horizon,
        ..TimingSettings::sampled(200.0, 0.0, 0.1)
    };
    let filter = |speed: f64| {
        let settings = FilterSettings {
            alpha: LinearAlpha { gamma: 1.0 },
            timing,
            obstacle_speed: speed,
            map_interval: 0.1,
            ..Default::default()
        };
        rover_hw_filter_with(&rover_hw_arena(), settings).unwrap()
    };
    let spent = filter(0.1).w_rate() * horizon;
    assert!(spent > 0.0);
    let (mut refused, mut accepted, mut untold) = (0, 0, 0);
    // at rest, facing away from the disk at (1.5, 1.5)
    for k in 0..200 {
        let rest = Vector4::new(1.0 - 0.0005 * k as f64, 1.5, 0.0, std::f64::consts::PI);
        let mut told = filter(0.1);
        let Ok(h) = told.h_max(&rest).map(|a| a.h) else {
            continue;
        };
        if h <= 0.0 {
            continue;
        }
        match told.step(0.0, &rest, &Vector2::zeros()) {
            Ok(out) => {
                assert!(
                    h >= spent,
                    "accepted at rest with h = {h:.3e} below the horizon's drop {spent:.3e}"
                );
                assert!(out.guaranteed);
                accepted += 1;
            }
            Err(FilterError::StartNotViable { .. }) => {
                assert!(
                    h < 1.1 * spent,
                    "refused at rest with h = {h:.3e}, the horizon's drop is {spent:.3e}"
                );
                refused += 1;
            }
            Err(e) => panic!("h = {h}: {e}"),
        }
        untold += usize::from(filter(0.0).step(0.0, &rest, &Vector2::zeros()).is_ok());
    }
    assert!(
        refused > 0 && accepted > 0,
        "{refused} refused, {accepted} accepted"
    );
    assert_eq!(
        untold,
        refused + accepted,
        "untold, a place at rest was refused"
    );
}

/// Found by the `constructors` fuzz target: a turn-rate bound of
/// `f64::MIN_POSITIVE` makes `U` a box narrower than clarabel's tolerance,
/// the last command falls outside it by more than a slew step, and the
/// slew box came out inverted (a panic in `clamp`). The box shrinks to the
/// point of `U` nearest to the last command now. The fuzzer's own input.
#[test]
fn a_slew_box_around_a_command_outside_a_tiny_u_is_well_formed() {
    use lbcbf_dynamics::RoverParams;
    use lbcbf_filter::{FilterBuilder, QpBackend};
    use lbcbf_geometry::{Boundary, Obstacle, World};
    use lbcbf_grid::MarginSettings;
    use lbcbf_lyapunov::RoverClfParams;
    let model = Rover::new(RoverParams {
        a_m: 0.713,
        omega_m: f64::MIN_POSITIVE,
    })
    .unwrap();
    let clf = RoverClf::new(RoverClfParams {
        a_m: 0.713,
        mu_v: 0.2519,
        mu_theta: 1.2858,
        heading: 0.0,
    })
    .unwrap();
    let world = World::new(
        [-0.451, -0.4255],
        [1.669, 3.889],
        vec![Obstacle::square([1.032, 0.712], 0.554)],
        0.0558,
        Some([0.968, 1.64]),
        None,
        Boundary::Walls,
    )
    .unwrap();
    let timing = TimingSettings {
        period: 0.0893,
        delay: 0.0896,
        lag: 0.0484,
        slew: 0.372,
        bound_reuse: 0.186,
        lookahead: 0.0,
        predictor_step: 0.00186,
    };
    let settings = FilterSettings {
        alpha: LinearAlpha { gamma: 2.5079 },
        delta_t: 0.0992,
        backend: QpBackend::Clarabel,
        obstacle_speed: 0.093,
        timing,
        ..Default::default()
    };
    let mut f = FilterBuilder::new(model, clf)
        .spacing(0.13858)
        .margin(MarginSettings {
            b: 0.12858,
            epsilon: 0.0337,
            max_cells: 4096,
            ..Default::default()
        })
        .settings(settings)
        .build::<4, 2>(&world)
        .unwrap();
    let x = Vector4::new(-0.07, -0.07, -0.07, -0.07);
    for t in [0.0093, 0.0186, 0.0279] {
        if let Ok(out) = f.step(t, &x, &Vector2::new(-1.256, -1.256)) {
            assert!(out.u.iter().all(|v| v.is_finite()), "{out:?}");
        }
    }
}

/// Told obstacle motion (static obstacles here, a map time every 100 ms):
/// the full-throttle reference at the middle disk, 200 Hz, from the seeded
/// starts of [`closed_loops`]. Returns `min h` of the time-varying CBF in
/// effect (fine points), the input variation `sum |u_k - u_(k-1)|_1 / time`,
/// and the steps that found no input for the row.
fn told_loops(speed: f64, seed: u64) -> (f64, f64, usize) {
    let (model, clf) = rover_hw_model();
    let rate = 200.0;
    let settings = FilterSettings {
        alpha: LinearAlpha { gamma: 1.0 },
        timing: TimingSettings::sampled(rate, 0.0, 0.0),
        obstacle_speed: speed,
        ..Default::default()
    };
    let mut filter = rover_hw_filter_with(&rover_hw_arena(), settings).unwrap();
    let period = 1.0 / rate;
    let mut s = lbcbf_testkit::rng(seed);
    let (mut min_h, mut variation, mut lost) = (f64::INFINITY, 0.0, 0);
    let steps = 1200;
    for _ in 0..6 {
        filter.reset();
        let x0 = loop {
            let x = Vector4::new(
                0.4 + 2.2 * uniform(&mut s),
                0.4 + 2.2 * uniform(&mut s),
                0.0,
                std::f64::consts::TAU * uniform(&mut s),
            );
            if filter.h_max(&x).is_ok_and(|a| a.h > 0.03) {
                break x;
            }
        };
        let mut p = plant(x0, 0.0, 0.0, model.equilibrium_input());
        let mut sent: Vec<(usize, f64)> = Vec::new();
        let mut last: Option<Vector2<f64>> = None;
        for k in 0..steps {
            let t = k as f64 * period;
            let map = filter.map();
            // the time-varying margin of the command in effect, as sent
            p.run(&model, t, period / 20.0, |_, x, tag| {
                if let Some(&(j, drop)) = sent.get(tag) {
                    min_h = min_h.min(map.w(j) - drop - clf.value_at(x, &map.q(j)));
                }
            });
            if k % 20 == 0 {
                filter.set_map_time(t).unwrap();
            }
            let x = p.x;
            let bearing = (1.5 - x[1]).atan2(1.5 - x[0]);
            let turn = (bearing - x[3]).sin() * 3.0;
            let out = filter.step(t, &x, &Vector2::new(0.18, turn)).unwrap();
            lost += usize::from(!out.guaranteed);
            // h_active includes the drop at the effect instant
            let drop = filter.map().w(out.index) - clf.value_at(&x, &out.q) - out.h_active;
            sent.push((out.index, drop.max(0.0)));
            if let Some(prev) = last {
                variation += (out.u - prev).abs().sum();
            }
            last = Some(out.u);
            p.send(t, out.u, sent.len() - 1);
        }
    }
    (min_h, variation / (6.0 * steps as f64 * period), lost)
}

/// Told the obstacles' speed bound, the filter keeps the time-varying `h`
/// nonnegative and its input about as smooth as untold: where it may stand
/// still until the next map is due, the preferred row lets it (the standing
/// row); the time-varying row alone rocks the rover at the map rate.
#[test]
fn told_obstacle_motion_is_as_smooth_as_untold() {
    for seed in [1, 2] {
        let (h_untold, v_untold, _) = told_loops(0.0, seed);
        let (h_told, v_told, lost) = told_loops(0.1, seed);
        println!(
            "seed {seed}: untold min h {h_untold:.2e}, variation {v_untold:.2}; \
             told min h {h_told:.2e}, variation {v_told:.2}, {lost} steps without the row"
        );
        assert!(h_told >= 0.0, "seed {seed}: min h {h_told}");
        assert!(
            v_told <= 1.5 * v_untold,
            "seed {seed}: variation {v_told} told, {v_untold} untold"
        );
    }
}
