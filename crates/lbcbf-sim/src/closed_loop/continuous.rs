//! The continuous stepper: the filter inside every right-hand side.

use std::cell::{Cell, RefCell};
use std::time::Instant;

use lbcbf_dynamics::ControlAffine;
use lbcbf_filter::{ExtendedClassK, FilterStatus, Selection, SwitchingFilter};
use lbcbf_lyapunov::Clf;
use nalgebra::SVector;

use super::recorder::{Eval, Step};
use super::saturate;
use crate::error::SimError;
use crate::integrator::{Dopri5, Observed};

/// Integrates one segment `[t, t_end]` with the filter (if any) evaluated
/// in every right-hand-side call, for the active index `j0` (the one the
/// segment's start selected). With `naive` (the paper's (14), `delta_t = 0`)
/// the index is re-selected after every accepted integration step; with
/// the `MaxH` rule a change is located inside the step (the instant the new
/// argmax's `h` reaches the active one's, [`crossing`]) and the integration
/// restarts there, so the switching instants converge with the integrator's
/// tolerances instead of following its step size. The right-hand side is
/// smooth within a step (no Zeno chattering in the solver: at most one
/// switch per accepted step) and Theorem 1 applies with these switching
/// instants. Appends the accepted steps to `steps` and the filter's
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
    // naive mode, the paper's MaxH rule: the instant the argmax leaves the
    // active index is located inside the step (on its cubic Hermite
    // interpolant), so the switching instants do not depend on the step
    // size; other rules switch at the step's end
    let locate = filter.is_some_and(|f| f.settings().selection == Selection::MaxH);
    let prev = Cell::new((t, *x));
    ode.integrate(
        |_, y| {
            let e = eval_at(y, true);
            model.dynamics(y, &e.u)
        },
        t,
        t_end,
        x,
        |tt, y, ends| {
            let (t0, y0) = prev.get();
            let next = match filter {
                Some(f) if naive => {
                    let c0 = Instant::now();
                    let picked = f.select(y, u_ref).ok().map(|(j, _)| j);
                    times.borrow_mut().push(c0.elapsed().as_nanos() as f64);
                    picked.filter(|&j| j != active.get())
                }
                _ => None,
            };
            let event = match (filter, next) {
                (Some(f), Some(jn)) if locate => {
                    // the state a fraction of the way through the step:
                    // one Dormand–Prince step from its start with the index
                    // active in it (as accurate as the step itself)
                    let rhs = |_: f64, z: &SVector<f64, N>| model.dynamics(z, &eval_at(z, false).u);
                    let state_at =
                        |s: f64| Dopri5::step(&mut { rhs }, t0, &y0, &ends[0], s * (tt - t0)).0;
                    crossing(f, active.get(), jn, (t0, tt), &y0, y, state_at)
                }
                _ => None,
            };
            if let (Some(jn), Some((te, ye))) = (next, event) {
                // the step up to the event, with the index active in it
                let e = eval_at(&ye, false);
                let de = model.dynamics(&ye, &e.u);
                steps.push((te, ye, e, [ends[0], de]));
                active.set(jn);
                prev.set((te, ye));
                return Observed::Restart { t: te, y: ye };
            }
            // recorded with the index active during the step
            steps.push((tt, *y, eval_at(y, false), *ends));
            prev.set((tt, *y));
            match next {
                Some(jn) => {
                    active.set(jn);
                    Observed::Changed
                }
                None => Observed::Continue,
            }
        },
    )
}

/// The first instant in the step from `(t0, y0)` to `(t1, y1)` at which
/// `h_jn` reaches `h_j` along the integrated trajectory (`state_at(s)`:
/// the state at `t0 + s (t1 - t0)`), by bisection to `1e-12` s relative,
/// with the state there; `None` when the step's start does not bracket it
/// (`h_jn > h_j` already) or the event is at the step's very end (no
/// restart needed). At the returned state `h_jn >= h_j`: the switch keeps
/// `h(x) >= h_j(x)` (Theorem 1).
fn crossing<S, C, A, const N: usize, const M: usize>(
    f: &SwitchingFilter<S, C, N, M, A>,
    j: usize,
    jn: usize,
    (t0, t1): (f64, f64),
    y0: &SVector<f64, N>,
    y1: &SVector<f64, N>,
    state_at: impl Fn(f64) -> SVector<f64, N>,
) -> Option<(f64, SVector<f64, N>)>
where
    S: ControlAffine<N, M>,
    C: Clf<N>,
    A: ExtendedClassK,
{
    let dt = t1 - t0;
    let g = |y: &SVector<f64, N>| f.map().h(f.clf(), y, jn) - f.map().h(f.clf(), y, j);
    if !(dt > 0.0) || !(g(y0) <= 0.0) || !(g(y1) > 0.0) {
        return None;
    }
    let (mut a, mut b, mut yb) = (0.0f64, 1.0f64, *y1);
    let tol = 1e-12 * t1.abs().max(1.0) / dt;
    for _ in 0..64 {
        if b - a <= tol {
            break;
        }
        let m = 0.5 * (a + b);
        let ym = state_at(m);
        if g(&ym) > 0.0 {
            (b, yb) = (m, ym);
        } else {
            a = m;
        }
    }
    if b >= 1.0 - tol {
        return None;
    }
    Some((t0 + b * dt, yb))
}
