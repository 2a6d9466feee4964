//! Interval bounds shared by the core and the shell.

use lbcbf_dynamics::{ControlAffine, Real};
use nalgebra::{SMatrix, SVector};

use crate::interval::Interval;

/// The centre `m` and radius `r` of a box input set (zeros otherwise).
pub(crate) fn box_of<S: ControlAffine<N, M>, const N: usize, const M: usize>(
    model: &S,
) -> (SVector<f64, M>, SVector<f64, M>) {
    match model.input_set().bounds() {
        Some((lo, hi)) => ((lo + hi) * 0.5, (hi - lo) * 0.5),
        None => (SVector::zeros(), SVector::zeros()),
    }
}

/// Upper bound of `sup_{c in C} (c m - |c| r)` (concave in `c`).
pub(crate) fn sup_phi(c: Interval, m: f64, r: f64) -> f64 {
    let phi = |v: f64| {
        let p =
            Interval::point(v) * Interval::point(m) - Interval::point(v.abs()) * Interval::point(r);
        p.hi()
    };
    let mut s = phi(c.lo()).max(phi(c.hi()));
    if c.contains(0.0) {
        s = s.max(0.0);
    }
    s
}

pub(crate) fn intersect(a: Interval, b: Interval) -> Interval {
    let (lo, hi) = (a.lo().max(b.lo()), a.hi().min(b.hi()));
    if lo <= hi { Interval::new(lo, hi) } else { a }
}

/// `A y` for a constant matrix and a vector of any scalar.
#[inline]
pub(crate) fn apply<T: Real, const N: usize>(
    a: &SMatrix<f64, N, N>,
    y: &SVector<T, N>,
) -> SVector<T, N> {
    SVector::from_fn(|i, _| {
        let mut s = T::from_f64(0.0);
        for j in 0..N {
            if a[(i, j)] != 0.0 {
                s = s + y[j].scale(a[(i, j)]);
            }
        }
        s
    })
}

/// The distance from `0` to the interval `[lo, hi]`.
#[inline]
pub(crate) fn gap(lo: f64, hi: f64) -> f64 {
    if lo > 0.0 {
        lo
    } else if hi < 0.0 {
        -hi
    } else {
        0.0
    }
}

/// `min |y|^2` over the box `[lo, hi]` (the squared distance to the origin).
#[inline]
pub(crate) fn ball_distance2<const N: usize>(lo: &[f64; N], hi: &[f64; N]) -> f64 {
    (0..N).map(|i| gap(lo[i], hi[i]).powi(2)).sum()
}
