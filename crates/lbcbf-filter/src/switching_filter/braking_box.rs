//! The braking box: the held CBF row over a small box of inputs around
//! the braking input, where the hold's bound is that box's own.

use super::SwitchingFilter;
use crate::ExtendedClassK;
use crate::FilterOutput;
use crate::QpSolution;
use crate::hold_margin::{hdot_rate_bound, reach_box};
use crate::switching_filter::input_box;
use lbcbf_dynamics::ControlAffine;
use lbcbf_lyapunov::Clf;
use nalgebra::SVector;

/// The half-widths of the braking boxes tried, as fractions of `U`'s
/// widths, largest first.
const BRAKING_BOX_FRACTIONS: [f64; 2] = [0.25, 0.05];

impl<S, C, A, const N: usize, const M: usize> SwitchingFilter<S, C, N, M, A>
where
    S: ControlAffine<N, M>,
    C: Clf<N>,
    A: ExtendedClassK,
{
    /// When no input of `U` meets the held row of `h_j`, the held row over
    /// a box `U_b ⊆ U` around the model's braking input, with the bound
    /// `M_b` of `|d/dt hdot_j|` over the states reachable in one period
    /// under inputs in `U_b` only: `hdot_j >= -h_j / T + M_b T / 2` for
    /// `u in U_b`. The hold's argument (the crate docs, *Sampled data,
    /// delay and lag*) holds for any input set that contains the input
    /// applied, so a solution in `U_b` keeps `h_j >= 0` over the hold as one
    /// in `U` does. `U`'s bound counts the largest input's effect on
    /// `d/dt hdot`: at a standstill, where the rover's `a` does not enter
    /// `hdot` but does enter its rate, no input of `U` can be certified
    /// once `h_j < M T^2 / 2`; near braking, `M_b` is a fraction of `M`.
    /// Tried with half-widths of 25 % and 5 % of `U`'s; the first box whose
    /// row is feasible gives the input closest to `u_ref` in it. `None`
    /// without a braking input or a box `U`, and with a lag (whose row
    /// depends on the input still applied) or the braking look-ahead
    /// (which judges inputs by `U`'s row).
    pub(super) fn braking_box(
        &self,
        x: &SVector<f64, N>,
        j: usize,
        u_ref: &SVector<f64, M>,
    ) -> Option<FilterOutput<M>> {
        let timing = &self.settings.timing;
        if self.lag.is_some() || timing.lookahead > 0.0 {
            return None;
        }
        let period = timing.period;
        let u_b = self.model.braking_input(x, period)?;
        let (lo, hi) = self.model.input_set().bounds()?;
        let y = self
            .pair
            .clf()
            .embedding()
            .translate(x, &self.pair.map().q(j));
        let err = self.model_error.bound();
        for fraction in BRAKING_BOX_FRACTIONS {
            let half = (hi - lo) * fraction;
            let blo = (u_b - half).sup(lo);
            let bhi = (u_b + half).inf(hi);
            let u_box = input_box(&blo, &bhi);
            let Some(outer) = reach_box(&self.model, &y, &u_box, err, period, 0.0) else {
                continue;
            };
            let (m, lowered) = hdot_rate_bound(&self.model, self.pair.clf(), &outer, &u_box, err);
            if !(m.is_finite() && lowered.is_finite()) {
                continue;
            }
            let held = self.held(x, &y, j, m, lowered);
            if !(held.h0 >= 0.0) {
                return None;
            }
            let (c, d) = (held.loosest.c, held.loosest.d);
            if let Some(u) = self.qp.solve_cbf_in_box(u_ref, &c, d, &blo, &bhi) {
                let solution = QpSolution { u, feasible: true };
                let mut out = self.output_with(u_ref, j, &held.loosest, solution);
                out.nu = held.nu;
                return Some(out);
            }
        }
        None
    }
}
