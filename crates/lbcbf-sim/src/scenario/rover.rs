//! The ground rover in simulation (paper V-C, Fig. 7 and 8).

use lbcbf_geometry::RandomGridWorld;
use nalgebra::Vector4;

use super::families::{FamilySettings, HARDWARE_SLEW, lookahead_horizon};
use super::run::{Parts, RunOutput, ScenarioOptions, run_parts};
use crate::error::SimError;
use crate::planner::{Connectivity, GridPlanner};
use crate::references::RoverPathTracker;

/// The rover in random world `world_index` (1..=4) with the values of
/// [`FamilySettings::ROVER`]: CLF (26) with
/// `mu_v = 1`, `mu_theta = 1e-3`, `a_m = 1`, `b = ∞`, `gamma = 1.5`, grid
/// `0.25`, squares `1 x 1` inflated by `r = 0.3` in the inf-norm,
/// `delta_t = 0`, an aggressive P-tracker of the A* path held `0.05 s`.
pub fn rover(world_index: u64, opts: &ScenarioOptions) -> Result<RunOutput, SimError> {
    let (model, clf) = super::families::rover_model()?;
    let world = RandomGridWorld::rover().generate(opts.seed * 1000 + 100 + world_index)?;
    let start = world.start().unwrap_or_default();
    let goal = world.goal().unwrap_or_default();
    // plan on the 1 m obstacle grid: the path runs down the middle of the
    // gaps, inside C (a path hugging the obstacles deadlocks the filter)
    let planner = GridPlanner::new(&world, 1.0, 0.1, Connectivity::Eight)?;
    let path = planner.plan(&start, &goal)?;
    let reference = RoverPathTracker::new(path);
    let family = FamilySettings::ROVER;
    let loop_settings = super::run::continuous_loop(
        opts,
        family.reference_hold,
        if opts.quick { 6.0 } else { 60.0 },
        Some(0.3),
    );
    let settings = family.record(serde_json::json!({
        "model": "ground rover (25)", "clf": "(26)",
        "obstacle_size": RandomGridWorld::rover().obstacle_size, "robot_radius": world.robot_radius(),
        "horizon": loop_settings.horizon, "world_seed": opts.seed * 1000 + 100 + world_index,
        "tracker_v_max": reference.v_max, "mode": "continuous",
    }));
    run_parts(
        Parts {
            name: format!("rover-{world_index}"),
            scenario: "rover",
            model,
            clf,
            world,
            d: family.grid,
            margin: family.margin(),
            filter: lbcbf_filter::FilterSettings {
                // sampled (`--sampled-hz`): the hardware's slew limit and
                // braking look-ahead too (`HardwareTiming::slew`,
                // `HardwareTiming::lookahead`); without
                // either the held rover can creep into a corner of C at a
                // standstill (docs/experiments.md, the 50 Hz sampled-data
                // table)
                timing: lbcbf_filter::TimingSettings {
                    slew: if opts.sampled_rate_hz.is_some() {
                        opts.hardware.map_or(HARDWARE_SLEW, |h| h.slew)
                    } else {
                        0.0
                    },
                    lookahead: match opts.sampled_rate_hz {
                        Some(r) if opts.hardware.is_none_or(|h| h.lookahead) => {
                            lookahead_horizon(1.0 / r, 0.0)
                        }
                        _ => 0.0,
                    },
                    ..opts.filter_timing()
                },
                fallback: opts.fallback,
                ..family.filter()
            },
            reference: reference.clone(),
            unfiltered_reference: Some(reference),
            x0: Vector4::new(start.x, start.y, 0.0, std::f64::consts::FRAC_PI_4),
            loop_settings,
            state_names: ["px", "py", "v", "theta"],
            input_names: ["a", "omega"],
            speed: |x| x[2].abs(),
            settings,
        },
        None,
    )
}
