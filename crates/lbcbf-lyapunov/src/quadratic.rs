//! The quadratic CLF `V = 1/2 x^T S x` from the LQR (paper (19)).

use lbcbf_dynamics::{ControlAffine, Embedding, Real, linearize_at_equilibrium};
use nalgebra::{DMatrix, Matrix2, SMatrix, SVector, Vector2};

use crate::care::{CareSettings, CareSolution, solve_care};
use crate::clf::Clf;
use crate::decompose::min_eigenvalue;
use crate::error::LyapunovError;
use crate::position_bound::{Phi, PositionBound};
use lbcbf_validate::finite_entries;

/// `V(x) = 1/2 x^T S x` (paper (19)), with `S` symmetric positive definite,
/// usually the Riccati solution of the LQR for the linearisation at the
/// equilibrium (`x = 0`, `u = u_eq`; the LQR acts on `du = u - u_eq`).
///
/// Position bound (QP (22) in closed form; see the crate docs, *The position bound*): minimising `V`
/// over the non-position coordinates gives `Vmin(dp) = 1/2 dp^T S~ dp` with
/// the Schur complement `S~ = S_pp - S_pr S_rr^{-1} S_rp`; so `phi(s) = s^2/2`
/// and `T = chol(S~)^T` (`T^T T = S~`).
///
/// ```
/// use lbcbf_dynamics::{ControlAffine, PlanarMultirotor};
/// use lbcbf_lyapunov::{Clf, QuadraticClf};
/// use nalgebra::{SMatrix, Vector6};
/// let m = PlanarMultirotor::new(Default::default()).unwrap();
/// let (clf, care) = QuadraticClf::from_lqr(
///     &m, &SMatrix::<f64, 6, 6>::identity(), &SMatrix::<f64, 2, 2>::identity(), &Default::default(),
/// ).unwrap();
/// assert!(care.residual < 1e-12);
/// assert_eq!(clf.value(&Vector6::<f64>::zeros()), 0.0);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct QuadraticClf<const N: usize> {
    s: SMatrix<f64, N, N>,
    embedding: Embedding,
    s_tilde: Matrix2<f64>,
    bound: PositionBound,
    translation_form: Matrix2<f64>,
    /// The rows of `E^T S` (the second is zero when `n_q = 1`): `z = E^T S x`.
    lift_rows: [SVector<f64, N>; 2],
}

impl<const N: usize> QuadraticClf<N> {
    /// `V = 1/2 x^T S x` for a given symmetric positive definite `S`.
    pub fn new(s: SMatrix<f64, N, N>, embedding: Embedding) -> Result<Self, LyapunovError> {
        finite_entries("S", s.as_slice())?;
        let asym = (s - s.transpose()).amax();
        if asym > 1e-12 * s.amax().max(1.0) {
            return Err(LyapunovError::NotSymmetric {
                what: "S",
                asymmetry: asym,
            });
        }
        let s = 0.5 * (s + s.transpose());
        let sd = DMatrix::from_column_slice(N, N, s.as_slice());
        let min_eig = min_eigenvalue(&sd);
        if !(min_eig > 0.0) {
            return Err(LyapunovError::NotPositiveDefinite {
                what: "S",
                min_eigenvalue: min_eig,
            });
        }
        if embedding.n() != N {
            return Err(LyapunovError::Dynamics(
                lbcbf_dynamics::DynamicsError::DimensionMismatch {
                    what: "embedding state dimension",
                    expected: N,
                    got: embedding.n(),
                },
            ));
        }
        let pos = embedding.indices().to_vec();
        let rest: Vec<usize> = (0..N).filter(|i| !pos.contains(i)).collect();
        let nq = pos.len();
        let spp = DMatrix::from_fn(nq, nq, |i, j| s[(pos[i], pos[j])]);
        let spr = DMatrix::from_fn(nq, rest.len(), |i, j| s[(pos[i], rest[j])]);
        let srr = DMatrix::from_fn(rest.len(), rest.len(), |i, j| s[(rest[i], rest[j])]);
        let schur = if rest.is_empty() {
            spp
        } else {
            let srr_inv =
                srr.cholesky()
                    .map(|c| c.inverse())
                    .ok_or(LyapunovError::NotPositiveDefinite {
                        what: "S_rr",
                        min_eigenvalue: min_eig,
                    })?;
            &spp - &spr * srr_inv * spr.transpose()
        };
        let (s_tilde, t) = if nq == 2 {
            let st = Matrix2::new(schur[(0, 0)], schur[(0, 1)], schur[(1, 0)], schur[(1, 1)]);
            let st = 0.5 * (st + st.transpose());
            let l = st.cholesky().ok_or(LyapunovError::NotPositiveDefinite {
                what: "Schur complement S~",
                min_eigenvalue: min_eigenvalue(&DMatrix::from_column_slice(2, 2, st.as_slice())),
            })?;
            (st, l.l().transpose())
        } else {
            let v = schur[(0, 0)];
            (
                Matrix2::new(v, 0.0, 0.0, 0.0),
                Matrix2::new(v.sqrt(), 0.0, 0.0, 1.0),
            )
        };
        let mut translation_form = Matrix2::zeros();
        for (a, &i) in pos.iter().enumerate() {
            for (b, &j) in pos.iter().enumerate() {
                translation_form[(a, b)] = s[(i, j)];
            }
        }
        let mut lift_rows = [SVector::<f64, N>::zeros(); 2];
        for (a, &i) in pos.iter().enumerate() {
            lift_rows[a] = s.row(i).transpose();
        }
        Ok(Self {
            s,
            embedding,
            s_tilde,
            lift_rows,
            bound: PositionBound {
                t,
                phi: Phi::Quadratic,
            },
            translation_form,
        })
    }

