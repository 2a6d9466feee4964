//! A user model from Python callables (`lbcbf.Model`), for prototyping.
//!
//! `f(x)` and `g(x)` are Python functions, so every evaluation crosses into
//! Python (microseconds, not nanoseconds) and only plain `f64` evaluation
//! exists: no exact derivatives or interval enclosures. Hence
//! - `LqrClf` linearises a user model by central finite differences;
//! - the sampled-data timing (it bounds `hdot` with intervals) and the
//!   region-of-attraction certificate are refused for user models;
//! - `step_batch` runs serially (the callables need the interpreter).
//!
//! The const-generic crates are instantiated for the dimensions in
//! [`for_user_dims`]; other `(n, m)` are a typed error.

use std::any::TypeId;
use std::sync::{Arc, Mutex};

use lbcbf_dynamics::{ControlAffine, Embedding, InputPolytope, Real};
use nalgebra::{SMatrix, SVector};
use numpy::PyArray1;
use pyo3::prelude::*;

use crate::convert::to_array;
use crate::errors::{bad_argument, py_err};

/// Calls `$body` with `N`, `M` bound to the user model's dimensions, for
/// every supported pair; `$other` otherwise.
macro_rules! for_user_dims {
    ($n:expr, $m:expr, |$N:ident, $M:ident| $body:expr, $other:expr) => {
        match ($n, $m) {
            (2, 1) => {
                const $N: usize = 2;
                const $M: usize = 1;
                $body
            }
            (2, 2) => {
                const $N: usize = 2;
                const $M: usize = 2;
                $body
            }
            (3, 2) => {
                const $N: usize = 3;
                const $M: usize = 2;
                $body
            }
            (4, 1) => {
                const $N: usize = 4;
                const $M: usize = 1;
                $body
            }
            (4, 2) => {
                const $N: usize = 4;
                const $M: usize = 2;
                $body
            }
            (6, 2) => {
                const $N: usize = 6;
                const $M: usize = 2;
                $body
            }
            _ => $other,
        }
    };
}
pub(crate) use for_user_dims;

/// The supported `(n, m)` of user models, as the error message states them.
pub const USER_DIMS: &str = "(n, m) in {(2, 1), (2, 2), (3, 2), (4, 1), (4, 2), (6, 2)}";

/// A user model: the callables, `U` (a box), `E`, `u_eq`.
#[derive(Debug, Clone)]
pub struct UserModel {
    f: Arc<Py<PyAny>>,
    g: Arc<Py<PyAny>>,
    /// State dimension.
    pub n: usize,
    /// Input dimension.
    pub m: usize,
    lo: Vec<f64>,
    hi: Vec<f64>,
    u_eq: Vec<f64>,
    positions: Vec<usize>,
}

/// A [`UserModel`] with its dimensions fixed, as the crates take it. The
/// first error a callable raised (or a non-`f64` evaluation) is kept and
/// raised by the binding after the call that triggered it.
#[derive(Debug, Clone)]
pub struct Fixed<const N: usize, const M: usize> {
    model: UserModel,
    u_set: InputPolytope<M>,
    embedding: Embedding,
    u_eq: SVector<f64, M>,
    error: Arc<Mutex<Option<PyErr>>>,
}

impl UserModel {
    /// The model with its dimensions fixed (`N`, `M` must be its own).
    pub fn fixed<const N: usize, const M: usize>(&self) -> PyResult<Fixed<N, M>> {
        if (self.n, self.m) != (N, M) {
            return Err(bad_argument("internal: user model dimensions"));
        }
        let u_set = InputPolytope::new_box(
            SVector::from_column_slice(&self.lo),
            SVector::from_column_slice(&self.hi),
        )
        .map_err(py_err)?;
        let embedding = Embedding::new(N, &self.positions).map_err(py_err)?;
        Ok(Fixed {
            model: self.clone(),
            u_set,
            embedding,
            u_eq: SVector::from_column_slice(&self.u_eq),
            error: Arc::new(Mutex::new(None)),
        })
    }
}

