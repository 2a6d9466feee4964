//! The braking look-ahead: after the chosen input's hold, braking must still
//! keep `h_j >= 0` while the actuator lag and the braking itself play out.

use super::SwitchingFilter;
use crate::ExtendedClassK;
use crate::FilterOutput;
use crate::FilterStatus;
use crate::switching_filter::CbfRow;
use lbcbf_dynamics::ControlAffine;
use lbcbf_grid::MarginMap;
use lbcbf_lyapunov::Clf;
use nalgebra::SVector;

/// The braking commands of the look-ahead are held for the least number of
/// periods that spans `BRAKE_HOLD_LAGS` lag time constants (at least one):
/// a plan the filter's own calls can follow (a command repeated over
/// several calls), resolved finely enough for the lag, at a fraction of
/// the cost of one command per period.
const BRAKE_HOLD_LAGS: f64 = 0.2;

/// Bisection steps on the segment from the braking input to the QP's input
/// (the input kept is within `2^-BISECTIONS` of the segment's length of
/// the farthest one that passes).
const BISECTIONS: usize = 6;

/// The most holds one look-ahead simulates (bounds a step's cost whatever
/// the settings: `lookahead / period`).
pub(crate) const MAX_LOOKAHEAD_HOLDS: usize = 10_000;

/// The CBF a braking plan is checked against: `h_j` of `map`, its margin
/// `W(q_j)` lowered by `drop` at the effect instant and falling at `rate`
/// (`L v_o`) from there (the current map's, or an offered one's at a swap).
#[derive(Clone, Copy)]
pub(super) struct PlanCbf<'a> {
    pub(super) map: &'a MarginMap,
    pub(super) j: usize,
    pub(super) rate: f64,
    pub(super) drop: f64,
}

