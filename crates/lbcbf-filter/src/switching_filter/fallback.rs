//! The slew box, the hold fallback, and the QP solve with its least-intervention fallback.

use super::SwitchingFilter;
use crate::ExtendedClassK;
use crate::FilterOutput;
use crate::FilterStatus;
use crate::QpBackend;
use crate::QpSolution;
use crate::solve_cbf_clarabel;
use crate::switching_filter::CbfRow;
use crate::switching_filter::lagged;
use lbcbf_dynamics::ControlAffine;
use lbcbf_lyapunov::Clf;
use nalgebra::SVector;

/// How far ahead the way back into `C` is looked for \[s\]
/// ([`SwitchingFilter::way_back`]).
const RECOVERY_HORIZON: f64 = 0.5;

/// The most RK4 steps the way back takes over its horizon, whatever the
/// period (a tiny period must not make a fallback step slow).
const RECOVERY_STEPS: usize = 100;

impl<S, C, A, const N: usize, const M: usize> SwitchingFilter<S, C, N, M, A>
where
    S: ControlAffine<N, M>,
    C: Clf<N>,
    A: ExtendedClassK,
{
    /// With a slew limit, re-solves `row` in `U` intersected with the slew
    /// box around the last command; keeps the unlimited solution when
    /// the box has no safe input.
    pub(super) fn slew_limit(
        &self,
        out: &mut FilterOutput<M>,
        u_ref: &SVector<f64, M>,
        row: &CbfRow<M>,
    ) {
        let timing = &self.settings.timing;
        let (Some(last), Some((lo, hi))) =
            (self.predictor.last_sent(), self.model.input_set().bounds())
        else {
            return;
        };
        if timing.slew == 0.0 || out.status == FilterStatus::Fallback {
            return;
        }
        let step = (hi - lo) * (timing.slew * timing.period);
        let mut blo = (last - step).sup(lo);
        let mut bhi = (last + step).inf(hi);
        // a last command outside U by more than a step (U's rounding on a
        // tiny box): the box shrinks to the point of U nearest to it
        for i in 0..M {
            if !(blo[i] <= bhi[i]) {
                let v = last[i].max(lo[i]).min(hi[i]);
                (blo[i], bhi[i]) = (v, v);
            }
        }
        if let Some(u) = self.qp.solve_cbf_in_box(u_ref, &row.c, row.d, &blo, &bhi) {
            if u != out.u {
                out.status = FilterStatus::Modified;
            }
            out.u = u;
        }
    }

    /// The sampled-data fallback: when no input meets even the loosest row,
    /// the QP's fallback maximises `hdot_j` at the effect instant only,
    /// which at a standstill (the rover at `v = 0`, where `a` does not
    /// enter `hdot`) flips with the rounding of `v` and drives a bang-bang
    /// cycle that creeps into the obstacle. Instead, among the QP's
    /// fallback, the vertices of `U` and the model's braking input (if it
    /// has one), keep the input whose held
    /// trajectory (RK4, four steps over the period, from `x`) keeps
    /// `min h_j` over the hold largest; ties keep the QP's fallback. With a
    /// lag the held trajectory applies `u_applied` lagging towards each
    /// candidate. Allocation-free (the vertices are cached).
    pub(super) fn hold_fallback(
        &self,
        out: &mut FilterOutput<M>,
        x: &SVector<f64, N>,
        j: usize,
        u_applied: &SVector<f64, M>,
    ) {
        let score = |u: &SVector<f64, M>| -> f64 {
            let mut worst = f64::INFINITY;
            let period = self.settings.timing.period;
            self.held_path(x, u_applied, u, period, 4, |y| {
                worst = worst.min(self.h_of(y, j))
            });
            worst
        };
        let mut best = (score(&out.u), out.u);
        let braking = self
            .model
            .braking_input(x, self.settings.timing.period)
            .filter(|u| self.model.input_set().contains(u, 0.0));
        for v in self.qp.vertices().iter().chain(braking.iter()) {
            let s = score(v);
            if s > best.0 + 1e-15 {
                best = (s, *v);
            }
        }
        out.u = best.1;
        if self.h_of(x, j) < 0.0 {
            self.way_back(out, x, u_applied, braking);
        }
    }

    /// Outside `C` (a start within `recovery_depth`, or a state an update
    /// or the plant put there), one held period may not show the way back:
    /// at rest, any input first raises the rover's `v^2` term and lowers
    /// every `h_q`, while reversing raises `h` within a few tenths of a
    /// second. So also score each candidate (the choice so far, the
    /// vertices of `U`, the braking input and, for a box `U`, each input
    /// alone at either bound with the others at its centre: the rover
    /// reverses without turning) by the union's `h = max_q h_q` after
    /// holding it over [`RECOVERY_HORIZON`] (or one period, if longer; RK4,
    /// four steps per period, at most [`RECOVERY_STEPS`]);
    /// the best is applied if it ends higher than `h` now and than the
    /// choice so far. Re-chosen every period, so the robot moves only while
    /// moving leads back into `C`. Allocation-free.
    fn way_back(
        &self,
        out: &mut FilterOutput<M>,
        x: &SVector<f64, N>,
        u_applied: &SVector<f64, M>,
        braking: Option<SVector<f64, M>>,
    ) {
        let period = self.settings.timing.period;
        let periods = (RECOVERY_HORIZON / period).ceil().max(1.0);
        let horizon = periods * period;
        let steps = (4.0 * periods).min(RECOVERY_STEPS as f64) as usize;
        let union = |y: &SVector<f64, N>| {
            self.pair
                .argmax(y, self.active)
                .map_or(f64::NEG_INFINITY, |a| a.h)
        };
        let end = |u: &SVector<f64, M>| -> f64 {
            union(&self.held_path(x, u_applied, u, horizon, steps, |_| {}))
        };
        let now = union(x);
        let mut best = (end(&out.u), out.u);
        let mut consider = |v: SVector<f64, M>| {
            let e = end(&v);
            if e > best.0 + 1e-15 {
                best = (e, v);
            }
        };
        for v in self.qp.vertices().iter().chain(braking.iter()) {
            consider(*v);
        }
        if let Some((lo, hi)) = self.model.input_set().bounds() {
            let mid = (lo + hi) * 0.5;
            for i in 0..M {
                for bound in [lo[i], hi[i]] {
                    let mut v = mid;
                    v[i] = bound;
                    consider(v);
                }
            }
        }
        if best.0 > now {
            out.u = best.1;
        }
    }

    /// The model's state after holding `u` for `duration` from `x` (RK4
    /// in `steps` equal steps; with a lag, `u_applied` lagging towards
    /// `u`), calling `each` with the state after every step.
    fn held_path(
        &self,
        x: &SVector<f64, N>,
        u_applied: &SVector<f64, M>,
        u: &SVector<f64, M>,
        duration: f64,
        steps: usize,
        mut each: impl FnMut(&SVector<f64, N>),
    ) -> SVector<f64, N> {
        let h = duration / steps.max(1) as f64;
        let lag = self.settings.timing.lag;
        let input = |s: f64| lagged(lag, u_applied, u, s);
        let rhs = |s: f64, y: &SVector<f64, N>| self.model.dynamics(y, &input(s));
        let mut y = *x;
        for i in 0..steps.max(1) {
            let s = i as f64 * h;
            let k1 = rhs(s, &y);
            let k2 = rhs(s + 0.5 * h, &(y + k1 * (0.5 * h)));
            let k3 = rhs(s + 0.5 * h, &(y + k2 * (0.5 * h)));
            let k4 = rhs(s + h, &(y + k3 * h));
            y += (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0);
            each(&y);
        }
        y
    }

    #[inline]
    pub(super) fn solve(&self, u_ref: &SVector<f64, M>, row: &CbfRow<M>) -> QpSolution<M> {
        match self.settings.backend {
            QpBackend::Exact => self.qp.solve_cbf(u_ref, &row.c, row.d),
            QpBackend::Clarabel => {
                let u_set = self.model.input_set();
                if u_set.contains(u_ref, 0.0) && row.c.dot(u_ref) >= row.d {
                    QpSolution {
                        u: *u_ref,
                        feasible: true,
                    }
                } else {
                    solve_cbf_clarabel(u_set, u_ref, &row.c, row.d)
                }
            }
        }
    }

    pub(super) fn least_intervention(
        &self,
        x: &SVector<f64, N>,
        u_ref: &SVector<f64, M>,
        best: usize,
        window: usize,
    ) -> usize {
        let grid = self.pair.map().grid();
        let (nx, ny) = (grid.nx(), grid.ny());
        let (bi, bj) = (best % nx, best / nx);
        let mut choice = (f64::INFINITY, best);
        let mut consider = |k: usize| {
            if !self.pair.map().is_kept(k) {
                return;
            }
            let row = self.row(x, k);
            if row.h < 0.0 {
                return;
            }
            let sol = self.solve(u_ref, &row);
            let dist = (sol.u - u_ref).norm_squared();
            if sol.feasible && (dist < choice.0 || (dist == choice.0 && k < choice.1)) {
                choice = (dist, k);
            }
        };
        for j in bj.saturating_sub(window)..(bj + window + 1).min(ny) {
            for i in bi.saturating_sub(window)..(bi + window + 1).min(nx) {
                consider(j * nx + i);
            }
        }
        if let Some(a) = self.active {
            consider(a);
        }
        choice.1
    }
}
