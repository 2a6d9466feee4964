//! The control-affine model trait (paper (1)).

use nalgebra::{SMatrix, SVector};

use crate::embedding::Embedding;
use crate::error::DynamicsError;
use crate::input_set::InputPolytope;
use crate::real::Real;
use lbcbf_validate::finite_entries;

/// A control-affine system `xdot = f(x) + g(x) u` (paper (1)) with
/// state dimension `N`, input dimension `M`, input set `U` (paper (3)) and
/// translational symmetry `f(x) = f(x - E q)`, `g(x) = g(x - E q)` (paper (5)).
///
/// `f` and `g` are written **once**, generic over the scalar [`Real`], so the
/// same code gives values (`f64`), exact Jacobians (dual numbers, see
/// [`crate::linearize`]) and interval enclosures.
///
/// The equilibrium is the state `x = 0` with input
/// [`ControlAffine::equilibrium_input`]: `f(0) + g(0) u_eq = 0`.
pub trait ControlAffine<const N: usize, const M: usize> {
    /// A short name (`"multirotor"`, `"cartpole"`, `"rover"`).
    fn name(&self) -> &'static str;

    /// The drift `f(x)`.
    fn drift<T: Real>(&self, x: &SVector<T, N>) -> SVector<T, N>;

    /// The input matrix `g(x)`.
    fn input_matrix<T: Real>(&self, x: &SVector<T, N>) -> SMatrix<T, N, M>;

    /// The input set `U`.
    fn input_set(&self) -> &InputPolytope<M>;

    /// The equilibrium input `u_eq` with `f(0) + g(0) u_eq = 0`.
    fn equilibrium_input(&self) -> SVector<f64, M>;

    /// The embedding `E` (which coordinates are positions).
    fn embedding(&self) -> &Embedding;

    /// An input in `U` that brings the system to rest from `x` as fast as
    /// `U` allows, without overshooting rest within a hold of `period`
    /// seconds (`0`: no hold), if the model has one: a wheeled base brakes.
    /// `None` (the default) for a model that cannot stop where it is (a
    /// multirotor must keep its thrust, a cart-pole its pole). The filter's
    /// braking fallback applies it (`lbcbf_filter::Fallback::Brake`).
    fn braking_input(&self, _x: &SVector<f64, N>, _period: f64) -> Option<SVector<f64, M>> {
        None
    }

    /// `xdot = f(x) + g(x) u`.
    #[inline]
    fn dynamics<T: Real>(&self, x: &SVector<T, N>, u: &SVector<T, M>) -> SVector<T, N> {
        let mut xdot = self.drift(x);
        let g = self.input_matrix(x);
        for i in 0..N {
            for j in 0..M {
                xdot[i] = xdot[i] + g[(i, j)] * u[j];
            }
        }
        xdot
    }
}

/// Checks that a state has only finite entries.
pub fn validate_state<const N: usize>(x: &SVector<f64, N>) -> Result<(), DynamicsError> {
    Ok(finite_entries("state", x.as_slice())?)
}

/// Builds an `N x M` matrix from row-major entries, for any scalar.
#[inline]
pub fn matrix_from_rows<T: Real, const N: usize, const M: usize>(
    rows: [[T; M]; N],
) -> SMatrix<T, N, M> {
    SMatrix::from_fn(|i, j| rows[i][j])
}
