//! The paper's four scenarios (Section V, Table I parameters).

mod cartpole;
mod families;
mod multirotor;
mod navigate;
mod rover;
mod rover_hw;
mod run;

pub use cartpole::cartpole;
pub use families::{
    FamilySettings, HARDWARE_BOUND_REUSE, HARDWARE_LOOKAHEAD_LAGS, HARDWARE_MISMATCH,
    HARDWARE_RATE_HZ, HARDWARE_SLEW, cartpole_model, cartpole_track, lookahead_horizon,
    multirotor_model, rover_hw_model, rover_model,
};
pub use multirotor::multirotor;
pub use navigate::{Navigation, ScanFeed, Window, navigate_multirotor, navigate_rover};
pub use rover::rover;
pub use rover_hw::{HardwareTiming, ObstacleMotion, RoverHwFilter, rover_hw, rover_hw_with};
pub use run::{RunOutput, ScenarioOptions, Snapshot};
