//! The region-of-attraction certificate (paper (20), Assumption 2): branch
//! and bound on
//!
//! ```text
//! F(b) = max_{V(x) <= b} min_{u in U} dV/dx (f(x) + g(x) u)  <=  0
//! ```
//!
//! for a quadratic CLF and a box `U`, where `min_u` of the linear function
//! `A(x) + c(x) . u` is separable: `sum_j c_j m_j - |c_j| r_j` (`m`, `r` the
//! centre and radius of `U`).
//!
//! - **Shell** `{rho <= V <= b}`: best-first branch and bound over boxes with
//!   rigorous interval bounds ([`Interval`]): the natural extension
//!   intersected with the centred (mean-value) form from interval gradients
//!   ([`Dual`] over intervals). A box is certified when the upper bound of
//!   `min_u Vdot` is `<= 0`, pruned when it lies outside `{V <= b}` or inside
//!   the core, split along its widest side otherwise. A box centre with
//!   `min_u Vdot > 0` is a counterexample.
//! - **Core** `{V <= rho}` (where `min_u Vdot = 0` at the origin, so interval
//!   bounds never go below 0): the LQR input `u = u_eq - K x` stays in `U`
//!   (closed form over the ellipsoid), and the closed-loop `Phi(x) = Vdot(x,
//!   u_eq - K x)` has `Phi(0) = 0`, `grad Phi(0) = 0`, so
//!   `Phi(x) = int_0^1 (1 - t) x^T H(t x) x dt`; the ellipsoid is covered by
//!   boxes on each of which every matrix of the interval Hessian is negative
//!   definite (`lambda_max(mid H) + lambda_max(rad H) < 0`), hence `Phi < 0`
//!   on the core minus the origin. `rho` is the largest level (halving from
//!   `b`, then bisection in `log rho`) for which both hold.

mod bisect;
mod bounds;
mod core;
mod falsify;
mod settings;
mod shell;

pub use bisect::largest_certified_b;
pub use core::core_level;
pub use falsify::{falsify_quadratic, min_vdot};
pub use settings::{Certificate, RoaSettings};
pub use shell::certify_quadratic;
