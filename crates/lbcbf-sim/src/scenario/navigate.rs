//! Navigation on a map: the TurtleBot-like rover tracks a planned path
//! through a margin map built elsewhere (an occupancy grid's), at the
//! controller rate with the sampled-data guarantee.

use lbcbf_filter::{FilterSettings, TimingSettings};
use lbcbf_geometry::World;
use lbcbf_grid::MarginMap;
use nalgebra::{Vector2, Vector4};

use super::families::{FamilySettings, rover_hw_model};
use super::run::{Parts, RunOutput, run_parts_with};
use crate::closed_loop::{LoopMode, LoopSettings};
use crate::error::SimError;
use crate::integrator::Dopri5Settings;
use crate::references::RoverPathTracker;

/// A navigation run.
pub struct Navigation<'a> {
    /// The world: the map's extent (walls), the start and the goal.
    pub world: World,
    /// `W(q)` over the map, built for [`rover_hw_model`]'s CLF.
    pub map: MarginMap,
    /// The time the map and `W(q)` took \[ms\] (the offline phase).
    pub offline_ms: f64,
    /// The path from the start to the goal (the planner's).
    pub path: Vec<Vector2<f64>>,
    /// The initial heading \[rad\].
    pub theta0: f64,
    /// The simulated horizon \[s\].
    pub horizon: f64,
    /// The controller rate \[Hz\].
    pub rate_hz: f64,
    /// The robot disk's clearance at a position (the map's cells).
    pub clearance: &'a dyn Fn(&Vector2<f64>) -> f64,
    /// The run's parameters for the JSON record.
    pub settings: serde_json::Value,
}

impl std::fmt::Debug for Navigation<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Navigation")
            .field("path", &self.path.len())
            .field("horizon", &self.horizon)
            .field("rate_hz", &self.rate_hz)
            .finish_non_exhaustive()
    }
}

/// Runs the rover along `nav.path` with the filter on `nav.map`; stops at
/// the goal (within `0.15 m`).
pub fn navigate_rover(nav: Navigation<'_>) -> Result<RunOutput, SimError> {
    let family = FamilySettings::ROVER_HW;
    let (model, clf) = rover_hw_model()?;
    let start = nav.path.first().copied().unwrap_or_default();
    let mut reference = RoverPathTracker::new(nav.path.clone());
    // a TurtleBot's top speed; the filter brakes below it near obstacles
    reference.v_max = 0.22;
    reference.goal_radius = 0.1;
    let loop_settings = LoopSettings {
        mode: LoopMode::SampledData {
            rate_hz: nav.rate_hz,
        },
        horizon: nav.horizon,
        integrator: Dopri5Settings {
            rtol: 1e-8,
            atol: 1e-10,
            h_max: 0.01,
            h_floor: 0.0,
            ..Default::default()
        },
        goal_radius: Some(0.15),
        stop_on_collision: false,
        ..Default::default()
    };
    let settings = family.record(nav.settings);
    run_parts_with(
        Parts {
            name: "navigate".to_string(),
            scenario: "navigate",
            model,
            clf,
            world: nav.world,
            d: nav.map.grid().d(),
            margin: *nav.map.settings(),
            filter: FilterSettings {
                timing: TimingSettings::sampled(nav.rate_hz, 0.0, 0.0),
                ..family.filter()
            },
            reference,
            unfiltered_reference: None,
            x0: Vector4::new(start.x, start.y, 0.0, nav.theta0),
            loop_settings,
            state_names: ["px", "py", "v", "theta"],
            input_names: ["a", "omega"],
            speed: |x| x[2].abs(),
            settings,
        },
        Some((nav.map, nav.offline_ms)),
        Some(nav.clearance),
        None,
    )
}
