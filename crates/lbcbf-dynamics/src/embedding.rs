//! The embedding matrix `E` of translational symmetry (paper Definition 2).

use nalgebra::{SVector, Vector2};

use crate::error::DynamicsError;
use crate::real::Real;

/// The embedding `E in R^{n x n_q}` (paper (5)), restricted to what the
/// workspace's robots need: `E` selects `n_q in {1, 2}` state coordinates
/// (the positions), so `E q` puts `q_k` into state coordinate `indices[k]`.
///
/// Positions are always handed around as 2-vectors: for `n_q = 1` (the
/// cart-pole) the second component is zero and ignored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Embedding {
    indices: [usize; 2],
    n_q: usize,
    n: usize,
}

impl Embedding {
    /// The embedding of a state of dimension `n` whose positions are the
    /// coordinates `indices` (one or two distinct indices below `n`).
    ///
    /// ```
    /// use lbcbf_dynamics::Embedding;
    /// let e = Embedding::new(6, &[0, 2]).unwrap();
    /// assert_eq!(e.n_q(), 2);
    /// assert!(Embedding::new(4, &[0, 4]).is_err());
    /// ```
    pub fn new(n: usize, indices: &[usize]) -> Result<Self, DynamicsError> {
        let bad = || DynamicsError::InvalidEmbedding {
            indices: indices.to_vec(),
            n,
        };
        match *indices {
            [i] if i < n => Ok(Self {
                indices: [i, i],
                n_q: 1,
                n,
            }),
            [i, j] if i < n && j < n && i != j => Ok(Self {
                indices: [i, j],
                n_q: 2,
                n,
            }),
            _ => Err(bad()),
        }
    }

    /// `n_q`, the number of symmetric (position) directions.
    pub fn n_q(&self) -> usize {
        self.n_q
    }

    /// The state dimension `n`.
    pub fn n(&self) -> usize {
        self.n
    }

    /// The position coordinates.
    pub fn indices(&self) -> &[usize] {
        &self.indices[..self.n_q]
    }

    /// The position `p = E^T x` as a 2-vector (second entry 0 when `n_q = 1`).
    #[inline]
    pub fn position<T: Real, const N: usize>(&self, x: &SVector<T, N>) -> [T; 2] {
        if self.n_q == 2 {
            [x[self.indices[0]], x[self.indices[1]]]
        } else {
            [x[self.indices[0]], T::from_f64(0.0)]
        }
    }

    /// The position `p = E^T x` of an `f64` state.
    #[inline]
    pub fn position_f64<const N: usize>(&self, x: &SVector<f64, N>) -> Vector2<f64> {
        let [a, b] = self.position(x);
        Vector2::new(a, b)
    }

    /// `E q` as a state vector (only the first `n_q` entries of `q` are used).
    #[inline]
    pub fn embed<const N: usize>(&self, q: &Vector2<f64>) -> SVector<f64, N> {
        let mut x = SVector::<f64, N>::zeros();
        for k in 0..self.n_q {
            x[self.indices[k]] += q[k];
        }
        x
    }

    /// `x - E q`: the state seen from the translated origin `q`.
    #[inline]
    pub fn translate<T: Real, const N: usize>(
        &self,
        x: &SVector<T, N>,
        q: &Vector2<f64>,
    ) -> SVector<T, N> {
        let mut y = *x;
        for k in 0..self.n_q {
            let i = self.indices[k];
            y[i] = y[i] - T::from_f64(q[k]);
        }
        y
    }
}
