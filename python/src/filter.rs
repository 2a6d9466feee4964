//! `SafetyFilter`: the switching multi-CBF filter, one `step` per control
//! tick, and `step_batch` over many independent states on every core.

use std::fmt::Debug;

use lbcbf_filter::{
    Fallback, FilterSettings, FilterStatus, LinearAlpha, Selection, TimingSettings,
};
use lbcbf_sim::{LoopMode, LoopSettings};
use nalgebra::Vector2;
use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;

use crate::clf::AnyClf;
use crate::convert::{Mat2, Vec1, fill, to_array};
use crate::dyn_filter::{DynFilter, build};
use crate::errors::bad_argument;
use crate::footprint::{HeadingLayers, footprint_filter};
use crate::models::AnyModel;
use crate::world::{MarginMap, World};

fn status_name(s: FilterStatus) -> &'static str {
    match s {
        FilterStatus::Nominal => "nominal",
        FilterStatus::Modified => "modified",
        FilterStatus::Fallback => "fallback",
    }
}

fn status_code(s: FilterStatus) -> i8 {
    match s {
        FilterStatus::Nominal => 0,
        FilterStatus::Modified => 1,
        FilterStatus::Fallback => 2,
    }
}

fn selection(name: &str, eta: f64, window: usize) -> PyResult<Selection> {
    match name {
        "max_h" => Ok(Selection::MaxH),
        "hysteresis" => Ok(Selection::Hysteresis { eta }),
        "least_intervention" => Ok(Selection::LeastIntervention { window }),
        other => Err(bad_argument(format!(
            "selection = {other:?}: expected \"max_h\", \"hysteresis\" or \"least_intervention\""
        ))),
    }
}

fn fallback(name: &str) -> PyResult<Fallback> {
    match name {
        "ascent" => Ok(Fallback::Ascent),
        "brake" => Ok(Fallback::Brake),
        other => Err(bad_argument(format!(
            "fallback = {other:?}: expected \"ascent\" or \"brake\""
        ))),
    }
}

/// The largest state and input dimensions (stack buffers of `step`).
const MAX_N: usize = 8;
const MAX_M: usize = 3;

/// The switching multi-CBF safety filter (paper (10)): at each call the
/// CBF-QP `min |u - u_ref|^2` s.t. `hdot_j + gamma h_j >= 0`, `u in U`,
/// for the active CBF `h_j(x) = W(q_j) - V(x - E q_j)`.
///
/// `selection`: `"max_h"` (the paper's), `"hysteresis"` (keeps `j` while
/// the best beats it by less than `eta`) or `"least_intervention"`
/// (`window`). `period`, `delay`, `lag`, `slew` set the controller's
/// timing (the sampled-data guarantee; built-in models only);
/// `lookahead` the braking look-ahead's horizon in seconds (an input is
/// kept only if braking after its period keeps `h >= 0` that long on the
/// model; the rover only; `0`: none).
/// `model_error`: a bound on `|xdot - f(x) - g(x) u|` per state component
/// (one value per state; the rows are tightened so that `h` stays
/// nonnegative for every plant within it). `fallback`: what is applied
/// when no input meets the condition, `"ascent"` (the paper's: maximise
/// `hdot_j`) or `"brake"` (the model's braking input; the rover only).
#[pyclass(module = "lbcbf")]
#[derive(Debug)]
pub struct SafetyFilter {
    inner: Box<dyn DynFilter>,
    /// One copy per thread for `step_batch` (made at its first call).
    workers: Vec<Box<dyn DynFilter>>,
    n: usize,
    m: usize,
}

