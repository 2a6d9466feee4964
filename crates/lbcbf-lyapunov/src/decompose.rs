//! Matrix decompositions with a bounded iteration count. nalgebra's
//! default ones (`symmetric_eigenvalues`, `complex_eigenvalues`, `svd`)
//! iterate without limit and never return on a matrix with a non-finite
//! entry or an extreme scale; these return `None` there instead.

use nalgebra::{Complex, DMatrix, SVD, Schur, SymmetricEigen};

/// Iterations allowed to one decomposition: far beyond what the small,
/// well-scaled matrices of this crate need (tens), small enough to return
/// at once on the ones that never converge.
pub const MAX_ITERATIONS: usize = 10_000;

/// The smallest and the largest eigenvalue of the symmetric part of `m`,
/// or `None` for a non-finite entry or no convergence.
pub fn symmetric_extremes(m: &DMatrix<f64>) -> Option<(f64, f64)> {
    if m.is_empty() || !m.iter().all(|v| v.is_finite()) {
        return None;
    }
    let sym = 0.5 * (m + m.transpose());
    let eig = SymmetricEigen::try_new(sym, f64::EPSILON, MAX_ITERATIONS)?;
    let ev = eig.eigenvalues;
    Some((ev.min(), ev.max()))
}

/// The smallest eigenvalue of the symmetric part of `m`, `NaN` when
/// [`symmetric_extremes`] cannot compute it (every `> 0` test then fails).
pub fn min_eigenvalue(m: &DMatrix<f64>) -> f64 {
    symmetric_extremes(m).map_or(f64::NAN, |(lo, _)| lo)
}

/// The largest eigenvalue of the symmetric part of `m`, `NaN` when
/// [`symmetric_extremes`] cannot compute it (every `< 0` test then fails).
pub fn max_eigenvalue(m: &DMatrix<f64>) -> f64 {
    symmetric_extremes(m).map_or(f64::NAN, |(_, hi)| hi)
}

/// The eigenvalues of a square `m`, or `None` for a non-finite entry or no
/// convergence.
pub fn eigenvalues(m: &DMatrix<f64>) -> Option<Vec<Complex<f64>>> {
    if m.is_empty() || !m.is_square() || !m.iter().all(|v| v.is_finite()) {
        return None;
    }
    let schur = Schur::try_new(m.clone(), f64::EPSILON, MAX_ITERATIONS)?;
    let eigs: Vec<_> = schur.complex_eigenvalues().iter().copied().collect();
    eigs.iter()
        .all(|e| e.re.is_finite() && e.im.is_finite())
        .then_some(eigs)
}

/// The largest real part of the eigenvalues of `m` (see [`eigenvalues`]).
pub fn max_real_part(m: &DMatrix<f64>) -> Option<f64> {
    eigenvalues(m)?.iter().map(|e| e.re).reduce(f64::max)
}

/// The least-squares solution `x` of `a x = b` by the SVD (singular values
/// below `eps` treated as zero), or `None` for a non-finite entry or no
/// convergence.
pub fn svd_solve(a: &DMatrix<f64>, b: &DMatrix<f64>, eps: f64) -> Option<DMatrix<f64>> {
    if !a.iter().chain(b.iter()).all(|v| v.is_finite()) {
        return None;
    }
    let svd = SVD::try_new(a.clone(), true, true, f64::EPSILON, MAX_ITERATIONS)?;
    svd.solve(b, eps)
        .ok()
        .filter(|x| x.iter().all(|v| v.is_finite()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn agree_with_the_closed_form_and_refuse_non_finite_entries() {
        // [[2, 1], [1, 2]]: eigenvalues 1 and 3
        let m = DMatrix::from_row_slice(2, 2, &[2.0, 1.0, 1.0, 2.0]);
        let (lo, hi) = symmetric_extremes(&m).unwrap();
        assert!((lo - 1.0).abs() < 1e-14 && (hi - 3.0).abs() < 1e-14);
        assert_eq!((min_eigenvalue(&m), max_eigenvalue(&m)), (lo, hi));
        // a rotation generator with damping: -0.5 +- 2i
        let a = DMatrix::from_row_slice(2, 2, &[-0.5, 2.0, -2.0, -0.5]);
        assert!((max_real_part(&a).unwrap() + 0.5).abs() < 1e-14);
        let eigs = eigenvalues(&a).unwrap();
        assert!(eigs.iter().all(|e| (e.im.abs() - 2.0).abs() < 1e-14));
        // x = a^-1 b for an invertible a
        let b = DMatrix::from_row_slice(2, 1, &[1.0, 0.0]);
        let x = svd_solve(&m, &b, 1e-14).unwrap();
        assert!((&m * &x - &b).amax() < 1e-14);
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let m = DMatrix::from_row_slice(2, 2, &[1.0, bad, 0.0, 1.0]);
            assert_eq!(symmetric_extremes(&m), None);
            assert!(min_eigenvalue(&m).is_nan() && max_eigenvalue(&m).is_nan());
            assert_eq!(max_real_part(&m), None);
            assert_eq!(svd_solve(&m, &m, 1e-14), None);
        }
        assert_eq!(symmetric_extremes(&DMatrix::zeros(0, 0)), None);
    }

    #[test]
    fn return_on_extreme_scales() {
        // entries near f64::MAX overflow inside the iteration: a value or
        // None, at once (nalgebra's unbounded versions never return here)
        let m = DMatrix::from_row_slice(2, 2, &[f64::MAX, -f64::MAX, f64::MAX, 1.0]);
        if let Some(v) = max_real_part(&m) {
            assert!(v.is_finite());
        }
        let _ = symmetric_extremes(&m);
        let _ = svd_solve(&m, &m, 1e-14);
    }
}
