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
//! - **Shell** `{rho <= V <= b}` ([`certify_quadratic`]): best-first branch
//!   and bound over boxes in the coordinates `y = L^T x` (`S = L L^T`), where
//!   `V = 1/2 |y|^2`: the level sets are balls, so pruning a box outside
//!   `{V <= b}` or inside the core is exact, and `x = L^{-T} y` is linear, so
//!   the model's linear structure survives. Bounds are rigorous
//!   ([`Interval`], outward rounding): the natural extension intersected
//!   with the centred (mean-value) form from interval gradients ([`Dual`]
//!   over intervals), then, for boxes that fail, a second-order Taylor form
//!   `F(m) + grad F(m) . d + 1/2 d^T [H] d` with the interval Hessian
//!   (nested duals), where `F = A - sum_j r_j sigma_j c_j` on boxes where
//!   each `c_j` keeps its sign `sigma_j`. The drift and the centre input
//!   `g m` are summed before bounding (gravity against the hover thrust
//!   cancels). A box is certified when the bound is `<= 0`, split otherwise
//!   along the side of largest smear `|dF/dy_k| width_k`; boxes are
//!   evaluated in parallel (rayon) in rounds of the worst bounds. A box
//!   centre with `min_u Vdot > 0` is a counterexample.
//! - **Core** `{V <= rho}` (where `min_u Vdot = 0` at the origin, so interval
//!   bounds never go below 0): the LQR input `u = u_eq - K x` stays in `U`
//!   (closed form over the ellipsoid), and the closed-loop `Phi(x) = Vdot(x,
//!   u_eq - K x)` has `Phi(0) = 0`, `grad Phi(0) = 0`, so
//!   `Phi(x) = int_0^1 (1 - t) x^T H(t x) x dt`; the ellipsoid is covered by
//!   boxes on each of which every matrix of the interval Hessian is negative
//!   definite (`lambda_max(mid H) + lambda_max(rad H) < 0`), hence `Phi < 0`
//!   on the core minus the origin (the boxes cover the ball `|y|^2 <= 2 rho`;
//!   definiteness in `y` and `x` agree by congruence). `rho` is the largest
//!   level (halving from `b`, then bisection in `log rho`) for which both
//!   hold.
//! - **Boxes of states** ([`certify_box`]): the same bounds in `x` for any
//!   CLF, over an explicit box (the rover's (26), which is not quadratic).
//! - **Falsifier** ([`falsify_quadratic`]): random rays scanned to their
//!   first violation, then a local search on the sphere and on the surface
//!   where an input loses its authority (`c_j = 0`, where violations live):
//!   an upper end for every certificate.

mod bisect;
mod bounds;
mod box_certificate;
mod core;
mod falsify;
mod search;
mod settings;
mod shell;

pub use bisect::largest_certified_b;
pub use box_certificate::certify_box;
pub use core::core_level;
pub use falsify::{falsify_quadratic, min_vdot};
pub use settings::{Certificate, RoaSettings};
pub use shell::certify_quadratic;