impl<S, C, A, const N: usize, const M: usize> SwitchingFilter<S, C, N, M, A>
where
    S: ControlAffine<N, M>,
    C: Clf<N>,
    A: ExtendedClassK,
{
    /// `min h_j` of `cbf` over the look-ahead (the model, one RK4 step per hold;
    /// within a hold, the least value of the cubic through the ends' `h_j`
    /// and `hdot_j`) from the effect state `x` with the applied input
    /// `u_applied`: the command `u` held for one period, then the model's
    /// braking input, recomputed from the simulated state every
    /// [`BRAKE_HOLD_LAGS`] lag time constants (a whole number of periods,
    /// at least one), for `lookahead` seconds, the lag acting throughout
    /// and the margin falling at `cbf.rate`. With `stop_below`
    /// the simulation stops as soon as `h_j` falls below it (the value
    /// returned is then only known to be below it). `-inf` when the model has
    /// no braking input at a simulated state.
    pub(super) fn lookahead_min(
        &self,
        cbf: PlanCbf<'_>,
        x: &SVector<f64, N>,
        u_applied: &SVector<f64, M>,
        u: &SVector<f64, M>,
        margin: f64,
        stop_below: Option<f64>,
    ) -> f64 {
        let timing = &self.settings.timing;
        let (period, lag) = (timing.period, timing.lag);
        let per_brake = (BRAKE_HOLD_LAGS * lag / period - 1e-9).ceil().max(1.0);
        let brake_hold = per_brake * period;
        let brakes = (timing.lookahead / brake_hold - 1e-9).ceil().max(0.0) as usize;
        // the lag's decay over half and all of a hold: e^{-s / lambda}
        let decay = |s: f64| if lag > 0.0 { (-s / lag).exp() } else { 0.0 };
        let first = (decay(0.5 * period), decay(period));
        let later = (decay(0.5 * brake_hold), decay(brake_hold));
        let q = cbf.map.q(cbf.j);
        let w = cbf.map.w(cbf.j) - cbf.drop;
        // h_j and its rate at a state, its applied input and the time `s`
        // since the effect instant: told obstacle motion lowers `W(q)` at
        // `w_rate` over the whole horizon (a new map's `W(q)` is no less
        // than the old one's lowered by as much, so this bounds every map
        // the horizon may bring from below)
        let h_and_rate = |y: &SVector<f64, N>, ydot: &SVector<f64, N>, s: f64| {
            let (v, dv) = self
                .pair
                .clf()
                .value_and_gradient(&self.pair.clf().embedding().translate(y, &q));
            (w - cbf.rate * s - v, -cbf.rate - dv.dot(ydot))
        };
        let mut y = *x;
        let mut ua = *u_applied;
        let mut command = *u;
        let mut elapsed = 0.0;
        let mut k1 = self.model.dynamics(&y, &ua);
        let (mut h0, mut d0) = h_and_rate(&y, &k1, elapsed);
        let mut worst = h0;
        for k in 0..=brakes.min(MAX_LOOKAHEAD_HOLDS) {
            let (h, (e_half, e_full)) = if k == 0 {
                (period, first)
            } else {
                match self.model.braking_input(&y, brake_hold) {
                    Some(b) => command = b,
                    None => return f64::NEG_INFINITY,
                }
                (brake_hold, later)
            };
            // one RK4 step over the hold, the applied input lagging from
            // `ua` towards `command`
            let mid = command + (ua - command) * e_half;
            let end = command + (ua - command) * e_full;
            let k2 = self.model.dynamics(&(y + k1 * (0.5 * h)), &mid);
            let k3 = self.model.dynamics(&(y + k2 * (0.5 * h)), &mid);
            let k4 = self.model.dynamics(&(y + k3 * h), &end);
            y += (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0);
            ua = end;
            elapsed += h;
            k1 = self.model.dynamics(&y, &ua);
            let (h1, d1) = h_and_rate(&y, &k1, elapsed);
            // the least value over the hold of the cubic through both ends'
            // values and rates (h between the ends, not only at them)
            let least = hermite_min(h, h0, d0, h1, d1);
            worst = worst.min(if k == 0 { least } else { least - margin });
            (h0, d0) = (h1, d1);
            if stop_below.is_some_and(|floor| worst < floor) || !worst.is_finite() {
                return worst;
            }
        }
        worst
    }

    /// With [`crate::TimingSettings::lookahead`] `> 0`: when braking after
    /// the hold of `out.u` would let `h_j` fall below `0`, moves `out.u`
    /// along the segment towards the braking input `u_b` at `x` (the
    /// farthest point from `u_b`, by bisection, that passes), but never
    /// below the row the QP met (`row`, if `u_b` itself misses it, the least
    /// point of the segment that meets it). Returns whether braking after the
    /// hold of the returned input keeps `h_j >= 0` over the look-ahead. When
    /// not even `u_b` passes, keeps whichever of `out.u` and `u_b` keeps
    /// `min h_j` larger. Allocation-free.
    pub(super) fn braking_lookahead(
        &self,
        out: &mut FilterOutput<M>,
        x: &SVector<f64, N>,
        j: usize,
        u_applied: &SVector<f64, M>,
        row: &CbfRow<M>,
        margin: f64,
    ) -> bool {
        let cbf = PlanCbf {
            map: self.pair.map(),
            j,
            rate: self.w_rate,
            drop: self.w_drop,
        };
        if self.lookahead_min(cbf, x, u_applied, &out.u, margin, Some(0.0)) >= 0.0 {
            return true;
        }
        let Some(u_b) = self.model.braking_input(x, self.settings.timing.period) else {
            return false;
        };
        let brake = self.lookahead_min(cbf, x, u_applied, &u_b, margin, None);
        if brake < 0.0 {
            let mine = self.lookahead_min(cbf, x, u_applied, &out.u, margin, None);
            if brake > mine {
                out.u = u_b;
                mark_modified(out);
            }
            return false;
        }
        // u(theta) = u_b + theta (u - u_b): theta = 0 passes, theta = 1 does not
        let du = out.u - u_b;
        let at = |theta: f64| u_b + du * theta;
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..BISECTIONS {
            let mid = 0.5 * (lo + hi);
            if self.lookahead_min(cbf, x, u_applied, &at(mid), margin, Some(0.0)) >= 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        // the QP's row holds at theta = 1: keep it where u_b misses it
        let (cu, cb) = (row.c.dot(&out.u), row.c.dot(&u_b));
        let mut theta = lo;
        let mut passes = true;
        if cb < row.d && cu > cb {
            let least = ((row.d - cb) / (cu - cb)).clamp(0.0, 1.0);
            if least > theta {
                theta = least;
                passes =
                    self.lookahead_min(cbf, x, u_applied, &at(theta), margin, Some(0.0)) >= 0.0;
            }
        }
        out.u = at(theta);
        mark_modified(out);
        passes
    }
}

/// A reference the look-ahead changed is [`FilterStatus::Modified`] (a
/// fallback stays one).
fn mark_modified<const M: usize>(out: &mut FilterOutput<M>) {
    if out.status == FilterStatus::Nominal {
        out.status = FilterStatus::Modified;
    }
}

/// The least value on `[0, dt]` of the cubic with values `h0`, `h1` and
/// slopes `d0`, `d1` at its ends (Hermite interpolation).
fn hermite_min(dt: f64, h0: f64, d0: f64, h1: f64, d1: f64) -> f64 {
    // p(s) = h0 + d0 s + c2 s^2 + c3 s^3
    let c2 = (3.0 * (h1 - h0) / dt - 2.0 * d0 - d1) / dt;
    let c3 = (2.0 * (h0 - h1) / dt + d0 + d1) / (dt * dt);
    let p = |s: f64| h0 + s * (d0 + s * (c2 + s * c3));
    let mut least = h0.min(h1);
    // p'(s) = d0 + 2 c2 s + 3 c3 s^2 = 0
    let (a, b, c) = (3.0 * c3, 2.0 * c2, d0);
    let mut consider = |s: f64| {
        if s > 0.0 && s < dt {
            least = least.min(p(s));
        }
    };
    if a.abs() <= 1e-300 {
        if b != 0.0 {
            consider(-c / b);
        }
    } else {
        let disc = b * b - 4.0 * a * c;
        if disc >= 0.0 {
            let r = disc.sqrt();
            consider((-b - r) / (2.0 * a));
            consider((-b + r) / (2.0 * a));
        }
    }
    least
}

#[cfg(test)]
mod tests {
    use super::hermite_min;

    #[test]
    fn hermite_min_is_the_least_value_of_the_cubic() {
        // p(s) = (s - 0.3)^2 - 0.01 on [0, 1]: min -0.01 at 0.3
        let p = |s: f64| (s - 0.3f64).powi(2) - 0.01;
        let dp = |s: f64| 2.0 * (s - 0.3);
        let m = hermite_min(1.0, p(0.0), dp(0.0), p(1.0), dp(1.0));
        assert!((m + 0.01).abs() < 1e-12, "{m}");
        // a cubic with its minimum inside
        let p = |s: f64| s * s * s - s;
        let dp = |s: f64| 3.0 * s * s - 1.0;
        let m = hermite_min(2.0, p(0.0), dp(0.0), p(2.0), dp(2.0));
        let exact = p(1.0 / 3f64.sqrt());
        assert!((m - exact).abs() < 1e-12, "{m} vs {exact}");
        // monotone: the smaller end
        assert_eq!(hermite_min(1.0, 1.0, 1.0, 2.0, 1.0), 1.0);
    }
}
