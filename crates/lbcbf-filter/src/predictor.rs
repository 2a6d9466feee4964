//! The delay predictor: the commands sent but not yet in effect, the
//! lagged actuator, and the state at the instant a new command takes effect.

use std::collections::VecDeque;

use lbcbf_dynamics::ControlAffine;
use lbcbf_validate::Validate;
use nalgebra::SVector;

use crate::error::FilterError;
use crate::timing::{MAX_PREDICTOR_STEPS, TimingSettings};

/// The filter's model of its actuator (Molnar et al.'s predictor for input
/// delay): a command sent at `t` takes effect at `t + delay`; the applied
/// input follows the command in effect through a first-order lag,
///
/// ```text
/// u_a' = (u_c - u_a) / lag        (u_a = u_c when lag = 0).
/// ```
///
/// [`Predictor::predict`] integrates the model from the measured state over
/// `[t, t + delay]` with the inputs this implies (classical Runge–Kutta 4,
/// steps of at most [`TimingSettings::predictor_step`]; the lagged input is
/// evaluated in closed form at every stage), and returns the state and the
/// applied input at `t + delay`: the instant the command computed now takes
/// effect.
///
/// **Allocation:** the pending-command buffer is allocated in
/// [`Predictor::new`] with room for [`TimingSettings::pending_capacity`]
/// commands; nothing is allocated afterwards.
#[derive(Debug, Clone)]
pub struct Predictor<const M: usize> {
    timing: TimingSettings,
    /// `(t_effect, command)`, in increasing `t_effect`.
    pending: VecDeque<(f64, SVector<f64, M>)>,
    capacity: usize,
    /// The time of `u_cmd` and `u_applied`.
    clock: f64,
    /// The command in effect at `clock`.
    u_cmd: SVector<f64, M>,
    /// The applied (lagged) input at `clock`.
    u_applied: SVector<f64, M>,
    last_sent: Option<SVector<f64, M>>,
}

/// `u_a(dt)` of the lag from `u_a(0) = from` towards `target`.
#[inline]
pub(crate) fn lagged<const M: usize>(
    lag: f64,
    from: &SVector<f64, M>,
    target: &SVector<f64, M>,
    dt: f64,
) -> SVector<f64, M> {
    if lag > 0.0 {
        target + (from - target) * (-dt / lag).exp()
    } else {
        *target
    }
}

impl<const M: usize> Predictor<M> {
    /// A predictor whose actuator starts at rest on the input `u0` (e.g. the
    /// model's equilibrium input) at time `-inf`. The timing is validated
    /// first (its delay sizes the buffer): a bad one is a typed error.
    pub fn new(timing: TimingSettings, u0: SVector<f64, M>) -> Result<Self, FilterError> {
        timing.validate()?;
        let capacity = timing.pending_capacity();
        Ok(Self {
            timing,
            pending: VecDeque::with_capacity(capacity),
            capacity,
            clock: f64::NEG_INFINITY,
            u_cmd: u0,
            u_applied: u0,
            last_sent: None,
        })
    }

    /// Forgets the pending commands; the actuator is at rest on `u0`.
    pub fn reset(&mut self, u0: SVector<f64, M>) {
        self.pending.clear();
        self.clock = f64::NEG_INFINITY;
        self.u_cmd = u0;
        self.u_applied = u0;
        self.last_sent = None;
    }

    /// The timing this predictor models.
    pub fn timing(&self) -> &TimingSettings {
        &self.timing
    }

    /// The number of commands sent and not yet in effect.
    pub fn pending(&self) -> usize {
        self.pending.len()
    }

    /// The last command sent (none after a reset).
    pub fn last_sent(&self) -> Option<SVector<f64, M>> {
        self.last_sent
    }

    /// `Ok` when one more command fits in the buffer; a full buffer (calls
    /// more often than `period`) is [`FilterError::InvalidSetting`] on
    /// `timing.period`.
    pub fn check_room(&self) -> Result<(), FilterError> {
        if self.pending.len() >= self.capacity {
            return Err(lbcbf_validate::InvalidSetting::new(
                "timing.period",
                self.timing.period,
                "calls at most once per period (the pending-command buffer is full)",
            )
            .into());
        }
        Ok(())
    }

