//! The one shared comparison rule for numerical tolerances.

/// `|a - b| <= max(abs, rel * max(|a|, |b|))`: the comparison used by every
/// test and numerical check in the workspace. `NaN` is never close.
///
/// ```
/// use lbcbf_dynamics::close;
/// assert!(close(1.0, 1.0 + 1e-13, 1e-12, 0.0));
/// assert!(close(1e6, 1e6 + 1e-4, 0.0, 1e-9));
/// assert!(!close(f64::NAN, f64::NAN, 1.0, 1.0));
/// ```
#[inline]
pub fn close(a: f64, b: f64, abs: f64, rel: f64) -> bool {
    (a - b).abs() <= abs.max(rel * a.abs().max(b.abs()))
}
