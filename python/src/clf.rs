//! The CLFs: `LqrClf` (the CARE's `V = 1/2 x^T S x`) and `RoverClf`
//! (the rover's hand-crafted CLF (26)).

use std::any::Any;

use lbcbf_dynamics::ControlAffine;
use lbcbf_lyapunov::{
    CareSettings, CareSolution, Clf, QuadraticClf, RoverClf as RsRoverClf, RoverClfParams,
    solve_care,
};
use nalgebra::{DMatrix, SMatrix};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use crate::convert::{Mat2, Vec1, matrix, state_for, to_array};
use crate::errors::{bad_argument, py_err};
use crate::models::AnyModel;
use crate::user_model::{USER_DIMS, for_user_dims};

/// Any CLF the binding builds, by state dimension.
#[derive(Debug, Clone)]
pub enum AnyClf {
    /// Quadratic, `n = 2`.
    Q2(QuadraticClf<2>),
    /// Quadratic, `n = 3`.
    Q3(QuadraticClf<3>),
    /// Quadratic, `n = 4`.
    Q4(QuadraticClf<4>),
    /// Quadratic, `n = 6`.
    Q6(QuadraticClf<6>),
    /// The rover's (26).
    Rover(RsRoverClf),
}

/// Runs `$body` with `$c` bound to the concrete CLF of an [`AnyClf`].
macro_rules! with_clf {
    ($clf:expr, |$c:ident| $body:expr) => {
        match $clf {
            $crate::clf::AnyClf::Q2($c) => $body,
            $crate::clf::AnyClf::Q3($c) => $body,
            $crate::clf::AnyClf::Q4($c) => $body,
            $crate::clf::AnyClf::Q6($c) => $body,
            $crate::clf::AnyClf::Rover($c) => $body,
        }
    };
}
pub(crate) use with_clf;

impl AnyClf {
    /// The CLF behind a Python object (`LqrClf` or `RoverClf`).
    pub fn extract(obj: &Bound<'_, PyAny>) -> PyResult<Self> {
        if let Ok(c) = obj.cast::<LqrClf>() {
            return Ok(c.get().clf.clone());
        }
        if let Ok(c) = obj.cast::<RoverClf>() {
            return Ok(Self::Rover(c.get().inner.clone()));
        }
        Err(bad_argument(format!(
            "expected a CLF (lbcbf.LqrClf or RoverClf), got {}",
            obj.get_type().name()?
        )))
    }

    /// The state dimension.
    pub fn n(&self) -> usize {
        match self {
            Self::Q2(_) => 2,
            Self::Q3(_) => 3,
            Self::Q4(_) | Self::Rover(_) => 4,
            Self::Q6(_) => 6,
        }
    }

    /// `V(x)` for a state of the right length.
    fn value(&self, x: &Vec1<'_>) -> PyResult<f64> {
        with_clf!(self, |c| {
            let v = state_for(c, "x", x)?;
            Ok(c.value(&v))
        })
    }

    /// `dV/dx (x)`.
    fn gradient(&self, x: &Vec1<'_>) -> PyResult<Vec<f64>> {
        with_clf!(self, |c| {
            let v = state_for(c, "x", x)?;
            Ok(c.gradient(&v).as_slice().to_vec())
        })
    }
}

fn dmatrix<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> DMatrix<f64> {
    DMatrix::from_column_slice(R, C, m.as_slice())
}

fn to_array_d<'py>(py: Python<'py>, m: &DMatrix<f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows: Vec<Vec<f64>> = (0..m.nrows())
        .map(|i| m.row(i).iter().copied().collect())
        .collect();
    PyArray2::from_vec2(py, &rows).map_err(|e| bad_argument(e.to_string()))
}

/// The LQR CLF `V = 1/2 x^T S x` of a model linearised at its equilibrium
/// (the CARE with state weight `Q` and input weight `R`). Built-in models
/// are linearised exactly (automatic differentiation), user models by
/// central finite differences. `S` and `K` (`u = u_eq - K x`) are numpy
/// arrays.
#[pyclass(frozen, module = "lbcbf")]
#[derive(Debug)]
pub struct LqrClf {
    /// The CLF.
    pub clf: AnyClf,
    s: DMatrix<f64>,
    k: DMatrix<f64>,
    residual: f64,
    /// The weights `Q`, `R` (column-major), to solve the CARE again.
    pub weights: (Vec<f64>, Vec<f64>),
    /// The model it was built for.
    pub model: AnyModel,
}

/// The CLF and CARE solution of a model with known `N`, `M`.
fn lqr<S: ControlAffine<N, M>, const N: usize, const M: usize>(
    model: &S,
    q: &Mat2<'_>,
    r: &Mat2<'_>,
) -> PyResult<(QuadraticClf<N>, CareSolution<N, M>)> {
    let q = matrix::<N, N>("Q", q)?;
    let r = matrix::<M, M>("R", r)?;
    QuadraticClf::from_lqr(model, &q, &r, &CareSettings::default()).map_err(py_err)
}

