//! Control Lyapunov functions for the `lbcbf` safety filter.
//!
//! # The objects
//!
//! A CLF `V` on `D = {x : V(x) <= b}` (Jang & Kim 2024, Assumption 2):
//! `V(0) = 0`, `V > 0` elsewhere, and for every `x in D` some `u in U` gives
//! `Vdot(x, u) = dV/dx (f(x) + g(x) u) <= 0`. Each grid point `q` turns it
//! into a Lyapunov-based CBF `h_q(x) = W(q) - V(x - E q)` (15); the margin
//! `W(q)` needs a lower bound of `V` over all states at a given position,
//!
//! ```text
//! Vmin(dp) = inf { V(x) : position(x) = dp } >= phi(|T dp|)
//! ```
//!
//! ([`PositionBound`], see *The position bound* below), which for a
//! quadratic CLF is the closed form of QP (22).
//!
//! # The position bound
//!
//! Obstacles constrain only positions, so
//! `inf_{x in X_obs} V(x - E q) = inf_{p in O ⊕ B_r} Vmin(p - q)`. Both CLF
//! families bound `Vmin` below by `phi(|T dp|)` with `phi` increasing and
//! `T` linear:
//!
//! - quadratic `V = 1/2 x^T S x`: `Vmin(dp) = 1/2 dp^T S~ dp` exactly, with
//!   `S~` the Schur complement of `S` onto the position block:
//!   `T = chol(S~)^T`, `phi(s) = s^2 / 2`;
//! - the rover's (26): minimising over `v` and `theta` gives `T = I` and
//!   `phi = Vbar`, `Vbar(s) = s^2 / 2` for `s <= mu_v a_m`, else
//!   `mu_v a_m s - (mu_v a_m)^2 / 2` ([`Phi::Huber`]). It is a **lower**
//!   bound of `V` (the paper's (27) calls it an upper bound); only a lower
//!   bound makes the margin safe.
//!
//! Because `phi` is increasing, `inf_{p in O} phi(|T (p - q)|) =
//! phi(dist_T(q, O))`: the margin `W(q) = min{b, min_i phi(dist_T(q, O_i ⊕
//! B_r))} - epsilon` needs one metric distance per (grid point, obstacle).
//!
//! # What is here
//!
//! - [`Clf`]: the trait (value and gradient generic over the scalar, the
//!   position bound, the translation structure used by the fast argmax).
//! - [`QuadraticClf`]: `V = 1/2 x^T S x` (19), `S` from the LQR through
//!   [`solve_care`]: `A^T S + S A - S B R^{-1} B^T S + Q = 0`.
//! - [`RoverClf`]: the rover's (26) with the lower bound `Vbar` of (27).
//!
//! ```
//! use lbcbf_lyapunov::{Clf, RoverClf};
//! use nalgebra::{Vector2, Vector4};
//! let clf = RoverClf::new(Default::default()).unwrap();
//! let x = Vector4::new(3.0, -1.0, 0.7, 0.2);
//! assert!(clf.value(&x) >= clf.v_bar(&Vector2::new(3.0, -1.0)));
//! ```
#![warn(missing_docs)]

mod care;
mod clf;
pub mod decompose;
mod dual;
mod error;
mod interval;
mod position_bound;
mod quadratic;
mod roa;
mod rover_clf;

pub use care::{CareSettings, CareSolution, solve_care};
pub use clf::Clf;
pub use dual::Dual;
pub use error::LyapunovError;
pub use interval::Interval;
pub use lbcbf_validate::{InvalidSetting, NonFinite, Validate};
pub use position_bound::{Phi, PositionBound};
pub use quadratic::QuadraticClf;
pub use roa::{
    Certificate, RoaSettings, certify_box, certify_quadratic, core_level, falsify_quadratic,
    largest_certified_b, min_vdot,
};
pub use rover_clf::{RoverClf, RoverClfParams};