#[pymethods]
impl SafetyFilter {
    #[new]
    #[pyo3(signature = (model, clf, margin_map, gamma = 1.0, delta_t = 0.0, selection = "max_h", *, eta = 0.0, window = 2, period = 0.0, delay = 0.0, lag = 0.0, slew = 0.0, lookahead = 0.0, model_error = None, fallback = "ascent"))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        model: &Bound<'_, PyAny>,
        clf: &Bound<'_, PyAny>,
        margin_map: &Bound<'_, PyAny>,
        gamma: f64,
        delta_t: f64,
        selection: &str,
        eta: f64,
        window: usize,
        period: f64,
        delay: f64,
        lag: f64,
        slew: f64,
        lookahead: f64,
        model_error: Option<Vec<f64>>,
        fallback: &str,
    ) -> PyResult<Self> {
        let model = AnyModel::extract(model)?;
        let clf = AnyClf::extract(clf)?;
        let settings = FilterSettings {
            alpha: LinearAlpha { gamma },
            delta_t,
            selection: self::selection(selection, eta, window)?,
            timing: TimingSettings {
                period,
                delay,
                lag,
                slew,
                lookahead,
                ..TimingSettings::CONTINUOUS
            },
            fallback: self::fallback(fallback)?,
            ..FilterSettings::default()
        };
        let err = model_error.as_deref();
        let inner = if let Ok(layers) = margin_map.cast::<HeadingLayers>() {
            footprint_filter(&model, &clf, layers.get(), settings, err)?
        } else {
            let map = margin_map.extract::<PyRef<'_, MarginMap>>()?;
            build(&model, &clf, &map, settings, err)?
        };
        let (n, m) = (inner.n(), inner.m());
        Ok(Self {
            inner,
            workers: Vec::new(),
            n,
            m,
        })
    }

    /// One filter step at time `t` (non-decreasing between calls) for the
    /// state `x` and the reference `u_ref`. Returns `(u, info)`: `u` is
    /// always inside `U`; `info` has `status` (`"nominal"`, `"modified"`,
    /// `"fallback"`), `index` (the active grid index), `h` (`h_j`),
    /// `h_max` (`max_q h_q`, or `None` when not re-evaluated), `switched`,
    /// `nu` (the sampled-data tightening), `guaranteed` and `q`.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        x: Vec1<'py>,
        u_ref: Vec1<'py>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyDict>)> {
        let mut xb = [0.0; MAX_N];
        let mut rb = [0.0; MAX_M];
        let mut ub = [0.0; MAX_M];
        let (n, m) = (self.n, self.m);
        fill("x", &x, &mut xb[..n])?;
        fill("u_ref", &u_ref, &mut rb[..m])?;
        let info = self.inner.step(t, &xb[..n], &rb[..m], &mut ub[..m])?;
        let d = PyDict::new(py);
        d.set_item("status", status_name(info.status))?;
        d.set_item("index", info.index)?;
        d.set_item("h", info.h)?;
        d.set_item("h_max", info.h_max)?;
        d.set_item("switched", info.switched)?;
        d.set_item("nu", info.nu)?;
        d.set_item("guaranteed", info.guaranteed)?;
        d.set_item("q", (info.q[0], info.q[1]))?;
        d.set_item("layer", info.layer)?;
        Ok((to_array(py, &ub[..m]), d))
    }

    /// The filter applied to each row of `X` (shape `(k, n)`) with the
    /// reference in the same row of `U_ref` (shape `(k, m)`), every row as
    /// the first call of a freshly reset filter at time `t` (rows are
    /// independent; this filter's own state is untouched). Releases the
    /// interpreter and runs on every core (user models: serially).
    /// Returns `U` (shape `(k, m)`), or `(U, info)` with `return_info=True`
    /// (`info`: arrays `status` (0 nominal, 1 modified, 2 fallback),
    /// `index` and `h`). A row that fails (non-finite, outside `C`) raises
    /// its error, naming the row; with `errors="nan"` it gets `NaN` inputs,
    /// status `-1`, index `-1` and `h = NaN` instead (for batches that may
    /// hold states outside `C`).
    #[pyo3(signature = (t, X, U_ref, return_info = false, errors = "raise"))]
    #[allow(non_snake_case)]
    fn step_batch<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        X: Mat2<'py>,
        U_ref: Mat2<'py>,
        return_info: bool,
        errors: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (n, m) = (self.n, self.m);
        let keep_going = match errors {
            "raise" => false,
            "nan" => true,
            other => {
                return Err(bad_argument(format!(
                    "errors = {other:?}: expected \"raise\" or \"nan\""
                )));
            }
        };
        let xs = X.as_array();
        let rs = U_ref.as_array();
        let k = xs.shape()[0];
        if xs.shape() != [k, n] || rs.shape() != [k, m] {
            return Err(bad_argument(format!(
                "step_batch: X must have shape (k, {n}) and U_ref (k, {m}); got {:?} and {:?}",
                xs.shape(),
                rs.shape()
            )));
        }
        // numpy's row-major order: Fortran-ordered or strided input is copied
        let xv: Vec<f64>;
        let xs: &[f64] = match X.as_slice().ok().filter(|_| X.is_c_contiguous()) {
            Some(s) => s,
            None => {
                xv = xs.iter().copied().collect();
                &xv
            }
        };
        let rv: Vec<f64>;
        let rs: &[f64] = match U_ref.as_slice().ok().filter(|_| U_ref.is_c_contiguous()) {
            Some(s) => s,
            None => {
                rv = rs.iter().copied().collect();
                &rv
            }
        };
        let mut u = vec![0.0; k * m];
        let mut status = vec![0i8; k];
        let mut index = vec![0i64; k];
        let mut h = vec![0.0; k];
        let threads = if self.inner.parallel() {
            rayon::current_num_threads().max(1)
        } else {
            1
        };
        while self.workers.len() < threads {
            self.workers.push(self.inner.boxed_clone());
        }
        let result = if self.inner.parallel() {
            // small batches stay on this thread (waking the pool costs more)
            let parts = if k < 256 { 1 } else { threads };
            let rows = k.div_ceil(parts).max(1);
            let workers = &mut self.workers[..parts];
            py.detach(|| {
                let chunks = workers
                    .par_iter_mut()
                    .zip(xs.par_chunks(rows * n))
                    .zip(rs.par_chunks(rows * m))
                    .zip(u.par_chunks_mut(rows * m))
                    .zip(status.par_chunks_mut(rows))
                    .zip(index.par_chunks_mut(rows))
                    .zip(h.par_chunks_mut(rows))
                    .enumerate();
                chunks
                    .map(|(c, ((((((w, x), r), u), s), ix), hh))| {
                        rows_of(
                            w.as_mut(),
                            t,
                            c * rows,
                            keep_going,
                            (n, m),
                            (x, r, u),
                            (s, ix, hh),
                        )
                    })
                    .collect::<Vec<_>>()
                    .into_iter()
                    .find_map(Result::err)
                    .map_or(Ok(()), Err)
            })
        } else {
            // user models call into Python: serially, holding the interpreter
            rows_of(
                self.workers[0].as_mut(),
                t,
                0,
                keep_going,
                (n, m),
                (xs, rs, &mut u),
                (&mut status, &mut index, &mut h),
            )
        };
        if let Err((row, e)) = result {
            let ty = e.get_type(py);
            let msg = format!("row {row}: {}", e.value(py));
            return Err(PyErr::from_type(ty, msg));
        }
        let u = numpy::PyArray1::from_vec(py, u).reshape([k, m])?;
        if return_info {
            let d = PyDict::new(py);
            d.set_item("status", PyArray1::from_vec(py, status))?;
            d.set_item("index", PyArray1::from_vec(py, index))?;
            d.set_item("h", PyArray1::from_vec(py, h))?;
            Ok((u, d).into_pyobject(py)?.into_any())
        } else {
            Ok(u.into_any())
        }
    }

    /// Replaces the range-sensor layer of the filter's margin map with the
    /// scan returns `hits` (a `(k, 2)` array of world points [m]), each a
    /// disk of radius `rho` [m] (the bound of the range noise). `W(q)` drops
    /// near the returns; only the grid points within reach of the old and
    /// the new returns are recomputed, and the call returns how many. Pass
    /// the returns the map does not explain (its cells are in `W(q)`
    /// already): people, things moved since the map was made. An empty
    /// `(0, 2)` array clears the layer.
    fn set_scan(&mut self, hits: Mat2<'_>, rho: f64) -> PyResult<usize> {
        let a = hits.as_array();
        if a.ncols() != 2 {
            return Err(bad_argument(format!(
                "hits: expected an array of shape (k, 2), got {:?}",
                a.shape()
            )));
        }
        let points: Vec<Vector2<f64>> = a
            .rows()
            .into_iter()
            .map(|r| Vector2::new(r[0], r[1]))
            .collect();
        // the batch workers are copies of the map before the scan
        self.workers.clear();
        self.inner.set_scan(&points, rho)
    }

    /// Forgets the active index, the clock and the pending commands (the
    /// next call is a first call again).
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// The active grid index (`None` before the first step).
    #[getter]
    fn active(&self) -> Option<usize> {
        self.inner.active()
    }

    /// The state dimension.
    #[getter]
    fn n(&self) -> usize {
        self.n
    }

    /// The input dimension.
    #[getter]
    fn m(&self) -> usize {
        self.m
    }

    /// The crates' own closed loop (lbcbf-sim, Dormand–Prince plant) from
    /// `x0` with the constant reference `u_ref` over `horizon` seconds:
    /// continuous (the filter inside the right-hand side) or, with
    /// `rate_hz`, a zero-order hold at that rate. Resets the filter first.
    /// Returns a dict of arrays `t`, `x`, `u`, `h` and the run's
    /// `collision_time` and `dense_min_h` (`min h` between samples too).
    #[pyo3(signature = (world, x0, u_ref, horizon, rate_hz = None, rtol = 1e-9, atol = 1e-9))]
    #[allow(clippy::too_many_arguments)]
    fn simulate<'py>(
        &mut self,
        py: Python<'py>,
        world: &World,
        x0: Vec1<'py>,
        u_ref: Vec1<'py>,
        horizon: f64,
        rate_hz: Option<f64>,
        rtol: f64,
        atol: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let mut x = vec![0.0; self.n];
        let mut r = vec![0.0; self.m];
        fill("x0", &x0, &mut x)?;
        fill("u_ref", &u_ref, &mut r)?;
        let mut settings = LoopSettings {
            mode: match rate_hz {
                Some(rate_hz) => LoopMode::SampledData { rate_hz },
                None => LoopMode::Continuous {
                    reference_hold: horizon.max(1e-3),
                },
            },
            horizon,
            record_dt: 0.0,
            stop_on_collision: false,
            ..LoopSettings::default()
        };
        settings.integrator.rtol = rtol;
        settings.integrator.atol = atol;
        self.inner.reset();
        let traj = if self.inner.parallel() {
            let (inner, w) = (&mut self.inner, &world.inner);
            py.detach(|| inner.simulate(w, &x, &r, &settings))?
        } else {
            self.inner.simulate(&world.inner, &x, &r, &settings)?
        };
        let k = traj.samples.len();
        let t: Vec<f64> = traj.samples.iter().map(|s| s.t).collect();
        let xs: Vec<f64> = traj
            .samples
            .iter()
            .flat_map(|s| s.x.iter().copied())
            .collect();
        let us: Vec<f64> = traj
            .samples
            .iter()
            .flat_map(|s| s.u.iter().copied())
            .collect();
        let hs: Vec<f64> = traj.samples.iter().map(|s| s.h_max).collect();
        let d = PyDict::new(py);
        d.set_item("t", PyArray1::from_vec(py, t))?;
        d.set_item("x", PyArray1::from_vec(py, xs).reshape([k, self.n])?)?;
        d.set_item("u", PyArray1::from_vec(py, us).reshape([k, self.m])?)?;
        d.set_item("h", PyArray1::from_vec(py, hs))?;
        d.set_item("collision_time", traj.collision_time)?;
        d.set_item("dense_min_h", traj.dense_min_h)?;
        Ok(d)
    }
}

type RowOut<'a> = (&'a mut [i8], &'a mut [i64], &'a mut [f64]);

/// Filters the rows of one chunk on one worker (each row from a reset);
/// with `keep_going` a failed row is marked (NaN, -1) instead of stopping.
fn rows_of(
    w: &mut dyn DynFilter,
    t: f64,
    first_row: usize,
    keep_going: bool,
    (n, m): (usize, usize),
    (x, r, u): (&[f64], &[f64], &mut [f64]),
    (status, index, h): RowOut<'_>,
) -> Result<(), (usize, PyErr)> {
    for (i, ((xr, rr), ur)) in x
        .chunks(n)
        .zip(r.chunks(m))
        .zip(u.chunks_mut(m))
        .enumerate()
    {
        w.reset();
        match w.step(t, xr, rr, ur) {
            Ok(info) => {
                status[i] = status_code(info.status);
                index[i] = info.index as i64;
                h[i] = info.h;
            }
            Err(_) if keep_going => {
                ur.fill(f64::NAN);
                status[i] = -1;
                index[i] = -1;
                h[i] = f64::NAN;
            }
            Err(e) => return Err((first_row + i, e)),
        }
    }
    Ok(())
}
