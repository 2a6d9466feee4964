//! Keeping a filter in step with another one over the same plant.

use super::SwitchingFilter;
use crate::ExtendedClassK;
use crate::FilterError;
use lbcbf_dynamics::ControlAffine;
use lbcbf_lyapunov::Clf;
use lbcbf_validate::finite_entries;
use nalgebra::SVector;

impl<S, C, A, const N: usize, const M: usize> SwitchingFilter<S, C, N, M, A>
where
    S: ControlAffine<N, M>,
    C: Clf<N>,
    A: ExtendedClassK,
{
    /// Records that the input `u` was sent at time `t` by another filter
    /// over the same plant (the layers of a [`crate::FootprintFilter`]):
    /// the clock and the delay's history of sent inputs move as if this
    /// filter had stepped and sent `u`; its active index stays. Errors as
    /// [`SwitchingFilter::step`]'s (non-finite values, time going back,
    /// a full history); on an error nothing changes.
    pub fn follow(&mut self, t: f64, u: &SVector<f64, M>) -> Result<(), FilterError> {
        finite_entries("time", &[t])?;
        finite_entries("input", u.as_slice())?;
        if let Some(prev) = self.last_t
            && t < prev
        {
            return Err(FilterError::TimeWentBackwards { t, previous: prev });
        }
        if self.settings.timing.is_sampled() {
            self.predictor.advance_to(t);
            self.predictor.push(t, *u)?;
        }
        self.map_time.get_or_insert(t);
        self.last_t = Some(t);
        Ok(())
    }

    /// The state at which a step at time `t` from `x` imposes its
    /// condition: `x` itself, or with a delay the state predicted at `t +
    /// delay` from the inputs sent and not yet in effect. Moves the delay
    /// model's clock to `t` (as a step at `t` does first).
    pub fn effect_state(
        &mut self,
        t: f64,
        x: &SVector<f64, N>,
    ) -> Result<SVector<f64, N>, FilterError> {
        finite_entries("time", &[t])?;
        finite_entries("state", x.as_slice())?;
        if !self.settings.timing.is_sampled() {
            return Ok(*x);
        }
        self.predictor.advance_to(t);
        Ok(self.predictor.predict(&self.model, t, x).0)
    }
}
