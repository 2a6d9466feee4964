//! The paper's Table I parameters of each scenario family, in one place.
//!
//! [`FamilySettings`] holds every value of a family that more than one
//! place needs: the scenarios, the random episodes, the benches and the
//! xtask read it, and the JSON `settings` record of a run is serialised
//! from it. Nothing here is typed twice.

use lbcbf_dynamics::{CartPole, PlanarMultirotor, Rover, RoverParams};
use lbcbf_filter::{FilterSettings, LinearAlpha, Selection};
use lbcbf_geometry::{Boundary, Inflation, World};
use lbcbf_grid::{ArgmaxIndex, GridAlignment, MarginSettings};
use lbcbf_lyapunov::{CareSettings, CareSolution, QuadraticClf, RoverClf, RoverClfParams};
use nalgebra::SMatrix;
use serde::{Serialize, Serializer};

use crate::closed_loop::Mismatch;
use crate::error::SimError;

/// The simulated hardware's timing (paper V-D): the controller rate
/// \[Hz\].
pub const HARDWARE_RATE_HZ: f64 = 100.0;

/// The simulated hardware's command delay (20 ms) and first-order actuator
/// lag (50 ms).
pub const HARDWARE_MISMATCH: Mismatch = Mismatch {
    actuator_lag: 0.05,
    command_delay: 0.02,
};

/// The rover hardware filter's slew limit ([`lbcbf_filter::TimingSettings::slew`]):
/// the command crosses `U` in no less than 2 s (`0.18 m/s^3` on `a`,
/// `1.4 rad/s^2` on `omega`). Measured on rover-hw seed 0
/// (`docs/experiments.md`): the input variation is 2.1/s against 10.6/s
/// without the limit (11.3/s for the continuous-time filter); the
/// intervention `∫|u - u_ref|` rises from 30 to 44.
pub const HARDWARE_SLEW: f64 = 0.5;

/// The rover hardware filter's reuse of the hold bound
/// ([`lbcbf_filter::TimingSettings::bound_reuse`]): the step falls from
/// 2.4 µs (the default 2) to 0.93 µs (the 1 µs budget at 100 Hz), and
/// rover-hw seed 0, its obstacles untold, keeps `min h = 7.7e-4` (3.9e-4
/// with 2), intervention 46 (44).
pub const HARDWARE_BOUND_REUSE: f64 = 12.0;

/// The rovers' braking look-ahead in lag time constants
/// ([`lookahead_horizon`]): after two of them the applied deceleration is
/// within `e^-2` (14 %) of the commanded one. Longer sees more of the lag
/// (after five, within 1 %: braking at `a_m` then keeps the braking point
/// of the rover's CLF where it is), but told obstacle motion lowers every
/// margin at `L v_o` over the whole horizon, so a longer one refuses more
/// starts and binds more often (bursts in the input) for margin the
/// obstacles rarely take. With two, the rover-hw campaign's accepted
/// starts keep `h >= 0` and its worst corner's input stays as smooth as
/// the untold run's (docs/experiments.md).
pub const HARDWARE_LOOKAHEAD_LAGS: f64 = 2.0;

/// The rovers' braking look-ahead ([`lbcbf_filter::TimingSettings::lookahead`])
/// at hold period `period` and actuator lag `lag` \[s\]:
/// [`HARDWARE_LOOKAHEAD_LAGS`] lags and one period (without a lag, one
/// braking hold after the command's: what the one-hold condition misses at
/// a standstill, where accelerating now leaves the next hold no input).
pub fn lookahead_horizon(period: f64, lag: f64) -> f64 {
    HARDWARE_LOOKAHEAD_LAGS * lag + period
}

