//! The continuous algebraic Riccati equation (CARE) of the LQR.
//!
//! ```text
//! A^T S + S A - S B R^{-1} B^T S + Q = 0,     K = R^{-1} B^T S
//! ```
//!
//! Solved by the Hamiltonian matrix-sign iteration with determinant scaling
//! (Byers 1987), which needs no stabilising initial gain, polished by
//! Newton–Kleinman steps (each a Lyapunov solve) until the residual stops
//! improving.

use nalgebra::{Complex, DMatrix, SMatrix};

use crate::decompose::{eigenvalues, min_eigenvalue, svd_solve};
use crate::error::LyapunovError;
use lbcbf_validate::{Validate, finite_entries, non_negative, require};

/// Settings of [`solve_care`], with documented defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CareSettings {
    /// Relative 1-norm change of the sign iterate at which the sign iteration
    /// stops. Default `1e-13`.
    pub sign_tolerance: f64,
    /// Maximum sign iterations. Default `100`.
    pub max_sign_iterations: usize,
    /// Maximum Newton–Kleinman refinement steps. Default `4`.
    pub max_newton_steps: usize,
    /// Relative tolerance of the symmetry check of `Q` and `R`. Default `1e-12`.
    pub symmetry_tolerance: f64,
    /// A closed-loop eigenvalue with real part above `-stability_margin`
    /// is reported as [`LyapunovError::NotStabilizable`]. Default `1e-9`.
    pub stability_margin: f64,
}

impl Validate for CareSettings {
    type Error = LyapunovError;

    /// Checks every field against its documented range (called by
    /// [`solve_care`]).
    fn validate(&self) -> Result<(), LyapunovError> {
        require(
            self.sign_tolerance > 0.0 && self.sign_tolerance < 1.0,
            "sign_tolerance",
            self.sign_tolerance,
            "0 < sign_tolerance < 1",
        )?;
        require(
            self.max_sign_iterations >= 1,
            "max_sign_iterations",
            0.0,
            "max_sign_iterations >= 1",
        )?;
        non_negative("symmetry_tolerance", self.symmetry_tolerance)?;
        non_negative("stability_margin", self.stability_margin)?;
        Ok(())
    }
}

impl Default for CareSettings {
    fn default() -> Self {
        Self {
            sign_tolerance: 1e-13,
            max_sign_iterations: 100,
            max_newton_steps: 4,
            symmetry_tolerance: 1e-12,
            stability_margin: 1e-9,
        }
    }
}

/// The stabilising solution of the CARE and what it implies.
#[derive(Debug, Clone, PartialEq)]
pub struct CareSolution<const N: usize, const M: usize> {
    /// The symmetric positive definite solution `S`.
    pub s: SMatrix<f64, N, N>,
    /// The LQR gain `K = R^{-1} B^T S` (`du = -K x`).
    pub k: SMatrix<f64, M, N>,
    /// Eigenvalues of `A - B K` (all with negative real part).
    pub closed_loop_eigenvalues: Vec<Complex<f64>>,
    /// `max_ij |A^T S + S A - S B R^{-1} B^T S + Q|_ij`.
    pub residual: f64,
    /// Sign iterations used.
    pub sign_iterations: usize,
    /// Newton–Kleinman steps used.
    pub newton_steps: usize,
}

fn check_symmetric_pd(what: &'static str, m: &DMatrix<f64>, tol: f64) -> Result<(), LyapunovError> {
    finite_entries(what, m.as_slice())?;
    let asym = (m - m.transpose()).amax();
    if asym > tol * m.amax().max(1.0) {
        return Err(LyapunovError::NotSymmetric {
            what,
            asymmetry: asym,
        });
    }
    let min_eig = min_eigenvalue(m);
    if !(min_eig > 0.0) || m.clone().cholesky().is_none() {
        return Err(LyapunovError::NotPositiveDefinite {
            what,
            min_eigenvalue: min_eig,
        });
    }
    Ok(())
}

fn residual(a: &DMatrix<f64>, g: &DMatrix<f64>, q: &DMatrix<f64>, s: &DMatrix<f64>) -> f64 {
    (a.transpose() * s + s * a - s * g * s + q).amax()
}

