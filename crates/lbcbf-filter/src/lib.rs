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
#![warn(missing_docs)]

mod alpha;
mod builder;
mod controller;
mod error;
mod hold_margin;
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
pub use output::{FilterOutput, FilterStatus};
pub use predictor::Predictor;
pub use qp_clarabel::solve_cbf_clarabel;
pub use qp_exact::{ExactQp, ExactQpSettings, QpSolution};
pub use settings::{FilterSettings, QpBackend, Selection};
pub use switching_filter::SwitchingFilter;
pub use timing::TimingSettings;
