//! The paper's model, CLF and margin settings of each scenario family, in
//! one place (the scenarios, the random episodes and the benches use them).

use lbcbf_dynamics::{CartPole, PlanarMultirotor, Rover, RoverParams};
use lbcbf_geometry::{Boundary, Inflation, World};
use lbcbf_grid::{GridAlignment, MarginSettings};
use lbcbf_lyapunov::{CareSettings, CareSolution, QuadraticClf, RoverClf, RoverClfParams};
use nalgebra::SMatrix;

use super::rover_hw::SAMPLED_DATA_EPSILON;
use crate::error::SimError;

/// The planar multirotor with its LQR CLF (`Q = 10 I6`, `R = 10 I2`).
pub fn multirotor_model()
-> Result<(PlanarMultirotor, QuadraticClf<6>, CareSolution<6, 2>), SimError> {
    let model = PlanarMultirotor::new(Default::default())?;
    let (clf, care) = QuadraticClf::from_lqr(
        &model,
        &(SMatrix::<f64, 6, 6>::identity() * 10.0),
        &(SMatrix::<f64, 2, 2>::identity() * 10.0),
        &CareSettings::default(),
    )?;
    Ok((model, clf, care))
}

/// The multirotor's margin settings: level `b`, `epsilon = 1e-6`, the
/// paper's inf-norm inflation (22).
pub fn multirotor_margin(b: f64) -> MarginSettings {
    MarginSettings {
        b,
        epsilon: 1e-6,
        inflation: Inflation::InfNormBox,
        ..Default::default()
    }
}

/// The cart-pole with its LQR CLF (`Q = I4`, `R = 1`).
pub fn cartpole_model() -> Result<(CartPole, QuadraticClf<4>, CareSolution<4, 1>), SimError> {
    let model = CartPole::new(Default::default())?;
    let (clf, care) = QuadraticClf::from_lqr(
        &model,
        &SMatrix::identity(),
        &SMatrix::identity(),
        &CareSettings::default(),
    )?;
    Ok((model, clf, care))
}

/// The cart-pole's track `[-3, 3]`: walls are the half-lines `p < -3`, `p > 3`.
pub fn cartpole_track() -> Result<World, SimError> {
    Ok(World::new(
        [-3.0, -1.0],
        [3.0, 1.0],
        vec![],
        0.0,
        None,
        None,
        Boundary::WallsX,
    )?)
}

/// The cart-pole's margin settings (level `b`, `epsilon = 1e-6`).
pub fn cartpole_margin(b: f64) -> MarginSettings {
    MarginSettings {
        b,
        epsilon: 1e-6,
        inflation: Inflation::Exact,
        ..Default::default()
    }
}

/// The rover (simulation parameters) with the CLF (26): `mu_v = 1`,
/// `mu_theta = 1e-3`, `a_m = 1`.
pub fn rover_model() -> Result<(Rover, RoverClf), SimError> {
    let model = Rover::new(RoverParams::SIMULATION)?;
    let clf = RoverClf::new(RoverClfParams {
        a_m: RoverParams::SIMULATION.a_m,
        mu_v: 1.0,
        mu_theta: 1e-3,
    })?;
    Ok((model, clf))
}

/// The rover's margin settings: `b = ∞`, inf-norm inflation, grid nodes
/// (points on the centre lines of 1 m gaps; see docs/method.md).
pub fn rover_margin() -> MarginSettings {
    MarginSettings {
        b: f64::INFINITY,
        epsilon: 1e-6,
        inflation: Inflation::InfNormBox,
        alignment: GridAlignment::Nodes,
        ..Default::default()
    }
}

/// The rover (hardware parameters) with the CLF (26) at `a_m = 0.18`.
pub fn rover_hw_model() -> Result<(Rover, RoverClf), SimError> {
    let params = RoverParams::HARDWARE;
    let model = Rover::new(params)?;
    let clf = RoverClf::new(RoverClfParams {
        a_m: params.a_m,
        mu_v: 1.0,
        mu_theta: 1e-3,
    })?;
    Ok((model, clf))
}

/// The rover hardware margin settings: `b = 0.1`, exact inflation of the
/// disks, `epsilon` = [`SAMPLED_DATA_EPSILON`].
pub fn rover_hw_margin() -> MarginSettings {
    MarginSettings {
        b: 0.1,
        epsilon: SAMPLED_DATA_EPSILON,
        inflation: Inflation::Exact,
        ..Default::default()
    }
}
