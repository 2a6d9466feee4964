//! The grid `Q` of CBF centres and the margin map `W(q)`.
//!
//! # The objects
//!
//! One CBF per grid point `q` (Jang & Kim 2024, (15)):
//! `h_q(x) = W(q) - V(x - E q)`, with the margin (16), (21)
//!
//! ```text
//! W(q) = min{ b, min_i phi(dist_T(q, O_i ⊕ B_r)) } - epsilon - rho_q  <  min{ b, inf_{X_obs} V(x - E q) }
//! ```
//!
//! where `Vmin(dp) >= phi(|T dp|)` is the CLF's position bound
//! (docs/method.md, *The margin from a position bound*) and `0 <= rho_q <= 0.01 epsilon` a tie-breaking term
//! ([`MarginSettings::lift_regularization`], [`MarginMap::regularization`]).
//! Points with `W(q) <= 0` are dropped. The safe set is
//! `C = union_q {h_q >= 0}` and `h(x) = max_q h_q(x)`.
//!
//! # What is here
//!
//! - [`Grid`]: the regular grid (2-D cell centres, or the 1-D points of the
//!   cart-pole's track).
//! - [`MarginMap`]: build (pruned, parallel), incremental updates when
//!   obstacles move, appear or disappear.
//! - [`MarginMap::argmax`]: the exact argmax of `h_q(x)` (allocation-free,
//!   warm-started from the last answer): a steepest-ascent walk on the upper
//!   convex hull of the lifted points `(q, c_q)` ([`ArgmaxIndex::Hull`]; on
//!   2-D grids a triangle mesh built by Lawson flips and repaired locally
//!   after obstacle changes, [`HullKind`]), or a
//!   branch and bound over a max-pyramid of `W`
//!   ([`ArgmaxIndex::BranchAndBound`], cheap to keep current while obstacles
//!   move); both beside [`MarginMap::argmax_brute`].
#![warn(missing_docs)]

mod argmax;
mod clf_identity;
mod error;
mod footprint;
mod grid;
mod hull;
mod index_box;
mod margin_map;
mod paired;
mod pyramid;
mod scan;
mod settings;

pub use argmax::Argmax;
pub use clf_identity::ClfIdentity;
pub use error::GridError;
pub use footprint::{CoverDisk, Footprint, HeadingLayer, footprint_layers};
pub use grid::{Grid, GridAlignment};
pub use hull::HullKind;
pub use lbcbf_validate::{InvalidSetting, NonFinite, Validate};
pub use margin_map::MarginMap;
pub use paired::{MapEdit, PairedMap};
pub use settings::{ArgmaxIndex, MarginSettings};
