//! The exact predicates the hulls are built with: floating-point filters
//! that decide most cases, Shewchuk's adaptive `orient3d` (`robust`) when
//! they cannot.

use robust::{Coord3D, orient3d};

/// A point as `robust`'s coordinate type.
#[inline]
pub(super) fn c3(p: &[f64; 3]) -> Coord3D<f64> {
    Coord3D {
        x: p[0],
        y: p[1],
        z: p[2],
    }
}

/// `true` when `r` lies strictly above the plane of the lifted triangle
/// `(a, b, p)` (counter-clockwise in the plane): the edge `ab` shared with
/// the triangle `(b, a, r)` is reflex. Exact.
#[inline]
pub(super) fn above(a: &[f64; 3], b: &[f64; 3], p: &[f64; 3], r: &[f64; 3]) -> bool {
    let (adx, ady, adz) = (a[0] - r[0], a[1] - r[1], a[2] - r[2]);
    let (bdx, bdy, bdz) = (b[0] - r[0], b[1] - r[1], b[2] - r[2]);
    let (pdx, pdy, pdz) = (p[0] - r[0], p[1] - r[1], p[2] - r[2]);
    let (bp, pb) = (bdx * pdy, pdx * bdy);
    let (pa, ap) = (pdx * ady, adx * pdy);
    let (ab, ba) = (adx * bdy, bdx * ady);
    // orient3d(a, b, p, r) > 0 when r is below
    let det = adz * (bp - pb) + bdz * (pa - ap) + pdz * (ab - ba);
    let perm = adz.abs() * (bp.abs() + pb.abs())
        + bdz.abs() * (pa.abs() + ap.abs())
        + pdz.abs() * (ab.abs() + ba.abs());
    // Shewchuk's orient3d error bound A, doubled
    let bound = 2.0 * (7.0 + 56.0 * f64::EPSILON) * f64::EPSILON * perm;
    if det > bound {
        false
    } else if det < -bound {
        true
    } else {
        orient3d(c3(a), c3(b), c3(p), c3(r)) < 0.0
    }
}

/// The sign of `(l_p + l_r) - (l_a + l_b)` when the floating-point value
/// decides it: `Some(true)` reflex, `Some(false)` not, `None` too close.
#[inline]
pub(super) fn parallelogram_reflex(la: f64, lb: f64, lp: f64, lr: f64) -> Option<bool> {
    let s = (lp + lr) - (la + lb);
    // two roundings per pair and one for the difference
    let bound = 4.0 * f64::EPSILON * (la.abs() + lb.abs() + lp.abs() + lr.abs());
    if s > bound {
        Some(true)
    } else if s < -bound {
        Some(false)
    } else {
        None
    }
}

/// Twice the signed area of `(a, b, c)` in the grid plane (exact: integer
/// coordinates).
#[inline]
pub(super) fn orient2(a: &[f64; 3], b: &[f64; 3], c: &[f64; 3]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}
