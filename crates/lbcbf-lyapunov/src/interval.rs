//! Rigorous interval arithmetic with outward rounding, portable (no FPU
//! rounding modes, no system libraries): every result is widened by one ulp
//! on each side (`f64::next_down` / `next_up`), which encloses the exact
//! result of round-to-nearest operations. Results that are exact are not
//! widened where that is free to tell: products with a zero factor, and sums
//! below the smallest normal number (exact under gradual underflow). Widening
//! those would turn exact zeros into subnormals, which are ~100x slower per
//! operation on x86 (a microcode assist) and spread through every later
//! operation.

use core::ops::{Add, Div, Mul, Neg, Sub};

use lbcbf_dynamics::Real;

/// A closed interval `[lo, hi]` of reals (`lo <= hi`), implementing [`Real`]
/// so that models and CLFs evaluate on boxes from the same code.
///
/// Elementary functions: `+ - * /` widened by one ulp; `sqrt`, `abs`, `sqr`
/// tight; `sin`, `cos` from the endpoint values widened by `1e-15` (the
/// platform `libm` is accurate to well below that for `|x| < 1e6`) with the
/// extrema inside the interval included exactly.
///
/// ```
/// use lbcbf_lyapunov::Interval;
/// use lbcbf_dynamics::Real;
/// let x = Interval::new(-1.0, 2.0);
/// assert!((x * x).lo() <= 0.0 && x.sqr().lo() == 0.0);
/// assert!(Real::sin(Interval::new(1.0, 2.0)).hi() == 1.0); // contains pi/2
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    lo: f64,
    hi: f64,
}

const TRIG_SLACK: f64 = 1e-15;

#[inline]
fn down(x: f64) -> f64 {
    x.next_down()
}

#[inline]
fn up(x: f64) -> f64 {
    x.next_up()
}

/// A rounded sum or difference `x`, one ulp down unless it is exact: with
/// gradual underflow a sum whose rounded value is below the smallest normal
/// number (zero included) is exact. Widening an exact `0` would make it a
/// subnormal, and subnormal operands cost a microcode assist on every
/// operation (about 10x on the certificate's interval arithmetic).
#[inline]
fn down_sum(x: f64) -> f64 {
    if x.abs() < f64::MIN_POSITIVE {
        x
    } else {
        x.next_down()
    }
}

/// [`down_sum`] upwards.
#[inline]
fn up_sum(x: f64) -> f64 {
    if x.abs() < f64::MIN_POSITIVE {
        x
    } else {
        x.next_up()
    }
}

/// A rounded product `x = a b` one ulp down, unless a factor is zero (an
/// exact zero, kept so that no subnormal appears).
#[inline]
fn down_product(x: f64, a: f64, b: f64) -> f64 {
    if a == 0.0 || b == 0.0 {
        x
    } else {
        x.next_down()
    }
}

/// [`down_product`] upwards.
#[inline]
fn up_product(x: f64, a: f64, b: f64) -> f64 {
    if a == 0.0 || b == 0.0 { x } else { x.next_up() }
}

impl Interval {
    /// `[lo, hi]` (swapped if given in the wrong order).
    pub fn new(lo: f64, hi: f64) -> Self {
        if lo <= hi {
            Self { lo, hi }
        } else {
            Self { lo: hi, hi: lo }
        }
    }

    /// The degenerate interval `[v, v]`.
    pub fn point(v: f64) -> Self {
        Self { lo: v, hi: v }
    }

    /// `[-inf, inf]`.
    pub fn entire() -> Self {
        Self {
            lo: f64::NEG_INFINITY,
            hi: f64::INFINITY,
        }
    }

    /// The lower bound.
    pub fn lo(&self) -> f64 {
        self.lo
    }

    /// The upper bound.
    pub fn hi(&self) -> f64 {
        self.hi
    }

    /// `hi - lo`.
    pub fn width(&self) -> f64 {
        self.hi - self.lo
    }

    /// The midpoint.
    pub fn mid(&self) -> f64 {
        0.5 * (self.lo + self.hi)
    }

    /// `lo <= v <= hi`.
    pub fn contains(&self, v: f64) -> bool {
        self.lo <= v && v <= self.hi
    }

    /// The interval minimum `{min(a, b) : a in self, b in other}`.
    pub fn min(self, other: Self) -> Self {
        Self {
            lo: self.lo.min(other.lo),
            hi: self.hi.min(other.hi),
        }
    }

    /// The interval maximum.
    pub fn max(self, other: Self) -> Self {
        Self {
            lo: self.lo.max(other.lo),
            hi: self.hi.max(other.hi),
        }
    }

    /// `true` when `p + 2 k pi` lies in the interval for some integer `k`
    /// (conservative: borderline cases count as inside).
    fn contains_periodic(&self, p: f64) -> bool {
        let tau = std::f64::consts::TAU;
        let slack = 1e-12 * (1.0 + self.lo.abs().max(self.hi.abs()));
        let k = ((self.lo - slack - p) / tau).ceil();
        p + k * tau <= self.hi + slack
    }

