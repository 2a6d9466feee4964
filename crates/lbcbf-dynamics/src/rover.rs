//! The ground rover (unicycle with acceleration input) of the paper's (25).

use nalgebra::{SMatrix, SVector, Vector2, Vector4};

use crate::embedding::Embedding;
use crate::error::DynamicsError;
use crate::input_set::InputPolytope;
use crate::model::{ControlAffine, matrix_from_rows};
use crate::real::Real;
use lbcbf_validate::positive;

/// Parameters of the ground rover (paper Table I).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoverParams {
    /// Maximum acceleration `a_m` \[m/s^2\]: `a in [-a_m, a_m]`.
    pub a_m: f64,
    /// Maximum turn rate `omega_m` \[rad/s\]: `omega in [-omega_m, omega_m]`.
    pub omega_m: f64,
}

impl RoverParams {
    /// The simulation values (paper V-C): `a_m = 1`, `omega_m = 1`.
    pub const SIMULATION: Self = Self {
        a_m: 1.0,
        omega_m: 1.0,
    };
    /// The hardware values (paper V-D, TurtleBot 3): `a_m = 0.18`, `omega_m = 1.4`.
    pub const HARDWARE: Self = Self {
        a_m: 0.18,
        omega_m: 1.4,
    };
    /// A Clearpath Jackal as the BARN benchmark drives it (2 m/s top
    /// speed): `a_m = 2`, `omega_m = 2`.
    pub const JACKAL: Self = Self {
        a_m: 2.0,
        omega_m: 2.0,
    };
}

impl Default for RoverParams {
    /// [`RoverParams::SIMULATION`].
    fn default() -> Self {
        Self::SIMULATION
    }
}

/// The ground rover (paper (25), Fig. 3c): state `x = [px, py, v, theta]`,
/// input `u = [a, omega] in [-a_m, a_m] x [-omega_m, omega_m]`:
///
/// ```text
/// pxdot = v cos(theta)    vdot = a
/// pydot = v sin(theta)    thetadot = omega
/// ```
///
/// Positions are `(px, py)`: `E` selects coordinates 0 and 1.
#[derive(Debug, Clone, PartialEq)]
pub struct Rover {
    params: RoverParams,
    input_set: InputPolytope<2>,
    embedding: Embedding,
}

impl Rover {
    /// Validates the parameters (both bounds positive and finite).
    pub fn new(params: RoverParams) -> Result<Self, DynamicsError> {
        positive("a_m", params.a_m)?;
        positive("omega_m", params.omega_m)?;
        let hi = Vector2::new(params.a_m, params.omega_m);
        Ok(Self {
            params,
            input_set: InputPolytope::new_box(-hi, hi)?,
            embedding: Embedding::new(4, &[0, 1])?,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &RoverParams {
        &self.params
    }
}

impl ControlAffine<4, 2> for Rover {
    fn name(&self) -> &'static str {
        "rover"
    }

    #[inline]
    fn drift<T: Real>(&self, x: &SVector<T, 4>) -> SVector<T, 4> {
        let zero = T::from_f64(0.0);
        Vector4::new(x[2] * x[3].cos(), x[2] * x[3].sin(), zero, zero)
    }

    #[inline]
    fn input_matrix<T: Real>(&self, _x: &SVector<T, 4>) -> SMatrix<T, 4, 2> {
        let (zero, one) = (T::from_f64(0.0), T::from_f64(1.0));
        matrix_from_rows([[zero, zero], [zero, zero], [one, zero], [zero, one]])
    }

    fn input_set(&self) -> &InputPolytope<2> {
        &self.input_set
    }

    fn equilibrium_input(&self) -> SVector<f64, 2> {
        Vector2::zeros()
    }

    fn embedding(&self) -> &Embedding {
        &self.embedding
    }

    /// Full braking without turning: `a = -sign(v) min(a_m, |v| / period)`
    /// (the whole `a_m` when `period = 0`), `omega = 0`. Along it the
    /// braking point `p + (v|v| / (2 a_m)) e_theta` and the heading stay
    /// fixed while `|v|` falls (at `|a| = a_m`, exactly).
    fn braking_input(&self, x: &SVector<f64, 4>, period: f64) -> Option<SVector<f64, 2>> {
        let v = x[2];
        if !v.is_finite() {
            return None;
        }
        let a = if period > 0.0 {
            self.params.a_m.min(v.abs() / period)
        } else {
            self.params.a_m
        };
        Some(Vector2::new(
            if v > 0.0 {
                -a
            } else if v < 0.0 {
                a
            } else {
                0.0
            },
            0.0,
        ))
    }
}
