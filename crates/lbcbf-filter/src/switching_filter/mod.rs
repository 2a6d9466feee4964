//! The multi-CBF switching safety filter of the paper's (9)–(14).

use lbcbf_grid::{MarginMap, PairedMap};
use lbcbf_lyapunov::Interval;
use nalgebra::SVector;

use crate::alpha::{ExtendedClassK, LinearAlpha};
use crate::error::FilterError;
use crate::hold_margin::{HoldMarginCache, input_box};
use crate::lag_bound::LagProfile;
use crate::model_error::ModelError;
use crate::predictor::{Predictor, lagged};
use crate::qp_exact::ExactQp;
use crate::settings::FilterSettings;
use lbcbf_validate::require;

/// The CBF row `c . u >= d` of `h_j` at `x`: `c = Lg h_j`,
/// `d = -(Lf h_j + alpha(h_j))`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct CbfRow<const M: usize> {
    h: f64,
    c: SVector<f64, M>,
    d: f64,
}

/// The switching safety filter (paper (9)–(14), Theorem 1).
///
/// It keeps an active index `j` into the margin map's grid. At every
/// switching instant `t = k delta_t` (every call when `delta_t = 0`) it sets
/// `j` by the [`Selection`](crate::Selection) rule from the exact `argmax_q h_q(x)`; then it
/// solves the CBF-QP of `h_j(x) = W(q_j) - V(x - E q_j)`:
///
/// ```text
/// u = argmin ||u - u_ref||^2   s.t.   dh_j/dx (f(x) + g(x) u) + alpha(h_j(x)) >= 0,   u in U
/// ```
///
/// By Theorem 2 the QP is feasible whenever `h_j(x) >= 0` (a CLF input
/// lowers `V(x - E q_j)`); when rounding makes it infeasible the input that
/// maximises `hdot_j` is returned with [`FilterStatus::Fallback`](crate::FilterStatus::Fallback).
///
/// **Allocation:** the constructor allocates the QP cache (the half-spaces
/// and vertices of `U`); [`SwitchingFilter::step`] allocates nothing with
/// the exact backend.
#[derive(Debug, Clone)]
pub struct SwitchingFilter<S, C, const N: usize, const M: usize, A: ExtendedClassK = LinearAlpha> {
    model: S,
    /// The margin map and the CLF, checked against each other once.
    pair: PairedMap<C>,
    settings: FilterSettings<A>,
    qp: ExactQp<M>,
    active: Option<usize>,
    last_t: Option<f64>,
    next_switch: f64,
    predictor: Predictor<M>,
    hold: HoldMarginCache<N>,
    /// `U` as intervals (sampled data needs a box).
    u_box: SVector<Interval, M>,
    /// The hold's lag profile (sampled data with a lag).
    lag: Option<LagProfile>,
    /// `L v_o`: how fast `W(q)` may drop between map updates.
    w_rate: f64,
    /// When the current map's obstacles were observed (none: at the first step).
    map_time: Option<f64>,
    /// `L v_o (t_eff - t_map)` at the current step.
    w_drop: f64,
    /// The longest interval between two map times seen (`0`: fewer than
    /// two); [`SwitchingFilter::map_interval`] adds the promised one.
    map_interval_seen: f64,
    /// A map waiting to replace the current one ([`SwitchingFilter::offer_map`]).
    /// (with its `L v_o`, computed when offered).
    offered: Option<(Box<MarginMap>, f64)>,
    /// Maps swapped in so far.
    swaps: usize,
    /// The bound on the plant's departure from the model.
    model_error: ModelError<N>,
}

/// `L v_o` of `map` ([`FilterSettings::obstacle_speed`]); `0` for static
/// obstacles. A map without a finite `L` (a quadratic CLF's map with
/// `b = inf`) and `v_o > 0` is [`FilterError::InvalidSetting`].
fn w_rate_of(map: &MarginMap, speed: f64) -> Result<f64, FilterError> {
    if speed == 0.0 {
        return Ok(0.0);
    }
    let rate = map.w_lipschitz() * speed;
    require(
        rate.is_finite(),
        "obstacle_speed",
        speed,
        "0 unless the map's W(q) is Lipschitz in the obstacles (a finite level b)",
    )?;
    Ok(rate)
}

mod braking_box;
mod construction;
mod fallback;
mod follow;
mod lookahead;
pub(crate) use lookahead::MAX_LOOKAHEAD_HOLDS;
use lookahead::PlanCbf;
mod rows;
mod selection;
mod step;
