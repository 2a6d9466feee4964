//! The sampled-data stepper: a digital controller with zero-order hold,
//! command delay and first-order actuator lag.

use lbcbf_dynamics::ControlAffine;
use nalgebra::SVector;

use super::Mismatch;
use super::recorder::{Eval, Step};
use crate::error::SimError;
use crate::integrator::Dopri5;

/// The actuator's memory between ticks.
pub(super) struct SampledStepper<const M: usize> {
    mismatch: Mismatch,
    /// The command sent at the previous tick (still applied during the delay).
    u_prev_cmd: SVector<f64, M>,
    /// The input the actuator delivers now (lags its command).
    u_applied: SVector<f64, M>,
}

impl<const M: usize> SampledStepper<M> {
    pub fn new(mismatch: Mismatch, u_eq: SVector<f64, M>) -> Self {
        Self {
            mismatch,
            u_prev_cmd: u_eq,
            u_applied: u_eq,
        }
    }

    /// Holds `cmd` from `t` to `t_end`: the previous command for the delay,
    /// then `cmd`, each through the lag. Appends the accepted steps (with
    /// the applied input) to `steps`; returns the state at `t_end`.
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
        let delay = self.mismatch.command_delay.clamp(0.0, t_end - t);
        let lag = self.mismatch.actuator_lag;
        let mut x = *x;
        let mut seg_t = t;
        for (seg_end, target) in [(t + delay, self.u_prev_cmd), (t_end, cmd)] {
            if seg_end <= seg_t {
                continue;
            }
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
                |tt, y| {
                    steps.push((
                        tt,
                        *y,
                        Eval {
                            u: applied(tt),
                            ..start
                        },
                    ));
                    false
                },
            )?;
            self.u_applied = applied(seg_end);
            seg_t = seg_end;
        }
        self.u_prev_cmd = cmd;
        Ok(x)
    }
}