/// Solves `Ac^T X + X Ac + C = 0` for symmetric `C` through the Kronecker
/// form (small `n`: the workspace's models have `n <= 6`).
fn lyapunov(ac: &DMatrix<f64>, c: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = ac.nrows();
    let eye = DMatrix::<f64>::identity(n, n);
    let big = eye.kronecker(&ac.transpose()) + ac.transpose().kronecker(&eye);
    let rhs = -DMatrix::from_column_slice(n * n, 1, c.as_slice());
    let sol = big.lu().solve(&rhs)?;
    let x = DMatrix::from_column_slice(n, n, sol.as_slice());
    Some(0.5 * (&x + x.transpose()))
}

/// Solves the CARE for `(A, B, Q, R)` and returns the stabilising solution.
///
/// Rejects non-finite input, non-symmetric or non-positive-definite `Q`
/// and `R`, and unstabilisable `(A, B)`, with typed errors.
///
/// ```
/// use lbcbf_lyapunov::{solve_care, CareSettings};
/// use nalgebra::{Matrix1, Matrix2, Vector2};
/// // double integrator, Q = I, R = 1: S = [[sqrt 3, 1], [1, sqrt 3]]
/// let a = Matrix2::new(0.0, 1.0, 0.0, 0.0);
/// let b = Vector2::new(0.0, 1.0);
/// let sol = solve_care(&a, &b, &Matrix2::identity(), &Matrix1::new(1.0), &CareSettings::default()).unwrap();
/// assert!((sol.s[(0, 0)] - 3f64.sqrt()).abs() < 1e-12);
/// assert!((sol.s[(0, 1)] - 1.0).abs() < 1e-12);
/// assert!(sol.residual < 1e-12);
/// ```
pub fn solve_care<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    q: &SMatrix<f64, N, N>,
    r: &SMatrix<f64, M, M>,
    settings: &CareSettings,
) -> Result<CareSolution<N, M>, LyapunovError> {
    settings.validate()?;
    finite_entries("A", a.as_slice())?;
    finite_entries("B", b.as_slice())?;
    let ad = DMatrix::from_column_slice(N, N, a.as_slice());
    let bd = DMatrix::from_column_slice(N, M, b.as_slice());
    let qd = DMatrix::from_column_slice(N, N, q.as_slice());
    let rd = DMatrix::from_column_slice(M, M, r.as_slice());
    check_symmetric_pd("Q", &qd, settings.symmetry_tolerance)?;
    check_symmetric_pd("R", &rd, settings.symmetry_tolerance)?;
    let rinv =
        rd.clone()
            .cholesky()
            .map(|c| c.inverse())
            .ok_or(LyapunovError::NotPositiveDefinite {
                what: "R",
                min_eigenvalue: 0.0,
            })?;
    let g = &bd * &rinv * bd.transpose();
    let g = 0.5 * (&g + g.transpose());

    // Hamiltonian H = [[A, -G], [-Q, -A^T]].
    let n = N;
    let mut z = DMatrix::<f64>::zeros(2 * n, 2 * n);
    z.view_mut((0, 0), (n, n)).copy_from(&ad);
    z.view_mut((0, n), (n, n)).copy_from(&(-&g));
    z.view_mut((n, 0), (n, n)).copy_from(&(-&qd));
    z.view_mut((n, n), (n, n)).copy_from(&(-ad.transpose()));

    let (w, sign_iterations) = matrix_sign(z, settings)?;
    let mut x = stable_subspace(&w, sign_iterations)?;
    x = 0.5 * (&x + x.transpose());
    let mut res = residual(&ad, &g, &qd, &x);

    // Newton–Kleinman polishing: K = R^{-1} B^T X, (A - BK)^T X+ + X+ (A - BK) + Q + K^T R K = 0.
    let mut newton_steps = 0;
    while newton_steps < settings.max_newton_steps && res.is_finite() {
        let k = &rinv * bd.transpose() * &x;
        let ac = &ad - &bd * &k;
        let c = &qd + k.transpose() * &rd * &k;
        let Some(xn) = lyapunov(&ac, &c) else { break };
        let rn = residual(&ad, &g, &qd, &xn);
        if !(rn < res) {
            break;
        }
        newton_steps += 1;
        x = xn;
        res = rn;
    }

    let k = &rinv * bd.transpose() * &x;
    let ac = &ad - &bd * &k;
    let eigs = eigenvalues(&ac).unwrap_or_default();
    let max_re = eigs
        .iter()
        .map(|e| e.re)
        .reduce(f64::max)
        .unwrap_or(f64::NAN);
    if !(max_re < -settings.stability_margin) {
        return Err(LyapunovError::NotStabilizable {
            max_real_part: max_re,
        });
    }
    let min_eig_s = min_eigenvalue(&x);
    if !(min_eig_s > 0.0) {
        return Err(LyapunovError::NotPositiveDefinite {
            what: "S",
            min_eigenvalue: min_eig_s,
        });
    }
    Ok(CareSolution {
        s: SMatrix::from_column_slice(x.as_slice()),
        k: SMatrix::from_column_slice(k.as_slice()),
        closed_loop_eigenvalues: eigs,
        residual: res,
        sign_iterations,
        newton_steps,
    })
}
/// The matrix sign function of the Hamiltonian `z` by the Newton iteration
/// with determinant scaling, and the iterations it took.
fn matrix_sign(
    mut z: DMatrix<f64>,
    settings: &CareSettings,
) -> Result<(DMatrix<f64>, usize), LyapunovError> {
    let dim = z.nrows();
    let mut sign_iterations = 0;
    while sign_iterations < settings.max_sign_iterations {
        sign_iterations += 1;
        let lu = z.clone().lu();
        let Some(zinv) = lu.try_inverse() else {
            // H (or an iterate) is singular: an eigenvalue on the imaginary axis.
            return Err(LyapunovError::NotStabilizable { max_real_part: 0.0 });
        };
        // determinant scaling c = |det Z|^{-1/(2n)}, computed in logs
        let lu = z.clone().lu();
        let log_det: f64 = (0..dim).map(|i| lu.u()[(i, i)].abs().ln()).sum();
        let c = (-log_det / dim as f64).exp();
        let c = if c.is_finite() && c > 0.0 { c } else { 1.0 };
        let znew = 0.5 * (c * &z + zinv / c);
        let change = (&znew - &z).lp_norm(1);
        let scale = znew.lp_norm(1);
        z = znew;
        if !z.iter().all(|v| v.is_finite()) {
            break;
        }
        if change <= settings.sign_tolerance * scale {
            return Ok((z, sign_iterations));
        }
    }
    Err(LyapunovError::CareDidNotConverge {
        iterations: sign_iterations,
        residual: f64::NAN,
    })
}