    /// The applied input at the predictor's clock (after [`Predictor::advance_to`]).
    pub fn applied(&self) -> SVector<f64, M> {
        self.u_applied
    }

    /// Moves the actuator model to time `t` (the commands due by then take
    /// effect). Times earlier than the clock are ignored.
    pub fn advance_to(&mut self, t: f64) {
        if t <= self.clock {
            return;
        }
        let lag = self.timing.lag;
        while let Some(&(te, u)) = self.pending.front() {
            if te > t {
                break;
            }
            if te > self.clock {
                self.u_applied = if self.clock.is_finite() {
                    lagged(lag, &self.u_applied, &self.u_cmd, te - self.clock)
                } else {
                    self.u_cmd
                };
                self.clock = te;
            }
            self.u_cmd = u;
            self.pending.pop_front();
        }
        self.u_applied = if self.clock.is_finite() {
            lagged(lag, &self.u_applied, &self.u_cmd, t - self.clock)
        } else {
            self.u_cmd
        };
        self.clock = t;
    }

    /// Records the command `u` sent at `t` (in effect from `t + delay`);
    /// the error of [`Predictor::check_room`] when the buffer is full.
    pub fn push(&mut self, t: f64, u: SVector<f64, M>) -> Result<(), FilterError> {
        self.check_room()?;
        self.pending.push_back((t + self.timing.delay, u));
        self.last_sent = Some(u);
        Ok(())
    }

    /// The state and the applied input at `t + delay`, from the state `x`
    /// measured at `t` (the clock must have been advanced to `t`). Pure.
    pub fn predict<S, const N: usize>(
        &self,
        model: &S,
        t: f64,
        x: &SVector<f64, N>,
    ) -> (SVector<f64, N>, SVector<f64, M>)
    where
        S: ControlAffine<N, M>,
    {
        let t_end = t + self.timing.delay;
        let lag = self.timing.lag;
        let mut x = *x;
        let mut seg_t = t;
        let mut ua = self.u_applied;
        let mut target = self.u_cmd;
        let mut pending = self.pending.iter().filter(|(te, _)| *te > t).peekable();
        loop {
            let seg_end = match pending.peek() {
                Some(&&(te, _)) if te < t_end => te,
                _ => t_end,
            };
            let span = seg_end - seg_t;
            if span > 0.0 {
                // at most MAX_PREDICTOR_STEPS, whatever the clock: at a time
                // so large that its rounding exceeds the delay (which
                // SwitchingFilter::step refuses) the span is that rounding
                let n = (span / self.timing.predictor_step)
                    .ceil()
                    .clamp(1.0, MAX_PREDICTOR_STEPS as f64);
                let h = span / n;
                // the lagged input target + (ua - target) e^{-s/lag} at the
                // stages s, s + h/2, s + h: one exponential per segment, the
                // decay carried from step to step by products
                let half = if lag > 0.0 {
                    (-0.5 * h / lag).exp()
                } else {
                    0.0
                };
                let gap = ua - target;
                let mut decay = if lag > 0.0 { 1.0 } else { 0.0 };
                for _ in 0..n as usize {
                    let (u0, u1, u2) = (
                        target + gap * decay,
                        target + gap * (decay * half),
                        target + gap * (decay * half * half),
                    );
                    let k1 = model.dynamics(&x, &u0);
                    let k2 = model.dynamics(&(x + k1 * (0.5 * h)), &u1);
                    let k3 = model.dynamics(&(x + k2 * (0.5 * h)), &u1);
                    let k4 = model.dynamics(&(x + k3 * h), &u2);
                    x += (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0);
                    decay *= half * half;
                }
                ua = lagged(lag, &ua, &target, span);
            }
            seg_t = seg_end;
            if seg_end >= t_end {
                break;
            }
            if let Some(&(_, u)) = pending.next() {
                target = u;
            }
        }
        (x, ua)
    }
}
