//! The CBF-QP and the multi-CBF switching safety filter.
//!
//! # The object
//!
//! For the active Lyapunov-based CBF `h_j(x) = W(q_j) - V(x - E q_j)`
//! (Jang & Kim 2024, (15)) the CBF-QP (8), (9)
//!
//! ```text
//! u = argmin_{u in U} ||u - u_ref||^2   s.t.   Lf h_j(x) + Lg h_j(x) u + alpha(h_j(x)) >= 0
//! ```
//!
//! with `Lf h_j = -dV/dx(x - E q_j) f(x)`, `Lg h_j = -dV/dx(x - E q_j) g(x)`,
//! and the switching rule (10): every `delta_t`,
//! `j = S(argmax_q h_q(x))` (`delta_t = 0`: every call, the naive (14)).
//! Theorem 1: if `x(0) in C = union_q {h_q >= 0}`, then `x(t) in C` for all
//! `t`; the argument needs only that the active `h_j` stays `>= 0`, which
//! is why the [`Selection`] variants are safe extensions.
//!
//! # What is here
//!
//! - [`ExactQp`]: the exact allocation-free projection onto
//!   `U ∩ {c . u >= d}` for `m <= 3`, with the infeasible fallback;
//!   [`solve_cbf_clarabel`], the general path and test oracle.
//! - [`SwitchingFilter`]: `step(t, x, u_ref) -> FilterOutput` with a
//!   [`FilterStatus`] (`Nominal`, `Modified`, `Fallback`).
//! - [`Controller`] and [`SafetyFiltered`]: any reference controller made safe.
//! - [`TimingSettings`] and [`Predictor`]: the sampled-data filter (below).
//!
//! # Sampled data, delay and lag
//!
//! With [`FilterSettings::timing`] a period `T > 0`, a command delay `tau`
//! and an actuator lag `lambda` (`u_a' = (u_c - u_a) / lambda`), each call
//! at `t`
//!
//! 1. predicts the state `x_hat` and the applied input `u_hat_a` at
//!    `t + tau` from the commands sent and not yet in effect
//!    ([`Predictor`]: the lag in closed form, RK4 on the model);
//! 2. selects `j` at `x_hat` and imposes there
//!
//!    ```text
//!    Lf h_j + Lg h_j u >= -min(alpha(h_j), h_j / T) + nu,    nu = M T / 2       (P)
//!    M >= sup | d/dt hdot_j(y, v) |   over y in B, v, w in U, ydot = f(y) + g(y) w
//!    ```
//!
//!    with `B` an a-priori enclosure of the states reachable from
//!    `x_hat - E q_j` within `T` (`y + [0, T] F(B, U) ⊆ B`) and `M` from
//!    interval duals over `B` (the Hessian of `V`, the Jacobians of `f`,
//!    `g`). If (P) is infeasible, the loosest valid row (`alpha = h / T`)
//!    is tried; if that is infeasible too (no guarantee for this hold), the
//!    input is chosen among the QP's fallback and the vertices of `U` by the
//!    smallest `h_j` over the held trajectory (RK4, four steps): at a
//!    standstill, where `hdot` hardly depends on `u`, the first-order
//!    fallback flips with rounding and creeps into the obstacle;
//! 3. with [`TimingSettings::slew`], re-solves in `U` intersected with a box
//!    around the last command, unless that box holds no input meeting (P).
//!
//! **Guarantee.** Under zero-order hold and the told delay, no lag: if
//! `h_0 = h_j(x(t + tau)) >= 0` and `u` meets (P), then over the hold
//! `hdot_j(x(s), u) >= hdot_j(x_0, u) - M s`, so
//! `h_j(x(t + tau + s)) >= h_0 (1 - s/T) + (M s / 2)(T - s) >= 0` for
//! `s in [0, T]`: `h` stays nonnegative *between* samples.
//!
//! **With a lag** the applied input over the hold is
//! `u_a(s) = u + (u_hat_a - u) e^{-s/lambda}`, so with `A = hdot_j(x_0, u)`
//! and `B = hdot_j(x_0, u_hat_a)`
//!
//! ```text
//! h_j(s) >= h_0 + A psi(s) + B Phi(s) - M s^2 / 2,   Phi(s) = lambda (1 - e^{-s/lambda}),  psi(s) = s - Phi(s),
//! ```
//!
//! and the filter imposes `A >= A_star`, the least `A` that keeps this
//! bound nonnegative on each of 16 pieces of the hold (a single row: the
//! bound is affine in `u`). The guarantee holds whenever that row is met
//! ([`FilterOutput::guaranteed`]); no row exists when the old input empties
//! the margin before the new command acts.
//!
//! **Braking look-ahead** ([`TimingSettings::lookahead`] `= H > 0`): the
//! rows look one hold ahead, but a lag keeps the input applied now in
//! effect after the next call. The filter keeps the QP's input `u` only if,
//! on the model (one RK4 step per simulated hold, the least value of the
//! cubic through each hold's ends), holding `u` for `T` and then braking
//! ([`lbcbf_dynamics::ControlAffine::braking_input`], the lag acting) keeps
//! `h_j >= nu T` for `H` seconds, told obstacle motion lowering every
//! margin at `L v_o` throughout; otherwise it bisects on the segment from
//! the braking input to `u` for the farthest input that passes, never below
//! the row the QP met. A check on the model, not an interval bound: it
//! makes the next calls' rows feasible in practice, it proves nothing.
//!
//! **Moving obstacles** with a speed bound `v_o`
//! ([`FilterSettings::obstacle_speed`]): every `W(q)` drops at most
//! `L v_o` per second ([`lbcbf_grid::MarginMap::w_lipschitz`]), so the
//! filter keeps `h_q(x, t) = W(q) - L v_o (t - t_map) - V(x - E q) >= 0`, a
//! lower bound of the true margin between map updates
//! ([`SwitchingFilter::set_map_time`]). In sampled data the preferred row
//! is the looser of that one and the *standing row* of
//! `h_s = W(q) - L v_o (T_m + tau + H) - V(x - E q)` (`T_m` the longest
//! interval between map times, promised in [`FilterSettings::map_interval`]
//! or seen, `tau` the delay, `H` the look-ahead), constant while the maps come
//! on time: a robot at rest, where no input raises `h`, may stand still
//! until the next map instead of rocking at the map rate. The loosest row,
//! which carries the claim, is unchanged.
//!
//! **Model error** ([`ModelError`], [`SwitchingFilter::set_model_error`]):
//! for a plant `xdot = f + g u_a + e` with `|e_k| <= err_k`, every row is
//! tightened by `sum_k |dh_j/dx_k| err_k` (at the state in continuous
//! time, as `G . err` with `G_k = sup_B |dV/dy_k|` over the hold's reach
//! box with sampled data, whose `B` and `M` also account for `e`; the
//! delay's prediction lowers the certified margin by `(G . err) tau`, to
//! first order), so `h_j` stays nonnegative for every plant within the
//! bound, as long as the inputs can counter the error.
//!
//! **Assumptions:** the model (up to a told [`ModelError`]), delay and lag are the true ones, calls come
//! every `T`, the state is measured exactly, obstacles move no faster than
//! `v_o` (`0`: not between map updates). Not covered: unknown delay beyond
//! the told one, measurement noise.
#![warn(missing_docs)]

mod alpha;
mod builder;
mod controller;
mod error;
mod footprint_filter;
mod hold_margin;
mod lag_bound;
mod model_error;
mod output;
mod predictor;
mod qp_clarabel;
mod qp_exact;
mod settings;
mod switching_filter;
mod timing;

pub use alpha::{CubicAlpha, ExtendedClassK, LinearAlpha};
pub use builder::FilterBuilder;
pub use controller::{Controller, SafetyFiltered};
pub use error::FilterError;
pub use footprint_filter::{FootprintFilter, FootprintOutput};
pub use lbcbf_validate::{InvalidSetting, NonFinite, Validate};
pub use model_error::ModelError;
pub use output::{FilterOutput, FilterStatus};
pub use predictor::Predictor;
pub use qp_clarabel::solve_cbf_clarabel;
pub use qp_exact::{ExactQp, ExactQpSettings, QpSolution};
pub use settings::{Fallback, FilterSettings, QpBackend, Selection};
pub use switching_filter::SwitchingFilter;
pub use timing::TimingSettings;