/// The stabilising solution from the sign `w` of the Hamiltonian: `W [I; X]
/// = -[I; X]`, i.e. `[W12; W22 + I] X = -[W11 + I; W21]`, by least squares
/// (SVD). Not symmetrised.
fn stable_subspace(
    w: &DMatrix<f64>,
    sign_iterations: usize,
) -> Result<DMatrix<f64>, LyapunovError> {
    let n = w.nrows() / 2;
    let w11 = w.view((0, 0), (n, n)).into_owned();
    let w12 = w.view((0, n), (n, n)).into_owned();
    let w21 = w.view((n, 0), (n, n)).into_owned();
    let w22 = w.view((n, n), (n, n)).into_owned();
    let eye = DMatrix::<f64>::identity(n, n);
    let mut lhs = DMatrix::<f64>::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n)).copy_from(&w12);
    lhs.view_mut((n, 0), (n, n)).copy_from(&(&w22 + &eye));
    let mut rhs = DMatrix::<f64>::zeros(2 * n, n);
    rhs.view_mut((0, 0), (n, n)).copy_from(&(-(&w11 + &eye)));
    rhs.view_mut((n, 0), (n, n)).copy_from(&(-&w21));
    svd_solve(&lhs, &rhs, 1e-14).ok_or(LyapunovError::CareDidNotConverge {
        iterations: sign_iterations,
        residual: f64::NAN,
    })
}