#[pymethods]
impl LqrClf {
    #[new]
    fn new(model: &Bound<'_, PyAny>, q: Mat2<'_>, r: Mat2<'_>) -> PyResult<Self> {
        let any = AnyModel::extract(model)?;
        let (clf, s, k, residual) = match &any {
            AnyModel::Multirotor(m) => {
                let (c, care) = lqr(m, &q, &r)?;
                (
                    AnyClf::Q6(c),
                    dmatrix(&care.s),
                    dmatrix(&care.k),
                    care.residual,
                )
            }
            AnyModel::CartPole(m) => {
                let (c, care) = lqr(m, &q, &r)?;
                (
                    AnyClf::Q4(c),
                    dmatrix(&care.s),
                    dmatrix(&care.k),
                    care.residual,
                )
            }
            AnyModel::Rover(m) => {
                let (c, care) = lqr(m, &q, &r)?;
                (
                    AnyClf::Q4(c),
                    dmatrix(&care.s),
                    dmatrix(&care.k),
                    care.residual,
                )
            }
            AnyModel::User(u) => for_user_dims!(
                u.n,
                u.m,
                |N, M| {
                    let fixed = u.fixed::<N, M>()?;
                    let (a, b) = fixed.linearize()?;
                    let qm = matrix::<N, N>("Q", &q)?;
                    let rm = matrix::<M, M>("R", &r)?;
                    let care =
                        solve_care(&a, &b, &qm, &rm, &CareSettings::default()).map_err(py_err)?;
                    let c = QuadraticClf::new(care.s, *fixed.embedding()).map_err(py_err)?;
                    (
                        wrap_quadratic(c)?,
                        dmatrix(&care.s),
                        dmatrix(&care.k),
                        care.residual,
                    )
                },
                return Err(bad_argument(format!("user models support {USER_DIMS}")))
            ),
        };
        let weights = (
            q.as_array().t().iter().copied().collect(),
            r.as_array().t().iter().copied().collect(),
        );
        Ok(Self {
            clf,
            s,
            k,
            residual,
            weights,
            model: any,
        })
    }

    /// The CARE solution `S` (`V = 1/2 x^T S x`).
    #[getter]
    #[allow(non_snake_case)]
    fn S<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        to_array_d(py, &self.s)
    }

    /// The LQR gain `K = R^{-1} B^T S`.
    #[getter]
    #[allow(non_snake_case)]
    fn K<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        to_array_d(py, &self.k)
    }

    /// The CARE residual `max |A^T S + S A - S B R^-1 B^T S + Q|`.
    #[getter]
    fn residual(&self) -> f64 {
        self.residual
    }

    /// The state dimension.
    #[getter]
    fn n(&self) -> usize {
        self.clf.n()
    }

    /// `V(x)`.
    fn value(&self, x: Vec1<'_>) -> PyResult<f64> {
        self.clf.value(&x)
    }

    /// `dV/dx (x)`.
    fn gradient<'py>(&self, py: Python<'py>, x: Vec1<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(to_array(py, &self.clf.gradient(&x)?))
    }
}

/// A quadratic CLF of a dimension the binding instantiates.
fn wrap_quadratic<const N: usize>(c: QuadraticClf<N>) -> PyResult<AnyClf> {
    let any: &dyn Any = &c;
    if let Some(c) = any.downcast_ref::<QuadraticClf<2>>() {
        return Ok(AnyClf::Q2(c.clone()));
    }
    if let Some(c) = any.downcast_ref::<QuadraticClf<3>>() {
        return Ok(AnyClf::Q3(c.clone()));
    }
    if let Some(c) = any.downcast_ref::<QuadraticClf<4>>() {
        return Ok(AnyClf::Q4(c.clone()));
    }
    if let Some(c) = any.downcast_ref::<QuadraticClf<6>>() {
        return Ok(AnyClf::Q6(c.clone()));
    }
    Err(bad_argument(format!(
        "no quadratic CLF of dimension {N} here"
    )))
}

/// The quadratic CLF of dimension `N` inside `clf`, if it is one.
pub fn quadratic<const N: usize>(clf: &AnyClf) -> Option<QuadraticClf<N>> {
    let any: &dyn Any = match clf {
        AnyClf::Q2(c) => c,
        AnyClf::Q3(c) => c,
        AnyClf::Q4(c) => c,
        AnyClf::Q6(c) => c,
        AnyClf::Rover(_) => return None,
    };
    any.downcast_ref::<QuadraticClf<N>>().cloned()
}

/// The rover's CLF (paper (26)):
/// `V = 1/2 |z|^2 + 1/2 mu_v v^2 + mu_theta (1 - cos(theta - heading))`
/// with the braking point `z = p + (v|v| / (2 a_m)) e_theta`.
#[pyclass(frozen, module = "lbcbf")]
#[derive(Debug)]
pub struct RoverClf {
    /// The CLF.
    pub inner: RsRoverClf,
}

#[pymethods]
impl RoverClf {
    /// The paper's weights by default; `a_m` must be the rover's;
    /// `heading` is the heading term's target (0 in the paper).
    #[new]
    #[pyo3(signature = (*, a_m = 1.0, mu_v = 1.0, mu_theta = 1e-3, heading = 0.0))]
    fn new(a_m: f64, mu_v: f64, mu_theta: f64, heading: f64) -> PyResult<Self> {
        let inner = RsRoverClf::new(RoverClfParams {
            a_m,
            mu_v,
            mu_theta,
            heading,
        })
        .map_err(py_err)?;
        Ok(Self { inner })
    }

    /// The state dimension (4).
    #[getter]
    fn n(&self) -> usize {
        4
    }

    /// `V(x)`.
    fn value(&self, x: Vec1<'_>) -> PyResult<f64> {
        AnyClf::Rover(self.inner.clone()).value(&x)
    }

    /// `dV/dx (x)`.
    fn gradient<'py>(&self, py: Python<'py>, x: Vec1<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(to_array(
            py,
            &AnyClf::Rover(self.inner.clone()).gradient(&x)?,
        ))
    }
}