impl<const N: usize, const M: usize> Fixed<N, M> {
    /// The error a callable raised since the last call, if any (cleared).
    pub fn take_error(&self) -> Option<PyErr> {
        self.error.lock().ok().and_then(|mut e| e.take())
    }

    fn keep(&self, e: PyErr) {
        if let Ok(mut slot) = self.error.lock()
            && slot.is_none()
        {
            *slot = Some(e);
        }
    }

    /// Calls `func(x)` and reads `len` floats, row-major.
    fn call(&self, func: &Py<PyAny>, what: &str, x: &[f64], len: usize) -> PyResult<Vec<f64>> {
        Python::attach(|py| {
            let arg = to_array(py, x);
            let out = func.call1(py, (arg,))?;
            let arr: numpy::PyArrayLikeDyn<'_, f64, numpy::AllowTypeChange> =
                out.bind(py).extract()?;
            let view = arr.as_array();
            if view.len() != len {
                return Err(bad_argument(format!(
                    "Model.{what} returned {} values, expected {len}",
                    view.len()
                )));
            }
            // row-major, whatever the array's memory order
            Ok(view.iter().copied().collect())
        })
    }

    /// Evaluates `what` at the f64 values of `x`, or keeps why it cannot.
    fn eval<T: Real>(
        &self,
        func: &Py<PyAny>,
        what: &str,
        x: &SVector<T, N>,
        len: usize,
    ) -> Option<Vec<f64>> {
        if TypeId::of::<T>() != TypeId::of::<f64>() {
            self.keep(bad_argument(format!(
                "a user model (lbcbf.Model) has only f64 evaluation; {what} was needed for \
                 derivatives or intervals (sampled timing and certificates need a Rust model)"
            )));
            return None;
        }
        let xf: Vec<f64> = x.iter().map(|v| v.re()).collect();
        match self.call(func, what, &xf, len) {
            Ok(v) => Some(v),
            Err(e) => {
                self.keep(e);
                None
            }
        }
    }

    /// The Jacobians `(A, B)` at the equilibrium by central differences.
    pub fn linearize(&self) -> PyResult<(SMatrix<f64, N, N>, SMatrix<f64, N, M>)> {
        let x0 = SVector::<f64, N>::zeros();
        let b = self.input_matrix(&x0);
        let mut a = SMatrix::<f64, N, N>::zeros();
        for j in 0..N {
            let step = 1e-6;
            let mut xp = x0;
            xp[j] += step;
            let mut xm = x0;
            xm[j] -= step;
            let col =
                (self.dynamics(&xp, &self.u_eq) - self.dynamics(&xm, &self.u_eq)) / (2.0 * step);
            a.set_column(j, &col);
        }
        if let Some(e) = self.take_error() {
            return Err(e);
        }
        Ok((a, b))
    }
}

impl<const N: usize, const M: usize> ControlAffine<N, M> for Fixed<N, M> {
    fn name(&self) -> &'static str {
        "user"
    }

    fn drift<T: Real>(&self, x: &SVector<T, N>) -> SVector<T, N> {
        match self.eval(&self.model.f, "f", x, N) {
            Some(v) => SVector::from_fn(|i, _| T::from_f64(v[i])),
            None => SVector::from_element(T::from_f64(f64::NAN)),
        }
    }

    fn input_matrix<T: Real>(&self, x: &SVector<T, N>) -> SMatrix<T, N, M> {
        match self.eval(&self.model.g, "g", x, N * M) {
            // numpy's row-major (n, m)
            Some(v) => SMatrix::from_fn(|i, j| T::from_f64(v[i * M + j])),
            None => SMatrix::from_element(T::from_f64(f64::NAN)),
        }
    }

    fn input_set(&self) -> &InputPolytope<M> {
        &self.u_set
    }

    fn equilibrium_input(&self) -> SVector<f64, M> {
        self.u_eq
    }

    fn embedding(&self) -> &Embedding {
        &self.embedding
    }
}