    /// The LQR CLF of `model` linearised at its equilibrium, with state
    /// weight `q` and input weight `r`. Returns the CLF and the Riccati
    /// solution (gain, closed-loop eigenvalues, residual).
    pub fn from_lqr<S, const M: usize>(
        model: &S,
        q: &SMatrix<f64, N, N>,
        r: &SMatrix<f64, M, M>,
        settings: &CareSettings,
    ) -> Result<(Self, CareSolution<N, M>), LyapunovError>
    where
        S: ControlAffine<N, M> + ?Sized,
    {
        let lin = linearize_at_equilibrium(model)?;
        let care = solve_care(&lin.a, &lin.b, q, r, settings)?;
        let clf = Self::new(care.s, *model.embedding())?;
        Ok((clf, care))
    }

    /// The matrix `S`.
    pub fn s(&self) -> &SMatrix<f64, N, N> {
        &self.s
    }

    /// The Schur complement `S~` of `S` onto the position block (for
    /// `n_q = 1` only the `(0, 0)` entry is used).
    pub fn s_tilde(&self) -> &Matrix2<f64> {
        &self.s_tilde
    }
}

impl<const N: usize> Clf<N> for QuadraticClf<N> {
    #[inline]
    fn value<T: Real>(&self, x: &SVector<T, N>) -> T {
        let mut acc = T::from_f64(0.0);
        for i in 0..N {
            let mut row = T::from_f64(0.0);
            for j in 0..N {
                row = row + T::from_f64(self.s[(i, j)]) * x[j];
            }
            acc = acc + x[i] * row;
        }
        T::from_f64(0.5) * acc
    }

    #[inline]
    fn gradient<T: Real>(&self, x: &SVector<T, N>) -> SVector<T, N> {
        SVector::from_fn(|i, _| {
            let mut row = T::from_f64(0.0);
            for j in 0..N {
                row = row + T::from_f64(self.s[(i, j)]) * x[j];
            }
            row
        })
    }

    #[inline]
    fn value_and_gradient<T: Real>(&self, x: &SVector<T, N>) -> (T, SVector<T, N>) {
        let g = self.gradient(x);
        let mut acc = T::from_f64(0.0);
        for i in 0..N {
            acc = acc + x[i] * g[i];
        }
        (T::from_f64(0.5) * acc, g)
    }

    fn embedding(&self) -> &Embedding {
        &self.embedding
    }

    fn position_bound(&self) -> &PositionBound {
        &self.bound
    }

    #[inline]
    fn lifted_point(&self, x: &SVector<f64, N>) -> Vector2<f64> {
        Vector2::new(self.lift_rows[0].dot(x), self.lift_rows[1].dot(x))
    }

    fn translation_form(&self) -> Matrix2<f64> {
        self.translation_form
    }
}
