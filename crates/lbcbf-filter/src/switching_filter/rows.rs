//! The CBF rows `c . u >= d` of the active `h_j`: continuous, and held over a sampling period.

use super::SwitchingFilter;
use crate::ExtendedClassK;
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
    #[inline]
    pub(super) fn row(&self, x: &SVector<f64, N>, k: usize) -> CbfRow<M> {
        let q = self.pair.map().q(k);
        let y = self.pair.clf().embedding().translate(x, &q);
        self.row_at(x, &y, k, None)
    }

    /// The row of `h_k` at `x`, with `y = x - E q_k`. `lowering`: how much
    /// the model error can lower `hdot_k` (none: at `x`, for continuous
    /// time; the hold passes its bound over the reach box).
    #[inline]
    pub(super) fn row_at(
        &self,
        x: &SVector<f64, N>,
        y: &SVector<f64, N>,
        k: usize,
        lowering: Option<f64>,
    ) -> CbfRow<M> {
        // dh/dx = -dV/dx (x - E q)
        let (v, dv) = self.pair.clf().value_and_gradient(y);
        // the time-varying margin W(q) - L v_o (t - t_map) (0 for static obstacles)
        let h = self.pair.map().w(k) - self.w_drop - v;
        let f = self.model.drift(x);
        let g = self.model.input_matrix(x);
        // the worst the model error can do to hdot (0 for the exact model)
        let lowering = lowering.unwrap_or_else(|| self.model_error.lowering(&dv));
        let lf = -dv.dot(&f) - self.w_rate - lowering;
        let c = -(g.transpose() * dv);
        CbfRow {
            h,
            c,
            d: -(lf + self.settings.alpha.alpha(h)),
        }
    }

    /// The tightened rows of `h_k` at `x` for a zero-order hold of period
    /// `T` (the crate docs, *Sampled data, delay and lag*), `nu = M T / 2`,
    /// and whether any input can carry the guarantee: the preferred row,
    /// `hdot >= -min(alpha(h), h / T) + nu` (the user's rate of approach),
    /// and the loosest one that still keeps `h_k >= 0` over the hold,
    /// `hdot >= -h / T + nu`. With told obstacle motion the preferred row is
    /// the looser of that one and the standing row
    /// ([`SwitchingFilter::standing_offset`]), never looser than the loosest. With a lag the loosest row is
    /// `hdot >= A_star` ([`LagProfile`]: the input still applied, `u_applied`,
    /// acts first), and the preferred one is the stricter of the two; when
    /// no `A_star` exists (the old input empties the margin before the new
    /// command acts) the rows are the lag-free ones and nothing is certified.
    pub(super) fn held_rows(
        &mut self,
        x: &SVector<f64, N>,
        k: usize,
        u_applied: &SVector<f64, M>,
    ) -> HeldRows<M> {
        let timing = self.settings.timing;
        let period = timing.period;
        let q = self.pair.map().q(k);
        let y = self.pair.clf().embedding().translate(x, &q);
        let (m, lowered) = self.hold.rate_bound(
            &self.model,
            self.pair.clf(),
            &y,
            &self.u_box,
            self.model_error.bound(),
            period,
            timing.bound_reuse,
        );
        let Held {
            row,
            h0,
            nu,
            alpha,
            loosest,
        } = self.held(x, &y, k, m, lowered);
        let class_k = |h: f64| self.settings.alpha.alpha(h);
        let cap = h0 / period;
        // the user's rate of approach, the obstacles' drop included
        let mut preferred = row.d + alpha - class_k(h0).min(cap) + nu;
        // with told obstacle motion: the same rate of approach to the
        // margin that lets the robot stand still until the next map is due,
        // whichever asks less
        if let Some(offset) = self.standing_offset() {
            let standing = row.d + alpha - class_k(h0 - offset).min(cap) + nu - self.w_rate;
            preferred = preferred.min(standing);
        }
        let preferred = CbfRow {
            d: preferred.max(loosest.d),
            ..row
        };
        let rows = |preferred, loosest, certifiable| HeldRows {
            preferred,
            loosest,
            nu,
            certifiable,
        };
        let Some(profile) = &self.lag else {
            return rows(preferred, loosest, true);
        };
        // hdot(x, v) = lf + c . v, and row.d = -(lf + alpha)
        let lf = -row.d - alpha;
        match profile.a_star(h0, lf + row.c.dot(u_applied), m) {
            Some(a) => {
                let lagged = CbfRow { d: a - lf, ..row };
                let preferred = CbfRow {
                    d: preferred.d.max(lagged.d),
                    ..row
                };
                rows(preferred, lagged, true)
            }
            None => rows(preferred, loosest, false),
        }
    }
}

