//! The position bound `Vmin(dp) >= phi(|T dp|)` used for the margin `W(q)`.

use nalgebra::{Matrix2, Vector2};

/// The increasing scalar function `phi` of a [`PositionBound`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Phi {
    /// `phi(s) = s^2 / 2` (quadratic CLFs: the Schur-complement bound).
    Quadratic,
    /// The Huber-like `phi(s) = s^2 / 2` for `s <= knee`, else
    /// `knee * s - knee^2 / 2` (the rover's `Vbar` of (27), `knee = mu_v a_m`).
    Huber {
        /// The threshold `mu_v a_m` where `phi` turns linear.
        knee: f64,
    },
}

impl Phi {
    /// `phi(s)` for `s >= 0`.
    #[inline]
    pub fn eval(&self, s: f64) -> f64 {
        match *self {
            Phi::Quadratic => 0.5 * s * s,
            Phi::Huber { knee } => {
                if s <= knee {
                    0.5 * s * s
                } else {
                    knee * s - 0.5 * knee * knee
                }
            }
        }
    }

    /// `phi'(s)` for `s >= 0` (nondecreasing: `phi` is convex).
    #[inline]
    pub fn slope(&self, s: f64) -> f64 {
        match *self {
            Phi::Quadratic => s,
            Phi::Huber { knee } => s.min(knee),
        }
    }

    /// `phi^{-1}(w)` for `w >= 0` (`+inf` maps to `+inf`): the metric distance
    /// beyond which an obstacle cannot lower `W(q)` below `w`.
    #[inline]
    pub fn inverse(&self, w: f64) -> f64 {
        if w <= 0.0 {
            return 0.0;
        }
        match *self {
            Phi::Quadratic => (2.0 * w).sqrt(),
            Phi::Huber { knee } => {
                if w <= 0.5 * knee * knee {
                    (2.0 * w).sqrt()
                } else {
                    (w + 0.5 * knee * knee) / knee
                }
            }
        }
    }
}

/// A lower bound of `Vmin(dp) = inf { V(x) : position(x) = dp }` of the form
/// `phi(|T dp|)` with `phi` increasing and `T` linear (the crate docs, *The position bound*).
///
/// Because `phi` is increasing, `inf_{p in O} phi(|T (p - q)|) = phi(dist_T(q, O))`:
/// the margin needs one metric distance per (cell, obstacle).
///
/// For a one-dimensional embedding (`n_q = 1`) only `T[(0, 0)]` matters; the
/// second axis is unused and `T[(1, 1)] = 1` keeps `T` invertible.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionBound {
    /// The linear map `T` of the metric `|T dp|` (upper triangular for
    /// quadratic CLFs: `T = chol(S~)^T`; identity for the rover).
    pub t: Matrix2<f64>,
    /// The increasing function `phi`.
    pub phi: Phi,
}

impl PositionBound {
    /// `phi(|T dp|)`.
    #[inline]
    pub fn eval(&self, dp: &Vector2<f64>) -> f64 {
        self.phi.eval((self.t * dp).norm())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_inverts() {
        for phi in [
            Phi::Quadratic,
            Phi::Huber { knee: 0.18 },
            Phi::Huber { knee: 1.0 },
        ] {
            for s in [0.0, 0.01, 0.1, 0.18, 0.5, 1.0, 3.0, 40.0] {
                let w = phi.eval(s);
                assert!(
                    (phi.inverse(w) - s).abs() <= 1e-12 * (1.0 + s),
                    "{phi:?} {s}"
                );
            }
            assert_eq!(phi.inverse(f64::INFINITY), f64::INFINITY);
        }
    }

    #[test]
    fn huber_is_continuous_and_increasing() {
        let phi = Phi::Huber { knee: 0.5 };
        let mut last = -1.0;
        for i in 0..1000 {
            let v = phi.eval(i as f64 * 0.002);
            assert!(v > last);
            last = v;
        }
        assert!((phi.eval(0.5 - 1e-12) - phi.eval(0.5 + 1e-12)).abs() < 1e-11);
    }
}
