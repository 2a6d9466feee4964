//! Forward-mode dual numbers over any [`Real`] scalar: with intervals they
//! give rigorous enclosures of gradients (and, nested, of Hessians) over a
//! box.

use core::ops::{Add, Div, Mul, Neg, Sub};

use lbcbf_dynamics::Real;

/// `v + sum_k d_k eps_k` with `eps_k eps_l = 0`: the value and the `N`
/// partial derivatives, over the scalar `T`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dual<T: Real, const N: usize> {
    /// The value.
    pub v: T,
    /// The partial derivatives.
    pub d: [T; N],
}

impl<T: Real, const N: usize> Dual<T, N> {
    /// The `k`-th coordinate variable with value `v` (`d = e_k`).
    pub fn variable(v: T, k: usize) -> Self {
        let mut d = [T::from_f64(0.0); N];
        if k < N {
            d[k] = T::from_f64(1.0);
        }
        Self { v, d }
    }

    /// A constant.
    pub fn constant(v: T) -> Self {
        Self {
            v,
            d: [T::from_f64(0.0); N],
        }
    }

    #[inline]
    fn chain(self, v: T, dv: T) -> Self {
        let mut d = self.d;
        for x in d.iter_mut() {
            *x = *x * dv;
        }
        Self { v, d }
    }
}

impl<T: Real, const N: usize> Add for Dual<T, N> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        let mut d = self.d;
        for (x, y) in d.iter_mut().zip(o.d) {
            *x = *x + y;
        }
        Self { v: self.v + o.v, d }
    }
}

impl<T: Real, const N: usize> Sub for Dual<T, N> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        let mut d = self.d;
        for (x, y) in d.iter_mut().zip(o.d) {
            *x = *x - y;
        }
        Self { v: self.v - o.v, d }
    }
}

impl<T: Real, const N: usize> Mul for Dual<T, N> {
    type Output = Self;
    fn mul(self, o: Self) -> Self {
        let mut d = self.d;
        for (x, y) in d.iter_mut().zip(o.d) {
            *x = *x * o.v + self.v * y;
        }
        Self { v: self.v * o.v, d }
    }
}

impl<T: Real, const N: usize> Div for Dual<T, N> {
    type Output = Self;
    fn div(self, o: Self) -> Self {
        let q = self.v / o.v;
        let mut d = self.d;
        for (x, y) in d.iter_mut().zip(o.d) {
            *x = (*x - q * y) / o.v;
        }
        Self { v: q, d }
    }
}

impl<T: Real, const N: usize> Neg for Dual<T, N> {
    type Output = Self;
    fn neg(self) -> Self {
        let mut d = self.d;
        for x in d.iter_mut() {
            *x = -*x;
        }
        Self { v: -self.v, d }
    }
}

impl<T: Real, const N: usize> Real for Dual<T, N> {
    fn from_f64(v: f64) -> Self {
        Self::constant(T::from_f64(v))
    }
    fn sin(self) -> Self {
        self.chain(self.v.sin(), self.v.cos())
    }
    fn cos(self) -> Self {
        self.chain(self.v.cos(), -self.v.sin())
    }
    fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        self.chain(s, T::from_f64(0.5) / s)
    }
    /// `|v|` with derivative `sign(v)`: valid only where `v` keeps its sign
    /// (the callers certify smooth functions).
    fn abs(self) -> Self {
        // d|v| = sign(v) dv, with the Clarke set [-1, 1] for intervals at 0
        let s = self.v.sign();
        Self {
            v: self.v.abs(),
            d: self.d.map(|x| x * s),
        }
    }
    #[inline]
    fn sign(self) -> Self {
        Self::constant(self.v.sign())
    }
    fn sqr(self) -> Self {
        self.chain(self.v.sqr(), T::from_f64(2.0) * self.v)
    }
    fn re(self) -> f64 {
        self.v.re()
    }
    #[inline]
    fn scale(self, k: f64) -> Self {
        Self {
            v: self.v.scale(k),
            d: self.d.map(|x| x.scale(k)),
        }
    }
}
