//! Closed-loop simulation for the `lbcbf` safety filter.
#![warn(missing_docs)]

mod closed_loop;
mod error;
mod integrator;
mod trajectory;

pub use closed_loop::{Hook, LoopMode, LoopSettings, Mismatch, simulate};
pub use error::SimError;
pub use integrator::{Dopri5, Dopri5Settings, Dopri5Stats};
pub use trajectory::{Sample, Trajectory};
