//! The controller's timing: zero-order-hold period, command delay and
//! actuator lag, as the filter is told them.

use crate::error::FilterError;
use crate::switching_filter::MAX_LOOKAHEAD_HOLDS;
use lbcbf_validate::{Validate, require};

/// The timing of a digital controller, as known to the filter
/// ([`crate::FilterSettings::timing`]).
///
/// With `period = 0` (the default) the filter is a continuous-time one (the
/// paper's setting): the CBF condition is imposed at the state it is given.
/// With `period = T > 0` the filter assumes that its output is held
/// (zero-order hold) for `T`, that it takes effect `delay` seconds after the
/// call, and that the actuator follows its command with a first-order lag of
/// time constant `lag`. It then
///
/// 1. **predicts** the state (and the lagged applied input) at the instant
///    `t + delay` the new command takes effect, from the commands already
///    sent but not yet applied ([`crate::Predictor`]);
/// 2. imposes the CBF condition there, **tightened** so that `h_j` stays
///    nonnegative between samples, not only at them:
///
/// ```text
/// dh_j/dx (f + g u) >= -min(alpha(h_j), h_j / T) + nu,   nu = M T / 2
/// ```
///
/// with `M` a rigorous bound (interval arithmetic) on `|d/dt hdot_j|` at a
/// fixed input over the box the state can reach in `T`.
///
/// The guarantee and its assumptions are in the crate docs (*Sampled data,
/// delay and lag*).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimingSettings {
    /// The hold period `T >= 0` \[s\] (`1 / rate`). `0`: continuous time.
    /// Default `0`.
    pub period: f64,
    /// The command delay `tau >= 0` \[s\] from the call to the instant the
    /// command takes effect. Only with `period > 0`. Default `0`.
    pub delay: f64,
    /// The actuator's first-order lag time constant `lambda >= 0` \[s\]
    /// (`0`: none). Only with `period > 0`. Default `0`.
    pub lag: f64,
    /// A slew limit on the command (`0`: none): between two calls the
    /// command moves by at most `slew * (u_max - u_min) * period` per
    /// component, a box kept inside the exact QP. Smoothness is second to
    /// safety: when no input in the slew box meets the CBF condition, the
    /// limit is dropped for that call. Default `0`.
    pub slew: f64,
    /// How far the box over which `M` is bounded reaches beyond one
    /// period's reach, relative to its width (`>= 0`): the bound is cached
    /// and reused while the state's reach stays in the box. Bigger reuses it
    /// longer (cheaper steps), smaller is tighter (less conservative `nu`).
    /// Measured on rover-hw at 100 Hz (bench
    /// `filter_step/rover_hw_100hz/predicted`, the 60 s run with its
    /// obstacles untold): `2` costs 2.4 µs a step, `12` costs 0.93 µs with
    /// `min h` 7.7e-4 instead of 3.9e-4; at 50 Hz on the rover, `12` holds the rover far from
    /// the goals. Default `2`.
    pub bound_reuse: f64,
    /// The horizon \[s\] of the braking look-ahead (`0`: none; only with
    /// `period > 0` and a model with a braking input,
    /// [`lbcbf_dynamics::ControlAffine::braking_input`]). With `lookahead > 0`
    /// the filter keeps an input only if, after its hold, the model's
    /// braking input (recomputed every `0.2 lag`, rounded up to whole
    /// periods, the lag acting) keeps `h_j >= nu T` for `lookahead`
    /// seconds (told obstacle motion,
    /// [`crate::FilterSettings::obstacle_speed`], lowering every margin at
    /// `L v_o` over the whole horizon); otherwise it moves the input
    /// towards braking (the crate docs, *Braking look-ahead*). The one-hold
    /// condition cannot see that the lag keeps the input it applies now in
    /// effect after the next call. A few lag time constants see most of
    /// what the lag commits (two: all but `e^-2`); for the rover, braking at
    /// `a_m` keeps the braking point of its CLF fixed once the lag has
    /// settled. At most 10,000 periods. Default `0`.
    pub lookahead: f64,
    /// The longest integration step of the predictor \[s\] (classical
    /// Runge–Kutta 4 on `[t, t + delay]`), at least `delay / 100000`.
    /// Default `0.005`.
    pub predictor_step: f64,
}

impl Default for TimingSettings {
    fn default() -> Self {
        Self::CONTINUOUS
    }
}

/// The most RK4 steps one prediction over the delay may take: bounds the
/// step's cost whatever the settings (`delay / predictor_step`).
pub(crate) const MAX_PREDICTOR_STEPS: usize = 100_000;

impl TimingSettings {
    /// Continuous time: no hold, no delay, no lag.
    pub const CONTINUOUS: Self = Self {
        period: 0.0,
        delay: 0.0,
        lag: 0.0,
        slew: 0.0,
        bound_reuse: 2.0,
        lookahead: 0.0,
        predictor_step: 0.005,
    };

    /// A zero-order hold at `rate_hz` with `delay` and `lag` \[s\].
    pub fn sampled(rate_hz: f64, delay: f64, lag: f64) -> Self {
        Self {
            period: 1.0 / rate_hz,
            delay,
            lag,
            ..Self::CONTINUOUS
        }
    }

    /// Whether this is a sampled-data setting (`period > 0`).
    pub fn is_sampled(&self) -> bool {
        self.period > 0.0
    }

    /// How many commands can be pending (sent, not yet in effect) when the
    /// calls come every `period`: `ceil(delay / period) + 2` (one for rounding of the call times).
    pub fn pending_capacity(&self) -> usize {
        if self.is_sampled() {
            (self.delay / self.period - 1e-9).ceil().max(0.0) as usize + 2
        } else {
            1
        }
    }
}

impl Validate for TimingSettings {
    type Error = FilterError;

    /// Checks every field against its documented range. A delay or lag
    /// without a period is rejected (they have no meaning in continuous
    /// time); more than 1000 pending commands too (`delay / period`).
    fn validate(&self) -> Result<(), FilterError> {
        for (name, v) in [
            ("timing.period", self.period),
            ("timing.delay", self.delay),
            ("timing.lag", self.lag),
            ("timing.slew", self.slew),
            ("timing.bound_reuse", self.bound_reuse),
            ("timing.lookahead", self.lookahead),
        ] {
            require(v >= 0.0 && v.is_finite(), name, v, ">= 0, finite [s]")?;
        }
        require(
            self.predictor_step > 0.0 && self.predictor_step.is_finite(),
            "timing.predictor_step",
            self.predictor_step,
            "> 0, finite [s]",
        )?;
        require(
            self.is_sampled() || (self.delay == 0.0 && self.lag == 0.0),
            "timing.period",
            self.period,
            "> 0 when a delay or a lag is given",
        )?;
        require(
            self.is_sampled() || self.lookahead == 0.0,
            "timing.lookahead",
            self.lookahead,
            "0 in continuous time (the look-ahead brakes hold by hold)",
        )?;
        require(
            !self.is_sampled() || self.lookahead / self.period <= MAX_LOOKAHEAD_HOLDS as f64,
            "timing.lookahead",
            self.lookahead,
            "<= 10000 periods",
        )?;
        require(
            !self.is_sampled() || self.delay / self.period <= 1000.0,
            "timing.delay",
            self.delay,
            "delay <= 1000 periods (the pending-command buffer)",
        )?;
        require(
            self.delay <= MAX_PREDICTOR_STEPS as f64 * self.predictor_step,
            "timing.predictor_step",
            self.predictor_step,
            "at least delay / 100000 (a prediction takes at most 1e5 RK4 steps)",
        )?;
        Ok(())
    }
}
