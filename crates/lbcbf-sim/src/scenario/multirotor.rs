//! The planar multirotor (paper V-A, Fig. 4 and 5).

use lbcbf_geometry::RandomGridWorld;
use nalgebra::SVector;

use super::families::FamilySettings;
use super::run::{Parts, RunOutput, ScenarioOptions, run_parts};
use crate::error::SimError;
use crate::planner::{Connectivity, GridPlanner};
use crate::references::MultirotorBangBang;

/// The multirotor in random world `world_index` (1..=4) with CLF level `b`
/// (certified; the paper's Table I has [`FamilySettings::MULTIROTOR`]`.b`
/// = 6) and the other values of [`FamilySettings::MULTIROTOR`]: LQR
/// `Q = 10 I6`, `R = 10 I2`, `gamma = 10`, `epsilon = 1e-6`, grid `0.5`,
/// squares `2.5` inflated by `r = 0.5` in the inf-norm (22), `delta_t = 0`,
/// bang-bang reference (23) held `Delta_t = 0.1 s`.
pub fn multirotor(world_index: u64, b: f64, opts: &ScenarioOptions) -> Result<RunOutput, SimError> {
    let (model, clf, care) = super::families::multirotor_model()?;
    let world = RandomGridWorld::multirotor().generate(opts.seed * 1000 + world_index)?;
    let start = world.start().unwrap_or_default();
    let goal = world.goal().unwrap_or_default();
    let family = FamilySettings {
        b,
        ..FamilySettings::MULTIROTOR
    };
    let planner = GridPlanner::new(&world, family.grid, 0.0, Connectivity::Four)?;
    let reference = MultirotorBangBang::new(planner, goal, model.params().thrust_max);
    let loop_settings = super::run::continuous_loop(
        opts,
        family.reference_hold,
        if opts.quick { 6.0 } else { 60.0 },
        Some(0.5),
    );
    let settings = family.record(serde_json::json!({
        "model": "planar multirotor (18)", "care_residual": care.residual,
        "obstacle_size": RandomGridWorld::multirotor().obstacle_size, "robot_radius": world.robot_radius(),
        "horizon": loop_settings.horizon, "world_seed": opts.seed * 1000 + world_index,
        "rtol": loop_settings.integrator.rtol, "atol": loop_settings.integrator.atol,
        "mode": "continuous",
    }));
    let x0 = SVector::<f64, 6>::from([start.x, 0.0, start.y, 0.0, 0.0, 0.0]);
    run_parts(
        Parts {
            name: format!("multirotor-{world_index}"),
            scenario: "multirotor",
            model,
            clf,
            world,
            d: family.grid,
            margin: family.margin(),
            filter: lbcbf_filter::FilterSettings {
                timing: opts.filter_timing(),
                ..family.filter()
            },
            reference: reference.clone(),
            unfiltered_reference: Some(reference),
            x0,
            loop_settings,
            state_names: ["px", "vx", "py", "vy", "theta", "omega"],
            input_names: ["f1", "f2"],
            speed: |x| x[1].hypot(x[3]),
            settings,
        },
        None,
    )
}
