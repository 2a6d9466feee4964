//! The continuous stepper: the filter inside every right-hand side.

use std::cell::{Cell, RefCell};
use std::time::Instant;

use lbcbf_dynamics::ControlAffine;
use lbcbf_filter::{ExtendedClassK, FilterStatus, SwitchingFilter};
use lbcbf_lyapunov::Clf;
use nalgebra::SVector;

use super::recorder::{Eval, Step};
use super::saturate;
use crate::error::SimError;
use crate::integrator::Dopri5;

/// Integrates one segment `[t, t_end]` with the filter (if any) evaluated
/// in every right-hand-side call, for the active index `j0` (the one the
/// segment's start selected). With `naive` (the paper's (14), `delta_t = 0`)
/// the index is re-selected after every accepted integration step: the
/// right-hand side is smooth within a step (no Zeno chattering in the
/// solver) and Theorem 1 applies with these switching instants (at most
/// `h_max` apart). Appends the accepted steps to `steps` and the filter's
/// evaluation times to `times`; returns the state at `t_end`.
#[allow(clippy::too_many_arguments)]
pub(super) fn advance<S, C, A, const N: usize, const M: usize>(
    ode: &mut Dopri5,
    model: &S,
    filter: Option<&SwitchingFilter<S, C, N, M, A>>,
    naive: bool,
    j0: usize,
    u_ref: &SVector<f64, M>,
    t: f64,
    t_end: f64,
    x: &SVector<f64, N>,
    steps: &mut Vec<Step<N, M>>,
    times: &mut Vec<f64>,
) -> Result<SVector<f64, N>, SimError>
where
    S: ControlAffine<N, M>,
    C: Clf<N>,
    A: ExtendedClassK,
{
    let u_set = model.input_set();
    let active = Cell::new(j0);
    let times = RefCell::new(times);
    let eval_at = |y: &SVector<f64, N>, timed: bool| -> Eval<M> {
        match filter {
            Some(f) => {
                let t0 = Instant::now();
                let j = active.get();
                let out = f.solve_for(y, u_ref, j);
                if timed {
                    times.borrow_mut().push(t0.elapsed().as_nanos() as f64);
                }
                Eval {
                    u: out.u,
                    h_active: out.h_active,
                    q: out.q,
                    index: j,
                    fallback: out.status == FilterStatus::Fallback,
                }
            }
            None => Eval::unfiltered(saturate(u_set, u_ref)),
        }
    };
    // re-selection after an accepted step (naive mode): whether j changed
    let reselect = |y: &SVector<f64, N>| -> bool {
        match filter {
            Some(f) if naive => {
                let t0 = Instant::now();
                let changed = match f.select(y, u_ref) {
                    Ok((j, _)) if j != active.get() => {
                        active.set(j);
                        true
                    }
                    _ => false,
                };
                times.borrow_mut().push(t0.elapsed().as_nanos() as f64);
                changed
            }
            _ => false,
        }
    };
    ode.integrate(
        |_, y| {
            let e = eval_at(y, true);
            model.dynamics(y, &e.u)
        },
        t,
        t_end,
        x,
        |tt, y, ends| {
            // recorded with the index active during the step
            steps.push((tt, *y, eval_at(y, false), *ends));
            reselect(y)
        },
    )
}
