//! The paper's four scenarios (Section V, Table I parameters).

mod cartpole;
mod families;
mod multirotor;
mod rover;
mod rover_hw;
mod run;

pub use cartpole::cartpole;
pub use families::{
    cartpole_margin, cartpole_model, cartpole_track, multirotor_margin, multirotor_model,
    rover_hw_margin, rover_hw_model, rover_margin, rover_model,
};
pub use multirotor::multirotor;
pub use rover::rover;
pub use rover_hw::{ObstacleMotion, SAMPLED_DATA_EPSILON, rover_hw, rover_hw_with};
pub use run::{RunOutput, ScenarioOptions, Snapshot};
