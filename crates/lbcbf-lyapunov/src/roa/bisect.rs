//! The largest certifiable level by bisection.

use lbcbf_dynamics::ControlAffine;

use super::settings::{Certificate, RoaSettings};
use super::shell::certify_quadratic;
use crate::care::CareSolution;
use crate::error::LyapunovError;
use crate::quadratic::QuadraticClf;

/// The largest certifiable `b` by bisection between `lo` (certified or
/// trivially small) and `hi` (falsified, or an upper guess), to relative
/// precision `rel_tol`. Returns the last certificate obtained at the lower end.
pub fn largest_certified_b<S, const N: usize, const M: usize>(
    model: &S,
    clf: &QuadraticClf<N>,
    care: &CareSolution<N, M>,
    mut lo: f64,
    mut hi: f64,
    rel_tol: f64,
    settings: &RoaSettings,
) -> Result<Option<Certificate>, LyapunovError>
where
    S: ControlAffine<N, M> + Sync,
{
    let mut best = match certify_quadratic(model, clf, care, lo, settings)? {
        c @ Certificate::Certified { .. } => Some(c),
        _ => None,
    };
    if best.is_none() {
        return Ok(None);
    }
    while hi - lo > rel_tol * hi {
        let mid = 0.5 * (lo + hi);
        match certify_quadratic(model, clf, care, mid, settings)? {
            c @ Certificate::Certified { .. } => {
                lo = mid;
                best = Some(c);
            }
            _ => hi = mid,
        }
    }
    Ok(best)
}