/// The two rows of a sampled step ([`SwitchingFilter::held_rows`]).
pub(super) struct HeldRows<const M: usize> {
    /// The user's rate of approach, never looser than `loosest`.
    pub(super) preferred: CbfRow<M>,
    /// What keeps `h_j >= 0` over the hold (with a lag, `hdot >= A_star`).
    pub(super) loosest: CbfRow<M>,
    /// The hold's tightening `nu = M T / 2`.
    pub(super) nu: f64,
    /// Whether the rows certify the hold (`false`: a lag whose old input
    /// empties the margin first).
    pub(super) certifiable: bool,
}

/// The row of `h_k` held over one period with the bound `M` (and the
/// model error's lowering) over some input set ([`SwitchingFilter::held`]).
pub(super) struct Held<const M: usize> {
    /// The row at the effect state (the lowering counted in `d`).
    pub(super) row: CbfRow<M>,
    /// The margin certified at the effect instant: `h_k`, less the model
    /// error's drift over the delay.
    pub(super) h0: f64,
    /// `nu = M T / 2`.
    pub(super) nu: f64,
    /// `alpha(h_k)`.
    pub(super) alpha: f64,
    /// `hdot_k >= -h0 / T + nu`: what keeps `h_k >= 0` over the hold.
    pub(super) loosest: CbfRow<M>,
}

impl<S, C, A, const N: usize, const M: usize> SwitchingFilter<S, C, N, M, A>
where
    S: ControlAffine<N, M>,
    C: Clf<N>,
    A: ExtendedClassK,
{
    /// The held row of `h_k` at `x` (`y = x - E q_k`) for a bound `m` of
    /// `|d/dt hdot_k|` and a model-error lowering `lowered`, both over the
    /// reach box of the inputs the row is solved in.
    pub(super) fn held(
        &self,
        x: &SVector<f64, N>,
        y: &SVector<f64, N>,
        k: usize,
        m: f64,
        lowered: f64,
    ) -> Held<M> {
        let timing = &self.settings.timing;
        let row = self.row_at(x, y, k, Some(lowered));
        let nu = 0.5 * m * timing.period;
        // the predicted state errs by up to err * delay (to first order):
        // the margin certified at the effect instant is lowered by as much
        let h0 = if self.model_error.is_some() {
            row.h - lowered * timing.delay
        } else {
            row.h
        };
        let alpha = self.settings.alpha.alpha(row.h);
        let loosest = CbfRow {
            d: row.d + alpha - h0 / timing.period + nu,
            ..row
        };
        Held {
            row,
            h0,
            nu,
            alpha,
            loosest,
        }
    }

    /// The standing offset `D_s - L v_o (t_eff - t_map)`, with
    /// `D_s = L v_o (T_m + tau + H)`: `T_m` =
    /// [`SwitchingFilter::map_interval`], `tau` the delay, `H` the braking
    /// look-ahead (a robot standing at `h_s = 0` keeps the look-ahead's
    /// `h_j` nonnegative, whose margins fall over `H` past the effect
    /// instant).
    /// `h_s = h - offset = W(q) - D_s - V(x - E q)` is constant in time while
    /// the maps come on time, so a robot that keeps `h_s >= 0` can stand
    /// still until the next map, where the time-varying `h` falls at
    /// `L v_o` and at `v = 0` no input can make up for it (the rover's `a`
    /// does not enter `hdot` at rest: the told bound's 10 Hz limit cycle).
    /// A preference only: the loosest row keeps the time-varying `h >= 0`.
    /// `None` without told motion, while no `T_m` is known, or once the
    /// map is older than `T_m + tau + H` (then `h_s = h`).
    pub(super) fn standing_offset(&self) -> Option<f64> {
        let interval = self.map_interval();
        let timing = &self.settings.timing;
        let full = self.w_rate * (interval + timing.delay + timing.lookahead);
        (self.w_rate > 0.0 && interval > 0.0 && self.w_drop < full).then_some(full - self.w_drop)
    }
}
