//! The scalar abstraction the models are written over.

use core::fmt::Debug;
use core::ops::{Add, Div, Mul, Neg, Sub};

/// A real-like scalar: `f64`, a forward-mode dual number, or (in
/// `lbcbf-lyapunov`) a rigorous interval.
///
/// Models write `f(x)` and `g(x)` once, generic over `T: Real`, and get
/// plain evaluation (`f64`), exact Jacobians ([`num_dual::Dual64`]) and
/// rigorous enclosures (intervals) from the same code. The trait is
/// deliberately small and open: implement it for your own scalar to add a
/// new evaluation mode.
///
/// Only the operations that the models and CLFs of this workspace need are
/// required. Constants enter through [`Real::from_f64`].
pub trait Real:
    nalgebra::Scalar
    + Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Debug
{
    /// The constant `v` as a scalar of this type.
    fn from_f64(v: f64) -> Self;
    /// `sin(self)`.
    fn sin(self) -> Self;
    /// `cos(self)`.
    fn cos(self) -> Self;
    /// `sqrt(self)` (the argument is expected to be `>= 0`).
    fn sqrt(self) -> Self;
    /// `|self|`.
    fn abs(self) -> Self;
    /// `self^2`; implementations may give a tighter result than `self * self`
    /// (intervals: the square of `[-1, 1]` is `[0, 1]`, not `[-1, 1]`).
    fn sqr(self) -> Self {
        self * self
    }
    /// The real (point) part: the value itself for `f64`, the real part of a
    /// dual number, the midpoint of an interval.
    fn re(self) -> f64;
    /// The derivative of `|self|`: `-1` or `1` (`1` at `0`); interval
    /// types return the Clarke set `[-1, 1]` when they contain `0`, so
    /// derivative enclosures of `|x|` stay rigorous.
    #[inline]
    fn sign(self) -> Self {
        Self::from_f64(if self.re() < 0.0 { -1.0 } else { 1.0 })
    }
    /// `k self` for a constant `k`; implementations may skip the work of a
    /// general product (dual numbers scale each component).
    #[inline]
    fn scale(self, k: f64) -> Self {
        self * Self::from_f64(k)
    }
}

impl Real for f64 {
    #[inline]
    fn from_f64(v: f64) -> Self {
        v
    }
    #[inline]
    fn sin(self) -> Self {
        f64::sin(self)
    }
    #[inline]
    fn cos(self) -> Self {
        f64::cos(self)
    }
    #[inline]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline]
    fn re(self) -> f64 {
        self
    }
}

impl Real for num_dual::Dual64 {
    #[inline]
    fn from_f64(v: f64) -> Self {
        num_dual::Dual64::new(v, 0.0)
    }
    #[inline]
    fn sin(self) -> Self {
        num_dual::DualNum::sin(&self)
    }
    #[inline]
    fn cos(self) -> Self {
        num_dual::DualNum::cos(&self)
    }
    #[inline]
    fn sqrt(self) -> Self {
        num_dual::DualNum::sqrt(&self)
    }
    #[inline]
    fn abs(self) -> Self {
        // d|v|/dv = sign(v) (taken as +1 at 0, where |.| has no derivative).
        if self.re < 0.0 { -self } else { self }
    }
    #[inline]
    fn re(self) -> f64 {
        self.re
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::Dual64;

    #[test]
    fn dual_derivatives_of_elementary_functions() {
        let x = Dual64::new(0.7, 1.0);
        assert!((Real::sin(x).eps - 0.7f64.cos()).abs() < 1e-15);
        assert!((Real::cos(x).eps + 0.7f64.sin()).abs() < 1e-15);
        assert!((Real::sqrt(x).eps - 0.5 / 0.7f64.sqrt()).abs() < 1e-15);
        assert!((Real::abs(-x).eps - 1.0).abs() < 1e-15);
        assert!((Real::sqr(x).eps - 1.4).abs() < 1e-15);
        assert_eq!(<Dual64 as Real>::from_f64(3.0).eps, 0.0);
    }
}
