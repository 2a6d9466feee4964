//! The cart-pole (paper V-B, Fig. 6).

use nalgebra::SVector;

use super::families::FamilySettings;
use super::run::{Parts, RunOutput, ScenarioOptions, run_parts};
use crate::error::SimError;
use crate::references::CartPoleOperator;

/// The cart-pole on the track `[-3, 3]` (walls are the half-lines `p < -3`,
/// `p > 3`), CLF level `b` (paper: 0.5) and the other values of
/// [`FamilySettings::CARTPOLE`]: LQR `Q = I4`, `R = 1`,
/// `gamma = 2`, 1-D grid `d = 0.01` (601 points), `delta_t = 0.01 s`, an
/// aggressive seeded operator `±2 N`.
pub fn cartpole(b: f64, opts: &ScenarioOptions) -> Result<RunOutput, SimError> {
    let (model, clf, care) = super::families::cartpole_model()?;
    let world = super::families::cartpole_track()?;
    let reference = CartPoleOperator::new(model.params().f_m, opts.seed.wrapping_add(17));
    let family = FamilySettings {
        b,
        ..FamilySettings::CARTPOLE
    };
    let loop_settings = super::run::continuous_loop(
        opts,
        family.reference_hold,
        if opts.quick { 5.0 } else { 30.0 },
        None,
    );
    let p = model.params();
    let settings = family.record(serde_json::json!({
        "model": "cart-pole (24)", "m1": p.m1, "m2": p.m2, "l": p.l, "g": p.g, "f_m": p.f_m,
        "care_residual": care.residual, "horizon": loop_settings.horizon,
        "operator_seed": opts.seed.wrapping_add(17), "mode": "continuous",
    }));
    run_parts(
        Parts {
            name: "cartpole".to_string(),
            scenario: "cartpole",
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
            x0: SVector::<f64, 4>::zeros(),
            loop_settings,
            state_names: ["p", "theta", "v", "omega"],
            input_names: ["u"],
            speed: |x| x[2].abs(),
            settings,
        },
        None,
    )
}
