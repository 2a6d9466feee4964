//! Reference controllers and the safety-filtered controller.

use lbcbf_dynamics::ControlAffine;
use lbcbf_lyapunov::Clf;
use nalgebra::SVector;

use crate::alpha::{ExtendedClassK, LinearAlpha};
use crate::error::FilterError;
use crate::output::FilterOutput;
use crate::switching_filter::SwitchingFilter;

/// A feedback controller `u = k(t, x)`: the planner or operator whose
/// commands the filter makes safe.
pub trait Controller<const N: usize, const M: usize> {
    /// The input at time `t` and state `x`.
    fn control(&mut self, t: f64, x: &SVector<f64, N>) -> SVector<f64, M>;
}

impl<const N: usize, const M: usize, F> Controller<N, M> for F
where
    F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, M>,
{
    fn control(&mut self, t: f64, x: &SVector<f64, N>) -> SVector<f64, M> {
        self(t, x)
    }
}

/// A controller made safe: `u = filter(t, x, reference(t, x))`, where the
/// filter is the CBF-QP of the active Lyapunov-based CBF
/// (`min ||u - u_ref||^2` s.t. `hdot_j + alpha(h_j) >= 0`, `u in U`). It is
/// itself a [`Controller`] (openrr's `JointVelocityLimiter` shape).
///
/// When a step fails (non-finite state, time going backwards, a start
/// outside `C`) the equilibrium input `u_eq` (inside `U` by construction of
/// the model) is returned and the error kept in [`SafetyFiltered::last_error`].
#[derive(Debug, Clone)]
pub struct SafetyFiltered<K, S, C, const N: usize, const M: usize, A: ExtendedClassK = LinearAlpha>
{
    reference: K,
    filter: SwitchingFilter<S, C, N, M, A>,
    last: Option<FilterOutput<M>>,
    last_reference: SVector<f64, M>,
    last_error: Option<FilterError>,
}

impl<K, S, C, A, const N: usize, const M: usize> SafetyFiltered<K, S, C, N, M, A>
where
    K: Controller<N, M>,
    S: ControlAffine<N, M>,
    C: Clf<N>,
    A: ExtendedClassK,
{
    /// Wraps `reference` with `filter`.
    pub fn new(reference: K, filter: SwitchingFilter<S, C, N, M, A>) -> Self {
        Self {
            reference,
            filter,
            last: None,
            last_reference: SVector::zeros(),
            last_error: None,
        }
    }

    /// The last successful filter output.
    pub fn last_output(&self) -> Option<&FilterOutput<M>> {
        self.last.as_ref()
    }

    /// The last reference input.
    pub fn last_reference(&self) -> &SVector<f64, M> {
        &self.last_reference
    }

    /// The error of the last step, if it failed.
    pub fn last_error(&self) -> Option<&FilterError> {
        self.last_error.as_ref()
    }

    /// The filter.
    pub fn filter(&self) -> &SwitchingFilter<S, C, N, M, A> {
        &self.filter
    }

    /// The filter, mutably (obstacle updates).
    pub fn filter_mut(&mut self) -> &mut SwitchingFilter<S, C, N, M, A> {
        &mut self.filter
    }

    /// The reference controller, mutably.
    pub fn reference_mut(&mut self) -> &mut K {
        &mut self.reference
    }
}

impl<K, S, C, A, const N: usize, const M: usize> Controller<N, M>
    for SafetyFiltered<K, S, C, N, M, A>
where
    K: Controller<N, M>,
    S: ControlAffine<N, M>,
    C: Clf<N>,
    A: ExtendedClassK,
{
    fn control(&mut self, t: f64, x: &SVector<f64, N>) -> SVector<f64, M> {
        let u_ref = self.reference.control(t, x);
        self.last_reference = u_ref;
        match self.filter.step(t, x, &u_ref) {
            Ok(out) => {
                self.last = Some(out);
                self.last_error = None;
                out.u
            }
            Err(e) => {
                self.last_error = Some(e);
                self.filter.model().equilibrium_input()
            }
        }
    }
}
