//! What one filter step returns.

use nalgebra::{SVector, Vector2};

/// The outcome of one filter step (a status, not an error).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FilterStatus {
    /// `u = u_ref`: the reference was safe and inside `U`.
    Nominal,
    /// `u != u_ref`: the QP changed the reference.
    Modified,
    /// The QP was infeasible (numerically, `h_j < 0`): `u` maximises
    /// `hdot_j` over `U`, closest to `u_ref` among ties.
    Fallback,
}

/// The filtered input and what the filter knows about the state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterOutput<const M: usize> {
    /// The input to apply: always inside `U`, never NaN.
    pub u: SVector<f64, M>,
    /// The active grid index `j`.
    pub index: usize,
    /// The active grid point `q_j`.
    pub q: Vector2<f64>,
    /// `h_j(x)`; with a command delay, at the predicted state at `t + delay`.
    pub h_active: f64,
    /// `h(x) = max_q h_q(x)` when the argmax was evaluated in this step
    /// (every step for `delta_t = 0`, at switching instants otherwise).
    pub h_max: Option<f64>,
    /// What the QP did.
    pub status: FilterStatus,
    /// `true` when `j` changed in this step.
    pub switched: bool,
    /// The sampled-data tightening `nu = M T / 2` imposed in this step
    /// (`0` in continuous time; see [`crate::TimingSettings`]).
    pub nu: f64,
    /// Whether this step's guarantee holds over the next hold interval: the
    /// QP was feasible and, with an actuator lag, the input already applied
    /// at the effect instant also meets the tightened condition (the lag
    /// keeps it in effect for a while); with the braking look-ahead
    /// ([`crate::TimingSettings::lookahead`]), braking after the hold also
    /// keeps `h_j` up over the horizon, on the model. `true` in continuous
    /// time when the QP was feasible.
    pub guaranteed: bool,
}
