//! The sampled-data stepper: a digital controller with zero-order hold,
//! command delay (any length, also beyond one period) and first-order
//! actuator lag.

use std::collections::VecDeque;

use lbcbf_dynamics::ControlAffine;
use lbcbf_filter::TimingSettings;
use nalgebra::SVector;

use super::Mismatch;
use super::recorder::{Eval, Step};
use crate::error::SimError;
use crate::integrator::Dopri5;

/// The actuator's memory between ticks: the true plant side of the
/// timing (the filter's own model of it is `lbcbf_filter::Predictor`).
pub(super) struct SampledStepper<const M: usize> {
    mismatch: Mismatch,
    /// `(t_effect, command, its evaluation)`, in increasing `t_effect`.
    pending: VecDeque<(f64, SVector<f64, M>, Eval<M>)>,
    /// The command in effect and the evaluation that produced it.
    in_effect: (SVector<f64, M>, Option<Eval<M>>),
    /// The input the actuator delivers now (lags its command).
    u_applied: SVector<f64, M>,
}

impl<const M: usize> SampledStepper<M> {
    /// An actuator at rest on `u_eq`; `period` sizes the pending buffer (as
    /// the filter's: commands sent once per period).
    pub fn new(mismatch: Mismatch, u_eq: SVector<f64, M>, period: f64) -> Self {
        let capacity =
            TimingSettings::sampled(1.0 / period, mismatch.command_delay, 0.0).pending_capacity();
        Self {
            mismatch,
            pending: VecDeque::with_capacity(capacity),
            in_effect: (u_eq, None),
            u_applied: u_eq,
        }
    }

    /// Sends `cmd` (evaluated as `start`) at `t`, in effect from
    /// `t + delay`, and integrates the plant to `t_end` with the commands in
    /// effect on the way, each through the lag. Appends the accepted steps
    /// (with the applied input and the evaluation of the command in effect)
    /// to `steps`; returns the state at `t_end`.
    #[allow(clippy::too_many_arguments)]
    pub fn advance<S: ControlAffine<N, M>, const N: usize>(
        &mut self,
        ode: &mut Dopri5,
        model: &S,
        t: f64,
        t_end: f64,
        x: &SVector<f64, N>,
        cmd: SVector<f64, M>,
        start: Eval<M>,
        steps: &mut Vec<Step<N, M>>,
    ) -> Result<SVector<f64, N>, SimError> {
        let lag = self.mismatch.actuator_lag;
        self.pending
            .push_back((t + self.mismatch.command_delay, cmd, start));
        let mut x = *x;
        let mut seg_t = t;
        while seg_t < t_end {
            // the commands due by now take effect
            while let Some(&(te, u, e)) = self.pending.front() {
                if te > seg_t + 1e-12 {
                    break;
                }
                self.in_effect = (u, Some(e));
                self.pending.pop_front();
            }
            let seg_end = self
                .pending
                .front()
                .map_or(t_end, |&(te, _, _)| te.min(t_end));
            let (target, eval) = self.in_effect;
            let eval = eval.unwrap_or(start);
            let ua0 = self.u_applied;
            let ts = seg_t;
            let applied = move |tt: f64| -> SVector<f64, M> {
                if lag > 0.0 {
                    target + (ua0 - target) * (-(tt - ts) / lag).exp()
                } else {
                    target
                }
            };
            x = ode.integrate(
                |tt, y| model.dynamics(y, &applied(tt)),
                seg_t,
                seg_end,
                &x,
                |tt, y, ends| {
                    steps.push((
                        tt,
                        *y,
                        Eval {
                            u: applied(tt),
                            ..eval
                        },
                        *ends,
                    ));
                    false
                },
            )?;
            self.u_applied = applied(seg_end);
            seg_t = seg_end;
        }
        Ok(x)
    }
}
