//! `certify`: the region-of-attraction certificate (paper (20)) with its
//! outcome.

use lbcbf_dynamics::ControlAffine;
use lbcbf_lyapunov::{
    CareSettings, Certificate, QuadraticClf, RoaSettings, certify_box, certify_quadratic,
};
use nalgebra::SMatrix;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::clf::{LqrClf, RoverClf};
use crate::errors::{bad_argument, py_err};
use crate::models::AnyModel;

fn quadratic<S, const N: usize, const M: usize>(
    model: &S,
    clf: &LqrClf,
    b: f64,
    settings: &RoaSettings,
) -> PyResult<Certificate>
where
    S: ControlAffine<N, M> + Sync,
{
    let q = SMatrix::<f64, N, N>::from_column_slice(&clf.weights.0);
    let r = SMatrix::<f64, M, M>::from_column_slice(&clf.weights.1);
    let (v, care) =
        QuadraticClf::from_lqr(model, &q, &r, &CareSettings::default()).map_err(py_err)?;
    certify_quadratic(model, &v, &care, b, settings).map_err(py_err)
}

/// Certifies the CLF's domain: for an `LqrClf`, that `min_u Vdot <= 0` on
/// the level set `{V <= b}` (the shell argument with interval arithmetic);
/// for the rover's `RoverClf`, on the state box `box = (lo, hi)` (`b` is
/// not used). Runs off the interpreter on every core. Returns a dict with
/// `outcome` (`"certified"`, `"counterexample"` or `"inconclusive"`) and
/// its values (`b`, `rho`, `boxes`, `max_upper_bound`, `elapsed`; `x`,
/// `value`, `v` for a counterexample; `unresolved` when inconclusive).
#[pyfunction]
#[pyo3(signature = (model, clf, b, *, max_boxes = 20_000_000, time_budget = 300.0, r#box = None))]
#[allow(clippy::type_complexity)]
pub fn certify<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyAny>,
    clf: &Bound<'py, PyAny>,
    b: f64,
    max_boxes: usize,
    time_budget: f64,
    r#box: Option<([f64; 4], [f64; 4])>,
) -> PyResult<Bound<'py, PyDict>> {
    let settings = RoaSettings {
        max_boxes,
        time_budget,
        ..RoaSettings::default()
    };
    let model = AnyModel::extract(model)?;
    let cert = if let Ok(c) = clf.cast::<LqrClf>() {
        let c = c.get();
        match &model {
            AnyModel::Multirotor(m) => py.detach(|| quadratic(m, c, b, &settings))?,
            AnyModel::CartPole(m) => py.detach(|| quadratic(m, c, b, &settings))?,
            _ => {
                return Err(bad_argument(
                    "certify: an LqrClf certificate needs the Multirotor or the CartPole",
                ));
            }
        }
    } else if let Ok(c) = clf.cast::<RoverClf>() {
        let AnyModel::Rover(m) = &model else {
            return Err(bad_argument(
                "certify: a RoverClf certificate needs the Rover",
            ));
        };
        let Some((lo, hi)) = r#box else {
            return Err(bad_argument(
                "certify: the rover's certificate is over a state box: pass box=(lo, hi)",
            ));
        };
        let v = &c.get().inner;
        py.detach(|| certify_box(m, v, lo, hi, &settings))
            .map_err(py_err)?
    } else {
        return Err(bad_argument("certify: expected an LqrClf or a RoverClf"));
    };
    let d = PyDict::new(py);
    match cert {
        Certificate::Certified {
            b,
            rho,
            boxes,
            max_upper_bound,
            elapsed,
        } => {
            d.set_item("outcome", "certified")?;
            d.set_item("b", b)?;
            d.set_item("rho", rho)?;
            d.set_item("boxes", boxes)?;
            d.set_item("max_upper_bound", max_upper_bound)?;
            d.set_item("elapsed", elapsed)?;
        }
        Certificate::Counterexample { x, value, v } => {
            d.set_item("outcome", "counterexample")?;
            d.set_item("x", x)?;
            d.set_item("value", value)?;
            d.set_item("v", v)?;
        }
        Certificate::Inconclusive {
            b,
            unresolved,
            boxes,
            elapsed,
        } => {
            d.set_item("outcome", "inconclusive")?;
            d.set_item("b", b)?;
            d.set_item("unresolved", unresolved)?;
            d.set_item("boxes", boxes)?;
            d.set_item("elapsed", elapsed)?;
        }
    }
    Ok(d)
}