    fn trig(self, f: fn(f64) -> f64, max_at: f64, min_at: f64) -> Self {
        if !(self.lo.is_finite() && self.hi.is_finite()) || self.width() >= std::f64::consts::TAU {
            return Self { lo: -1.0, hi: 1.0 };
        }
        let (a, b) = (f(self.lo), f(self.hi));
        let mut lo = a.min(b) - TRIG_SLACK;
        let mut hi = a.max(b) + TRIG_SLACK;
        if self.contains_periodic(max_at) {
            hi = 1.0;
        }
        if self.contains_periodic(min_at) {
            lo = -1.0;
        }
        Self {
            lo: lo.max(-1.0),
            hi: hi.min(1.0),
        }
    }
}

impl Add for Interval {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        Self {
            lo: down_sum(self.lo + o.lo),
            hi: up_sum(self.hi + o.hi),
        }
    }
}

impl Sub for Interval {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        Self {
            lo: down_sum(self.lo - o.hi),
            hi: up_sum(self.hi - o.lo),
        }
    }
}

impl Neg for Interval {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Self {
            lo: -self.hi,
            hi: -self.lo,
        }
    }
}

impl Mul for Interval {
    type Output = Self;
    #[inline]
    fn mul(self, o: Self) -> Self {
        // exact zeros stay exact (0 * [a, b] = 0)
        if (self.lo == 0.0 && self.hi == 0.0) || (o.lo == 0.0 && o.hi == 0.0) {
            return Self::point(0.0);
        }
        let f = [
            (self.lo, o.lo),
            (self.lo, o.hi),
            (self.hi, o.lo),
            (self.hi, o.hi),
        ];
        let p = f.map(|(a, b)| a * b);
        let lo = p.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = p.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        // a zero bound is exact unless some product underflowed to zero
        let exact_zero = |v: f64| {
            v == 0.0
                && f.iter()
                    .zip(&p)
                    .all(|(&(a, b), &q)| q != 0.0 || a == 0.0 || b == 0.0)
        };
        Self {
            lo: if exact_zero(lo) { 0.0 } else { down(lo) },
            hi: if exact_zero(hi) { 0.0 } else { up(hi) },
        }
    }
}

impl Div for Interval {
    type Output = Self;
    #[inline]
    fn div(self, o: Self) -> Self {
        if o.lo > 0.0 || o.hi < 0.0 {
            let recip = Self {
                lo: down(1.0 / o.hi),
                hi: up(1.0 / o.lo),
            };
            self * recip
        } else {
            Self::entire()
        }
    }
}

impl Real for Interval {
    #[inline]
    fn from_f64(v: f64) -> Self {
        Self::point(v)
    }
    fn sin(self) -> Self {
        self.trig(
            f64::sin,
            std::f64::consts::FRAC_PI_2,
            -std::f64::consts::FRAC_PI_2,
        )
    }
    fn cos(self) -> Self {
        self.trig(f64::cos, 0.0, std::f64::consts::PI)
    }
    fn sqrt(self) -> Self {
        let lo = self.lo.max(0.0);
        let hi = self.hi.max(0.0);
        Self {
            lo: down(lo.sqrt()).max(0.0),
            // sqrt(0) = 0 exactly
            hi: if hi == 0.0 { 0.0 } else { up(hi.sqrt()) },
        }
    }
    fn abs(self) -> Self {
        if self.lo >= 0.0 {
            self
        } else if self.hi <= 0.0 {
            -self
        } else {
            Self {
                lo: 0.0,
                hi: (-self.lo).max(self.hi),
            }
        }
    }
    fn sqr(self) -> Self {
        let a = self.abs();
        Self {
            lo: down(a.lo * a.lo).max(0.0),
            hi: up_product(a.hi * a.hi, a.hi, a.hi),
        }
    }
    fn re(self) -> f64 {
        self.mid()
    }
    #[inline]
    fn sign(self) -> Self {
        if self.lo > 0.0 {
            Self::point(1.0)
        } else if self.hi < 0.0 {
            Self::point(-1.0)
        } else {
            Self::new(-1.0, 1.0)
        }
    }
    #[inline]
    fn scale(self, k: f64) -> Self {
        // exact zeros stay exact; an exact scale of 1 is the identity
        if k == 0.0 || (self.lo == 0.0 && self.hi == 0.0) {
            return Self::point(0.0);
        }
        if k == 1.0 {
            return self;
        }
        let (a, b) = if k > 0.0 {
            (self.lo, self.hi)
        } else {
            (self.hi, self.lo)
        };
        Self {
            lo: down_product(a * k, a, k),
            hi: up_product(b * k, b, k),
        }
    }
}