/// A control-affine model `xdot = f(x) + g(x) u` from Python callables, for
/// prototyping (each evaluation calls into Python: slower than the built-in
/// models, and without exact derivatives: `LqrClf` linearises it by finite
/// differences; sampled timing and `certify` need a built-in model).
///
/// `f(x)` returns `n` values, `g(x)` an `(n, m)` array; `U` is the box
/// `[u_min, u_max]`; `positions` are the two (or one) state indices that are
/// positions; `u_eq` (default: the midpoint of `U`) must satisfy
/// `f(0) + g(0) u_eq = 0`.
#[pyclass(frozen, module = "lbcbf")]
#[derive(Debug)]
pub struct Model {
    /// The model.
    pub inner: UserModel,
}

#[pymethods]
impl Model {
    #[new]
    #[pyo3(signature = (f, g, n, u_min, u_max, positions, u_eq = None))]
    fn new(
        f: Py<PyAny>,
        g: Py<PyAny>,
        n: usize,
        u_min: Vec<f64>,
        u_max: Vec<f64>,
        positions: Vec<usize>,
        u_eq: Option<Vec<f64>>,
    ) -> PyResult<Self> {
        let m = u_min.len();
        if u_max.len() != m {
            return Err(bad_argument(format!(
                "u_min has length {m} but u_max has length {}",
                u_max.len()
            )));
        }
        let u_eq = u_eq.unwrap_or_else(|| {
            u_min
                .iter()
                .zip(&u_max)
                .map(|(a, b)| 0.5 * (a + b))
                .collect()
        });
        if u_eq.len() != m {
            return Err(bad_argument(format!(
                "u_eq has length {}, expected {m}",
                u_eq.len()
            )));
        }
        let inner = UserModel {
            f: Arc::new(f),
            g: Arc::new(g),
            n,
            m,
            lo: u_min,
            hi: u_max,
            u_eq,
            positions,
        };
        // validate now (U, E, dimensions) and check the equilibrium
        for_user_dims!(
            n,
            m,
            |N, M| {
                let fixed = inner.fixed::<N, M>()?;
                let r = fixed.dynamics(&SVector::<f64, N>::zeros(), &fixed.u_eq);
                if let Some(e) = fixed.take_error() {
                    return Err(e);
                }
                if !(r.amax() <= 1e-9) {
                    return Err(bad_argument(format!(
                        "f(0) + g(0) u_eq = {:?} is not 0: x = 0 must be an equilibrium",
                        r.as_slice()
                    )));
                }
            },
            return Err(bad_argument(format!(
                "user models support {USER_DIMS}, got ({n}, {m})"
            )))
        );
        Ok(Self { inner })
    }

    /// The drift `f(x)` (the callable).
    fn f(&self, py: Python<'_>, x: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        self.inner.f.call1(py, (x,))
    }

    /// The input matrix `g(x)` (the callable).
    fn g(&self, py: Python<'_>, x: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        self.inner.g.call1(py, (x,))
    }

    /// The lower input bounds.
    #[getter]
    fn u_min<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_array(py, &self.inner.lo)
    }

    /// The upper input bounds.
    #[getter]
    fn u_max<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_array(py, &self.inner.hi)
    }

    /// The equilibrium input.
    #[getter]
    fn u_eq<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_array(py, &self.inner.u_eq)
    }

    /// The state dimension `n`.
    #[getter]
    fn n(&self) -> usize {
        self.inner.n
    }

    /// The input dimension `m`.
    #[getter]
    fn m(&self) -> usize {
        self.inner.m
    }

    /// Which state coordinates are positions.
    #[getter]
    fn positions(&self) -> Vec<usize> {
        self.inner.positions.clone()
    }

    /// `"user"`.
    #[getter]
    fn name(&self) -> &'static str {
        "user"
    }
}
