//! The control Lyapunov function trait.

use lbcbf_dynamics::{Embedding, Real};
use nalgebra::{Matrix2, SVector, Vector2};

use crate::position_bound::PositionBound;

/// A control Lyapunov function `V` on `D = {V <= b}` (paper Assumption 2),
/// centred at the equilibrium `x = 0`, together with the facts the safety
/// filter needs about it.
///
/// # The translation structure
///
/// Every CLF here satisfies, for all `q in R^{n_q}`,
///
/// ```text
/// V(x - E q) = V(x) - q . z(x) + 1/2 q^T P q
/// ```
///
/// with the *lifted point* `z(x)` ([`Clf::lifted_point`]) and the constant
/// `P` ([`Clf::translation_form`]). So `h_q(x) = W(q) - V(x - E q)` (15) is
/// `c_q + q . z(x) - V(x)` with `c_q = W(q) - 1/2 q^T P q`: the argmax over
/// `q` is a linear maximisation over the points `(q, c_q)`.
///
/// - quadratic `V = 1/2 x^T S x`: `z = E^T S x`, `P = E^T S E`;
/// - the rover's (26): `z` is the braking point
///   `p + (v |v| / (2 a_m)) (cos theta, sin theta)`, `P = I`.
pub trait Clf<const N: usize> {
    /// `V(x)`, for any scalar (values, duals, intervals).
    fn value<T: Real>(&self, x: &SVector<T, N>) -> T;

    /// `dV/dx (x)`, for any scalar.
    fn gradient<T: Real>(&self, x: &SVector<T, N>) -> SVector<T, N>;

    /// `(V(x), dV/dx (x))` together (quadratic forms share the product
    /// `S x`: `V = 1/2 x . (S x)`).
    #[inline]
    fn value_and_gradient<T: Real>(&self, x: &SVector<T, N>) -> (T, SVector<T, N>) {
        (self.value(x), self.gradient(x))
    }

    /// The embedding `E` of the model this CLF belongs to.
    fn embedding(&self) -> &Embedding;

    /// The position bound `Vmin(dp) >= phi(|T dp|)` (the crate docs, *The position bound*).
    fn position_bound(&self) -> &PositionBound;

    /// The lifted point `z(x)` of the translation structure.
    fn lifted_point(&self, x: &SVector<f64, N>) -> Vector2<f64>;

    /// `(z(x), V(x))` together (the rover shares `sin`/`cos` of its heading):
    /// with them `V(x - E q) = V(x) - q . z + 1/2 q^T P q` for every `q`.
    #[inline]
    fn lifted_point_and_value(&self, x: &SVector<f64, N>) -> (Vector2<f64>, f64) {
        (self.lifted_point(x), self.value(x))
    }

    /// The constant `P` of the translation structure (for `n_q = 1` only the
    /// `(0, 0)` entry is non-zero).
    fn translation_form(&self) -> Matrix2<f64>;

    /// `V(x - E q)`, the CLF centred at the grid point `q`.
    #[inline]
    fn value_at(&self, x: &SVector<f64, N>, q: &Vector2<f64>) -> f64 {
        self.value(&self.embedding().translate(x, q))
    }
}
