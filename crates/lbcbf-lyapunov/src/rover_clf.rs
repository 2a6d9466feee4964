//! The rover's hand-crafted CLF (paper (26)) and its position bound (27).

use lbcbf_dynamics::{Embedding, Real};
use nalgebra::{Matrix2, SVector, Vector2, Vector4};

use crate::clf::Clf;
use crate::error::LyapunovError;
use crate::position_bound::{Phi, PositionBound};
use lbcbf_validate::positive;

/// Parameters of [`RoverClf`] (paper Table I).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoverClfParams {
    /// The rover's maximum acceleration `a_m` \[m/s^2\]. Default `1`.
    pub a_m: f64,
    /// The speed weight `mu_v`. Default `1`.
    pub mu_v: f64,
    /// The heading weight `mu_theta`. Default `1e-3`.
    pub mu_theta: f64,
    /// The target heading `psi` \[rad\] of the heading term
    /// `mu_theta (1 - cos(theta - psi))`. Default `0`. A family of CLFs
    /// over several targets bounds the heading inside each `C_q` (a
    /// footprint cover, `lbcbf_grid::Footprint`).
    pub heading: f64,
}

impl Default for RoverClfParams {
    fn default() -> Self {
        Self {
            a_m: 1.0,
            mu_v: 1.0,
            mu_theta: 1e-3,
            heading: 0.0,
        }
    }
}

/// The rover CLF (paper (26)), for `x = [px, py, v, theta]`:
///
/// ```text
/// V = 1/2 |p|^2 + (v|v| / (2 a_m)) (px cos theta + py sin theta) + v^4 / (8 a_m^2)
///     + 1/2 mu_v v^2 + mu_theta (1 - cos(theta - psi))
///   = 1/2 |z|^2 + 1/2 mu_v v^2 + mu_theta (1 - cos(theta - psi)),
/// z = p + (v|v| / (2 a_m)) e_theta        (the braking point)
/// ```
///
/// The paper's CLF has `psi = 0`. The rover is invariant under rotations
/// of the plane (position and heading together), and `|z|` is too, so
/// for any target heading `psi` this is the paper's CLF in a rotated
/// frame: a CLF with the same position bound.
///
/// # Position bound
///
/// With `sigma = v^2 / (2 a_m) = |v|v|/(2 a_m)|`, `|z| >= | |p| - sigma |` and
/// `1/2 mu_v v^2 = mu_v a_m sigma`, so
/// `V >= min_{sigma >= 0} 1/2 (|p| - sigma)^2 + mu_v a_m sigma = Vbar(|p|)`:
///
/// ```text
/// Vbar(s) = s^2 / 2                        if s <= mu_v a_m
///         = mu_v a_m s - (mu_v a_m)^2 / 2  otherwise
/// ```
///
/// This is a **lower** bound of `V` (the paper's (27) calls it an upper
/// bound and writes `mu_v^2` because its `a_m = 1`; only a lower bound makes
/// `W(q)` safe). It is attained up to `mu_theta (1 - cos theta*)` by the
/// state that points the braking point back towards the origin.
#[derive(Debug, Clone, PartialEq)]
pub struct RoverClf {
    params: RoverClfParams,
    embedding: Embedding,
    bound: PositionBound,
}

impl RoverClf {
    /// Validates the parameters (all positive and finite).
    pub fn new(params: RoverClfParams) -> Result<Self, LyapunovError> {
        positive("a_m", params.a_m)?;
        positive("mu_v", params.mu_v)?;
        positive("mu_theta", params.mu_theta)?;
        lbcbf_validate::finite("heading", params.heading)?;
        Ok(Self {
            params,
            embedding: Embedding::new(4, &[0, 1])?,
            bound: PositionBound {
                t: Matrix2::identity(),
                phi: Phi::Huber {
                    knee: params.mu_v * params.a_m,
                },
            },
        })
    }

    /// The parameters.
    pub fn params(&self) -> &RoverClfParams {
        &self.params
    }

    /// `Vbar(|p|)`, the position lower bound.
    pub fn v_bar(&self, p: &Vector2<f64>) -> f64 {
        self.bound.phi.eval(p.norm())
    }

    /// The braking distance `v|v| / (2 a_m)`, generic.
    #[inline]
    fn braking<T: Real>(&self, v: T) -> T {
        v * v.abs() / T::from_f64(2.0 * self.params.a_m)
    }
}

impl Clf<4> for RoverClf {
    #[inline]
    fn value<T: Real>(&self, x: &SVector<T, 4>) -> T {
        let (c, s) = (x[3].cos(), x[3].sin());
        let b = self.braking(x[2]);
        let zx = x[0] + b * c;
        let zy = x[1] + b * s;
        let half = T::from_f64(0.5);
        let off = (x[3] - T::from_f64(self.params.heading)).cos();
        half * (zx.sqr() + zy.sqr())
            + half * T::from_f64(self.params.mu_v) * x[2].sqr()
            + T::from_f64(self.params.mu_theta) * (T::from_f64(1.0) - off)
    }

    #[inline]
    fn gradient<T: Real>(&self, x: &SVector<T, 4>) -> SVector<T, 4> {
        let (c, s) = (x[3].cos(), x[3].sin());
        let b = self.braking(x[2]);
        let zx = x[0] + b * c;
        let zy = x[1] + b * s;
        let db_dv = x[2].abs() / T::from_f64(self.params.a_m);
        Vector4::new(
            zx,
            zy,
            (zx * c + zy * s) * db_dv + T::from_f64(self.params.mu_v) * x[2],
            b * (zy * c - zx * s)
                + T::from_f64(self.params.mu_theta)
                    * (x[3] - T::from_f64(self.params.heading)).sin(),
        )
    }

    fn embedding(&self) -> &Embedding {
        &self.embedding
    }

    fn position_bound(&self) -> &PositionBound {
        &self.bound
    }

    #[inline]
    fn lifted_point(&self, x: &SVector<f64, 4>) -> Vector2<f64> {
        let b = self.braking(x[2]);
        Vector2::new(x[0] + b * x[3].cos(), x[1] + b * x[3].sin())
    }

    fn translation_form(&self) -> Matrix2<f64> {
        Matrix2::identity()
    }

    #[inline]
    fn lifted_point_and_value(&self, x: &SVector<f64, 4>) -> (Vector2<f64>, f64) {
        let (s, c) = x[3].sin_cos();
        let b = self.braking(x[2]);
        let z = Vector2::new(x[0] + b * c, x[1] + b * s);
        let v = 0.5 * z.norm_squared()
            + 0.5 * self.params.mu_v * x[2] * x[2]
            + self.params.mu_theta * (1.0 - (x[3] - self.params.heading).cos());
        (z, v)
    }
}