/// The Table I values of one scenario family.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FamilySettings {
    /// The family (`multirotor`, `cartpole`, `rover`, `rover-hw`).
    pub family: &'static str,
    /// The CLF level `b` of `D = {V <= b}` (`∞` for the rover's (26),
    /// serialised as `"inf"`). The LQR levels are certified before use.
    #[serde(serialize_with = "level")]
    pub b: f64,
    /// `alpha(h) = gamma h`.
    pub gamma: f64,
    /// The margin `epsilon` of (21).
    pub epsilon: f64,
    /// The grid spacing `d` of the scenario \[m\].
    pub grid: f64,
    /// The grid spacing of the random episodes (campaigns, property tests)
    /// \[m\]. Equal to `grid` except rover-hw: its episodes run on 0.05 m
    /// (about 3,600 points instead of 22,000) because every episode builds
    /// its own map and re-selects the CBF after every integration step
    /// (`delta_t = 0`), and a 10,000-episode campaign must fit CI's budget.
    pub episode_grid: f64,
    /// How obstacles are grown by the robot disk.
    pub inflation: Inflation,
    /// Where the grid points sit.
    #[serde(serialize_with = "debug_name")]
    pub alignment: GridAlignment,
    /// The argmax index of the scenario (rover-hw: branch and bound, its
    /// obstacles move every 0.1 s; the episodes' worlds are static and use
    /// the hull).
    #[serde(serialize_with = "debug_name")]
    pub argmax_index: ArgmaxIndex,
    /// The switching interval `delta_t` \[s\] (`0`: the naive (14)).
    pub delta_t: f64,
    /// The reference hold `Delta_t` of the continuous scenarios \[s\].
    pub reference_hold: f64,
    /// LQR weights `Q = lqr_q I`, `R = lqr_r I` (LQR families).
    pub lqr_q: Option<f64>,
    /// See `lqr_q`.
    pub lqr_r: Option<f64>,
    /// The speed weight `mu_v` of (26) (rover families).
    pub mu_v: Option<f64>,
    /// The heading weight `mu_theta` of (26) (rover families).
    pub mu_theta: Option<f64>,
    /// The rover's parameters (`a_m`, `omega_m`; rover families).
    #[serde(skip)]
    pub rover: Option<RoverParams>,
}

fn level<S: Serializer>(b: &f64, s: S) -> Result<S::Ok, S::Error> {
    if b.is_infinite() {
        s.serialize_str("inf")
    } else {
        s.serialize_f64(*b)
    }
}

fn debug_name<T: std::fmt::Debug, S: Serializer>(v: &T, s: S) -> Result<S::Ok, S::Error> {
    // CellCenters -> cell_centers, BranchAndBound -> branch_and_bound
    let name = format!("{v:?}");
    let mut out = String::with_capacity(name.len() + 4);
    for (i, c) in name.chars().enumerate() {
        if c.is_uppercase() && i > 0 {
            out.push('_');
        }
        out.push(c.to_ascii_lowercase());
    }
    s.serialize_str(&out)
}

impl FamilySettings {
    /// The planar multirotor (V-A): LQR `Q = R = 10 I`, `b = 6`,
    /// `gamma = 10`, grid 0.5, the paper's inf-norm inflation (22).
    pub const MULTIROTOR: Self = Self {
        family: "multirotor",
        b: 6.0,
        gamma: 10.0,
        epsilon: 1e-6,
        grid: 0.5,
        episode_grid: 0.5,
        inflation: Inflation::InfNormBox,
        alignment: GridAlignment::CellCenters,
        argmax_index: ArgmaxIndex::Hull,
        delta_t: 0.0,
        reference_hold: 0.1,
        lqr_q: Some(10.0),
        lqr_r: Some(10.0),
        mu_v: None,
        mu_theta: None,
        rover: None,
    };

    /// The cart-pole (V-B): LQR `Q = I4`, `R = 1`, `b = 0.5`, `gamma = 2`,
    /// 1-D grid 0.01, `delta_t = 0.01 s`.
    pub const CARTPOLE: Self = Self {
        family: "cartpole",
        b: 0.5,
        gamma: 2.0,
        epsilon: 1e-6,
        grid: 0.01,
        episode_grid: 0.01,
        inflation: Inflation::Exact,
        alignment: GridAlignment::CellCenters,
        argmax_index: ArgmaxIndex::Hull,
        delta_t: 0.01,
        reference_hold: 0.05,
        lqr_q: Some(1.0),
        lqr_r: Some(1.0),
        mu_v: None,
        mu_theta: None,
        rover: None,
    };

    /// The rover in simulation (V-C): (26) with `mu_v = 1`,
    /// `mu_theta = 1e-3`, `a_m = 1`, `b = ∞`, `gamma = 1.5`, grid 0.25 on
    /// the nodes (points on the centre lines of 1 m gaps; docs/method.md).
    pub const ROVER: Self = Self {
        family: "rover",
        b: f64::INFINITY,
        gamma: 1.5,
        epsilon: 1e-6,
        grid: 0.25,
        episode_grid: 0.25,
        inflation: Inflation::InfNormBox,
        alignment: GridAlignment::Nodes,
        argmax_index: ArgmaxIndex::Hull,
        delta_t: 0.0,
        reference_hold: 0.05,
        lqr_q: None,
        lqr_r: None,
        mu_v: Some(1.0),
        mu_theta: Some(1e-3),
        rover: Some(RoverParams::SIMULATION),
    };

