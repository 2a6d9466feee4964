//! numpy in, numpy out: shape-checked conversions between Python arrays
//! (or anything `numpy.asarray` takes: lists, integer arrays) and the
//! crates' fixed-size vectors and matrices.

use lbcbf_lyapunov::Clf;
use nalgebra::{SMatrix, SVector};
use numpy::{AllowTypeChange, PyArray1, PyArray2, PyArrayLike1, PyArrayLike2};
use pyo3::prelude::*;

use crate::errors::bad_argument;

/// A 1-D float array argument (converted from lists or other dtypes).
pub type Vec1<'py> = PyArrayLike1<'py, f64, AllowTypeChange>;
/// A 2-D float array argument (converted from lists or other dtypes).
pub type Mat2<'py> = PyArrayLike2<'py, f64, AllowTypeChange>;

/// Copies `a` into `out`, which fixes the expected length.
pub fn fill(what: &str, a: &Vec1<'_>, out: &mut [f64]) -> PyResult<()> {
    let n = a.len()?;
    if n != out.len() {
        return Err(bad_argument(format!(
            "{what}: expected an array of length {}, got length {n}",
            out.len()
        )));
    }
    match a.as_slice() {
        Ok(s) => out.copy_from_slice(s),
        Err(_) => {
            for (o, v) in out.iter_mut().zip(a.as_array().iter()) {
                *o = *v;
            }
        }
    }
    Ok(())
}

/// A fixed-size vector from a 1-D array of length `N`.
pub fn vector<const N: usize>(what: &str, a: &Vec1<'_>) -> PyResult<SVector<f64, N>> {
    let mut v = SVector::<f64, N>::zeros();
    fill(what, a, v.as_mut_slice())?;
    Ok(v)
}

/// A state for the CLF `clf` (its dimension) from a 1-D array.
pub fn state_for<C: Clf<N>, const N: usize>(
    _clf: &C,
    what: &str,
    a: &Vec1<'_>,
) -> PyResult<SVector<f64, N>> {
    vector::<N>(what, a)
}

/// A fixed-size matrix from a 2-D array of shape `(R, C)`.
pub fn matrix<const R: usize, const C: usize>(
    what: &str,
    a: &Mat2<'_>,
) -> PyResult<SMatrix<f64, R, C>> {
    let view = a.as_array();
    if view.shape() != [R, C] {
        return Err(bad_argument(format!(
            "{what}: expected shape ({R}, {C}), got {:?}",
            view.shape()
        )));
    }
    Ok(SMatrix::from_fn(|i, j| view[[i, j]]))
}

/// A 1-D numpy array holding `v`.
pub fn to_array<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// A 2-D numpy array holding the matrix `m` (row-major as numpy shows it).
pub fn to_array2<'py, const R: usize, const C: usize>(
    py: Python<'py>,
    m: &SMatrix<f64, R, C>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows: Vec<Vec<f64>> = (0..R)
        .map(|i| (0..C).map(|j| m[(i, j)]).collect())
        .collect();
    PyArray2::from_vec2(py, &rows).map_err(|e| bad_argument(e.to_string()))
}
