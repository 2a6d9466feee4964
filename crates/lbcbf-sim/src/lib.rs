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
//!   [`MultirotorBangBang`] (23), [`RoverPathTracker`], [`PurePursuit`], [`MultirotorPathTracker`], [`CartPoleOperator`],
//!   [`RoverOperator`].
//! - [`Metrics`]: min `h`, time with `h < 0`, collisions (parry ground
//!   truth), inputs outside `U`, goal, intervention, switches, filter time.
//! - [`scenario`]: the paper's four scenarios with Table I parameters
//!   ([`scenario::FamilySettings`], one value per family).
//!
//! ```
//! use lbcbf_filter::FilterBuilder;
//! use lbcbf_geometry::{Obstacle, World};
//! use lbcbf_sim::scenario::{FamilySettings, rover_hw_model};
//! use lbcbf_sim::{LoopMode, LoopSettings, Metrics, simulate};
//! use nalgebra::{SVector, Vector2, Vector4};
//!
//! let family = FamilySettings::ROVER_HW;
//! let (model, clf) = rover_hw_model().unwrap();
//! let mut world = World::builder([0.0, 0.0], [3.0, 3.0])
//!     .obstacle(Obstacle::ball([1.5, 1.5], 0.25))
//!     .robot_radius(0.25)
//!     .build()
//!     .unwrap();
//! let mut filter = FilterBuilder::new(model.clone(), clf)
//!     .spacing(0.05)
//!     .margin(family.margin())
//!     .settings(family.filter())
//!     .build(&world)
//!     .unwrap();
//! // full throttle at the obstacle, a 50 Hz digital controller, 4 s
//! let mut reference = |_t: f64, _x: &SVector<f64, 4>| Vector2::new(0.18, 0.0);
//! let settings = LoopSettings {
//!     mode: LoopMode::SampledData { rate_hz: 50.0 },
//!     horizon: 4.0,
//!     ..Default::default()
//! };
//! let x0 = Vector4::new(0.6, 0.6, 0.0, std::f64::consts::FRAC_PI_4);
//! let traj = simulate(&model, Some(&mut filter), &mut reference, &mut world, &x0, &settings, None)
//!     .unwrap();
//! let m = Metrics::of(&traj, 0.0);
//! assert!(!m.collided && m.input_violations == 0);
//! ```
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

pub use closed_loop::{Hook, LoopMode, LoopSettings, Mismatch, PositionNoise, simulate};
pub use error::SimError;
pub use integrator::{Dopri5, Dopri5Settings, Dopri5Stats, Observed};
pub use lbcbf_validate::{InvalidSetting, Validate};
pub use metrics::{Metrics, TimeStats};
pub use planner::{Connectivity, GridPlanner};
pub use references::{
    CartPoleOperator, MultirotorBangBang, MultirotorPathTracker, PurePursuit, RoverOperator,
    RoverPathTracker,
};
pub use trajectory::{Sample, Trajectory};
