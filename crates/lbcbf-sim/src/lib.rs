//! Closed-loop simulation for the `lbcbf` safety filter.
//!
//! # The object
//!
//! The closed loop (paper (2), (12)): `xdot = f(x) + g(x) k(t, j, x)` with
//! the switching filter `k` of `lbcbf-filter` between a reference
//! controller and the plant, in two modes:
//!
//! - [`LoopMode::Continuous`]: the filter inside every right-hand side (the
//!   paper's MATLAB `ode45` simulations), integration restarted at switching
//!   instants `k delta_t` and reference holds `k Delta_t`;
//! - [`LoopMode::SampledData`]: a digital controller with zero-order hold,
//!   optional command delay and actuator lag ([`Mismatch`]).
//!
//! # What is here
//!
//! - [`Dopri5`]: adaptive Dormand–Prince 5(4) with PI step control.
//! - [`simulate`]: one closed-loop run, recorded as a [`Trajectory`].
//! - [`GridPlanner`] (A* with `pathfinding`) and the references:
//!   [`MultirotorBangBang`] (23), [`RoverPathTracker`], [`CartPoleOperator`],
//!   [`RoverOperator`].
//! - [`Metrics`]: min `h`, time with `h < 0`, collisions (parry ground
//!   truth), inputs outside `U`, goal, intervention, switches, filter time.
//! - [`scenario`]: the paper's four scenarios with Table I parameters.
#![warn(missing_docs)]

mod closed_loop;
pub mod episode;
mod error;
mod integrator;
mod metrics;
mod planner;
mod references;
pub mod scenario;
mod trajectory;

pub use closed_loop::{Hook, LoopMode, LoopSettings, Mismatch, simulate};
pub use error::SimError;
pub use integrator::{Dopri5, Dopri5Settings, Dopri5Stats};
pub use metrics::{Metrics, TimeStats};
pub use planner::{Connectivity, GridPlanner};
pub use references::{CartPoleOperator, MultirotorBangBang, RoverOperator, RoverPathTracker};
pub use trajectory::{Sample, Trajectory};
