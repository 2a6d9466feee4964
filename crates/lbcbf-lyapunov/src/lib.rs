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
//! ([`PositionBound`], design.md fact 1), which for a quadratic CLF is the
//! closed form of QP (22).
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
pub use position_bound::{Phi, PositionBound};
pub use quadratic::QuadraticClf;
pub use roa::{
    Certificate, RoaSettings, certify_box, certify_quadratic, core_level, falsify_quadratic,
    largest_certified_b, min_vdot,
};
pub use rover_clf::{RoverClf, RoverClfParams};
