//! The selection of the active index `j` and the output of a solved row.

use super::SwitchingFilter;
use crate::ExtendedClassK;
use crate::FilterError;
use crate::FilterOutput;
use crate::FilterStatus;
use crate::QpSolution;
use crate::Selection;
use crate::switching_filter::CbfRow;
use lbcbf_dynamics::ControlAffine;
use lbcbf_lyapunov::Clf;
use nalgebra::SVector;

impl<S, C, A, const N: usize, const M: usize> SwitchingFilter<S, C, N, M, A>
where
    S: ControlAffine<N, M>,
    C: Clf<N>,
    A: ExtendedClassK,
{
    /// The selection at `x` without changing the filter (pure): the index
    /// the [`Selection`] rule picks, given the current active index, and
    /// `h(x) = max_q h_q(x)`. A first selection (no active index) outside
    /// `C` by more than [`crate::FilterSettings::recovery_depth`] is
    /// [`FilterError::StartOutsideSafeSet`].
    pub fn select(
        &self,
        x: &SVector<f64, N>,
        u_ref: &SVector<f64, M>,
    ) -> Result<(usize, f64), FilterError> {
        let best = self.pair.argmax(x, self.active)?;
        if self.active.is_none() && !(best.h >= -self.settings.recovery_depth) {
            return Err(FilterError::StartOutsideSafeSet { h: best.h });
        }
        Ok((self.select_from(x, u_ref, best.index), best.h))
    }

    /// The [`Selection`] rule's index given the argmax `best`.
    #[inline]
    pub(super) fn select_from(
        &self,
        x: &SVector<f64, N>,
        u_ref: &SVector<f64, M>,
        best: usize,
    ) -> usize {
        match (self.settings.selection, self.active) {
            (Selection::Hysteresis { eta }, Some(a)) => {
                let ha = self.h_of(x, a);
                if ha >= 0.0 && self.h_of(x, best) - ha < eta {
                    a
                } else {
                    best
                }
            }
            (Selection::LeastIntervention { window }, _) => {
                self.least_intervention(x, u_ref, best, window)
            }
            _ => best,
        }
    }

    /// The CBF-QP of index `j` at `x` without changing the filter (pure;
    /// `h_max` is `None`, `switched` is `false`). Used inside ODE
    /// right-hand sides, where stage times are not monotone. `x` and
    /// `u_ref` must be finite and `j` a kept grid index.
    pub fn solve_for(
        &self,
        x: &SVector<f64, N>,
        u_ref: &SVector<f64, M>,
        j: usize,
    ) -> FilterOutput<M> {
        let row = self.row(x, j);
        self.output_of(u_ref, j, &row)
    }

    /// The QP of `row` (index `j`) and its output.
    pub(super) fn output_of(
        &self,
        u_ref: &SVector<f64, M>,
        j: usize,
        row: &CbfRow<M>,
    ) -> FilterOutput<M> {
        self.output_with(u_ref, j, row, self.solve(u_ref, row))
    }

    /// The output of `row`'s solution `sol` for `u_ref` at index `j`.
    pub(super) fn output_with(
        &self,
        u_ref: &SVector<f64, M>,
        j: usize,
        row: &CbfRow<M>,
        sol: QpSolution<M>,
    ) -> FilterOutput<M> {
        let status = if !sol.feasible {
            FilterStatus::Fallback
        } else if sol.u == *u_ref {
            FilterStatus::Nominal
        } else {
            FilterStatus::Modified
        };
        FilterOutput {
            u: sol.u,
            index: j,
            q: self.pair.map().q(j),
            h_active: row.h,
            h_max: None,
            status,
            switched: false,
            nu: 0.0,
            guaranteed: sol.feasible,
        }
    }

    /// Sets the active index (a simulator restarting integration at a
    /// switching instant, or a user restoring state). `None` forgets it.
    pub fn set_active(&mut self, j: Option<usize>) {
        self.active = j.filter(|&k| self.pair.map().is_kept(k));
    }
}