    /// The rover hardware (V-D): (26) with `a_m = 0.18`, `omega_m = 1.4`,
    /// `b = 0.1`, `gamma = 1`, grid 0.02, exact inflation of the disks,
    /// `delta_t = 0.01 s`, the paper's `epsilon = 1e-6` (the filter is told
    /// the timing: no dips to hide).
    pub const ROVER_HW: Self = Self {
        family: "rover-hw",
        b: 0.1,
        gamma: 1.0,
        epsilon: 1e-6,
        grid: 0.02,
        episode_grid: 0.05,
        inflation: Inflation::Exact,
        alignment: GridAlignment::CellCenters,
        argmax_index: ArgmaxIndex::BranchAndBound,
        delta_t: 0.01,
        reference_hold: 0.05,
        lqr_q: None,
        lqr_r: None,
        mu_v: Some(1.0),
        mu_theta: Some(1e-3),
        rover: Some(RoverParams::HARDWARE),
    };

    /// The margin-map settings (the scenario's argmax index).
    pub fn margin(&self) -> MarginSettings {
        MarginSettings {
            b: self.b,
            epsilon: self.epsilon,
            inflation: self.inflation,
            alignment: self.alignment,
            argmax_index: self.argmax_index,
            ..Default::default()
        }
    }

    /// The filter settings: `alpha(h) = gamma h`, `delta_t`, the paper's
    /// `MaxH` selection.
    pub fn filter(&self) -> FilterSettings<LinearAlpha> {
        FilterSettings {
            alpha: LinearAlpha { gamma: self.gamma },
            delta_t: self.delta_t,
            selection: Selection::MaxH,
            ..Default::default()
        }
    }

    /// The JSON `settings` record of a run: these values, with the run's
    /// own (`extra`: horizon, seeds, mode, ...) merged in.
    pub fn record(&self, extra: serde_json::Value) -> serde_json::Value {
        let mut v = serde_json::to_value(self).unwrap_or_default();
        if let (Some(rec), serde_json::Value::Object(more)) = (v.as_object_mut(), extra) {
            if let Some(p) = self.rover {
                rec.insert("a_m".into(), p.a_m.into());
                rec.insert("omega_m".into(), p.omega_m.into());
            }
            rec.extend(more);
        }
        v
    }

    fn lqr_weights(&self) -> (f64, f64) {
        (self.lqr_q.unwrap_or(1.0), self.lqr_r.unwrap_or(1.0))
    }

    fn rover_clf(&self) -> Result<(Rover, RoverClf), SimError> {
        let params = self.rover.unwrap_or(RoverParams::SIMULATION);
        let model = Rover::new(params)?;
        let clf = RoverClf::new(RoverClfParams {
            a_m: params.a_m,
            mu_v: self.mu_v.unwrap_or(1.0),
            mu_theta: self.mu_theta.unwrap_or(1e-3),
            ..Default::default()
        })?;
        Ok((model, clf))
    }
}

/// The planar multirotor with its LQR CLF ([`FamilySettings::MULTIROTOR`]).
pub fn multirotor_model()
-> Result<(PlanarMultirotor, QuadraticClf<6>, CareSolution<6, 2>), SimError> {
    let (q, r) = FamilySettings::MULTIROTOR.lqr_weights();
    let model = PlanarMultirotor::new(Default::default())?;
    let (clf, care) = QuadraticClf::from_lqr(
        &model,
        &(SMatrix::<f64, 6, 6>::identity() * q),
        &(SMatrix::<f64, 2, 2>::identity() * r),
        &CareSettings::default(),
    )?;
    Ok((model, clf, care))
}

/// The cart-pole with its LQR CLF ([`FamilySettings::CARTPOLE`]).
pub fn cartpole_model() -> Result<(CartPole, QuadraticClf<4>, CareSolution<4, 1>), SimError> {
    let (q, r) = FamilySettings::CARTPOLE.lqr_weights();
    let model = CartPole::new(Default::default())?;
    let (clf, care) = QuadraticClf::from_lqr(
        &model,
        &(SMatrix::<f64, 4, 4>::identity() * q),
        &(SMatrix::<f64, 1, 1>::identity() * r),
        &CareSettings::default(),
    )?;
    Ok((model, clf, care))
}

/// The cart-pole's track `[-3, 3]`: walls are the half-lines `p < -3`, `p > 3`.
pub fn cartpole_track() -> Result<World, SimError> {
    Ok(World::builder([-3.0, -1.0], [3.0, 1.0])
        .boundary(Boundary::WallsX)
        .build()?)
}

/// The rover (simulation parameters) with the CLF (26)
/// ([`FamilySettings::ROVER`]).
pub fn rover_model() -> Result<(Rover, RoverClf), SimError> {
    FamilySettings::ROVER.rover_clf()
}

/// The rover (hardware parameters) with the CLF (26)
/// ([`FamilySettings::ROVER_HW`]).
pub fn rover_hw_model() -> Result<(Rover, RoverClf), SimError> {
    FamilySettings::ROVER_HW.rover_clf()
}
