//! The models: `Multirotor`, `CartPole`, `Rover` (the paper's, in Rust) and
//! `Model` (a user model from Python callables, for prototyping).

use lbcbf_dynamics::{
    CartPole as RsCartPole, CartPoleParams, ControlAffine, MultirotorParams, PlanarMultirotor,
    Rover as RsRover, RoverParams,
};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use crate::convert::{Vec1, to_array, to_array2, vector};
use crate::errors::{bad_argument, py_err};
use crate::user_model::{Model, UserModel};

/// The methods every built-in model has, for the Rust model in `self.inner`.
macro_rules! model_class {
    ($ty:ident, $n:literal, $m:literal, { $($extra:tt)* }) => {
        #[pymethods]
        impl $ty {
            $($extra)*

            /// The drift `f(x)` (length `n`).
            fn f<'py>(&self, py: Python<'py>, x: Vec1<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
                let x = vector::<$n>("x", &x)?;
                Ok(to_array(py, self.inner.drift(&x).as_slice()))
            }

            /// The input matrix `g(x)` (shape `(n, m)`).
            fn g<'py>(&self, py: Python<'py>, x: Vec1<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
                let x = vector::<$n>("x", &x)?;
                to_array2(py, &self.inner.input_matrix(&x))
            }

            /// `xdot = f(x) + g(x) u`.
            fn dynamics<'py>(
                &self,
                py: Python<'py>,
                x: Vec1<'py>,
                u: Vec1<'py>,
            ) -> PyResult<Bound<'py, PyArray1<f64>>> {
                let x = vector::<$n>("x", &x)?;
                let u = vector::<$m>("u", &u)?;
                Ok(to_array(py, self.inner.dynamics(&x, &u).as_slice()))
            }

            /// The lower input bounds (`U` is a box).
            #[getter]
            fn u_min<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
                let (lo, _) = self.inner.input_set().bounds().ok_or_else(|| bad_argument("U is not a box"))?;
                Ok(to_array(py, lo.as_slice()))
            }

            /// The upper input bounds.
            #[getter]
            fn u_max<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
                let (_, hi) = self.inner.input_set().bounds().ok_or_else(|| bad_argument("U is not a box"))?;
                Ok(to_array(py, hi.as_slice()))
            }

            /// The equilibrium input `u_eq` (`f(0) + g(0) u_eq = 0`).
            #[getter]
            fn u_eq<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
                to_array(py, self.inner.equilibrium_input().as_slice())
            }

            /// The state dimension `n`.
            #[getter]
            fn n(&self) -> usize {
                $n
            }

            /// The input dimension `m`.
            #[getter]
            fn m(&self) -> usize {
                $m
            }

            /// Which state coordinates are positions (the embedding `E`).
            #[getter]
            fn positions(&self) -> Vec<usize> {
                self.inner.embedding().indices().to_vec()
            }

            /// The model's name.
            #[getter]
            fn name(&self) -> &'static str {
                self.inner.name()
            }

            fn __repr__(&self) -> String {
                format!("{:?}", self.inner)
            }
        }
    };
}

/// The planar multirotor (paper (18)): `x = [px, vx, py, vy, theta, omega]`,
/// `u = [f1, f2]` in `[0, thrust_max]^2`.
#[pyclass(frozen, module = "lbcbf")]
#[derive(Debug, Clone)]
pub struct Multirotor {
    /// The Rust model.
    pub inner: PlanarMultirotor,
}

model_class!(Multirotor, 6, 2, {
    /// The paper's parameters by default.
    #[new]
    #[pyo3(signature = (*, gravity = 2.0, torque_gain = 1.0, thrust_max = 2.0))]
    fn new(gravity: f64, torque_gain: f64, thrust_max: f64) -> PyResult<Self> {
        let params = MultirotorParams {
            gravity,
            torque_gain,
            thrust_max,
        };
        Ok(Self {
            inner: PlanarMultirotor::new(params).map_err(py_err)?,
        })
    }
});

/// The cart-pole (paper (24)): `x = [p, theta, v, omega]`, `u` the force in
/// `[-f_m, f_m]`.
#[pyclass(frozen, module = "lbcbf", name = "CartPole")]
#[derive(Debug, Clone)]
pub struct CartPole {
    /// The Rust model.
    pub inner: RsCartPole,
}

model_class!(CartPole, 4, 1, {
    /// The paper's parameters (Table I) by default.
    #[new]
    #[pyo3(signature = (*, m1 = 0.3, m2 = 0.1, l = 0.5, g = 9.81, f_m = 2.0))]
    fn new(m1: f64, m2: f64, l: f64, g: f64, f_m: f64) -> PyResult<Self> {
        let params = CartPoleParams { m1, m2, l, g, f_m };
        Ok(Self {
            inner: RsCartPole::new(params).map_err(py_err)?,
        })
    }
});

/// The ground rover (paper (25)): `x = [px, py, v, theta]`,
/// `u = [a, omega]` in `[-a_m, a_m] x [-omega_m, omega_m]`.
#[pyclass(frozen, module = "lbcbf", name = "Rover")]
#[derive(Debug, Clone)]
pub struct Rover {
    /// The Rust model.
    pub inner: RsRover,
}

model_class!(Rover, 4, 2, {
    /// The simulation values `a_m = 1`, `omega_m = 1` by default;
    /// `Rover.hardware()` gives the TurtleBot's.
    #[new]
    #[pyo3(signature = (*, a_m = 1.0, omega_m = 1.0))]
    fn new(a_m: f64, omega_m: f64) -> PyResult<Self> {
        Ok(Self {
            inner: RsRover::new(RoverParams { a_m, omega_m }).map_err(py_err)?,
        })
    }

    /// The hardware values (paper V-D, TurtleBot 3): `a_m = 0.18`,
    /// `omega_m = 1.4`.
    #[staticmethod]
    fn hardware() -> PyResult<Self> {
        Ok(Self {
            inner: RsRover::new(RoverParams::HARDWARE).map_err(py_err)?,
        })
    }

    /// `a_m`.
    #[getter]
    fn a_m(&self) -> f64 {
        self.inner.params().a_m
    }

    /// `omega_m`.
    #[getter]
    fn omega_m(&self) -> f64 {
        self.inner.params().omega_m
    }
});

/// Any model a CLF or a filter can be built for.
#[derive(Debug, Clone)]
pub enum AnyModel {
    /// [`Multirotor`].
    Multirotor(PlanarMultirotor),
    /// [`CartPole`].
    CartPole(RsCartPole),
    /// [`Rover`].
    Rover(RsRover),
    /// [`Model`].
    User(UserModel),
}

impl AnyModel {
    /// The model behind a Python object.
    pub fn extract(obj: &Bound<'_, PyAny>) -> PyResult<Self> {
        if let Ok(m) = obj.cast::<Multirotor>() {
            return Ok(Self::Multirotor(m.get().inner.clone()));
        }
        if let Ok(m) = obj.cast::<CartPole>() {
            return Ok(Self::CartPole(m.get().inner.clone()));
        }
        if let Ok(m) = obj.cast::<Rover>() {
            return Ok(Self::Rover(m.get().inner.clone()));
        }
        if let Ok(m) = obj.cast::<Model>() {
            return Ok(Self::User(m.get().inner.clone()));
        }
        Err(bad_argument(format!(
            "expected a model (lbcbf.Multirotor, CartPole, Rover or Model), got {}",
            obj.get_type().name()?
        )))
    }
}
