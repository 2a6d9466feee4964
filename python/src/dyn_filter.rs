//! The filter of any model and CLF behind one object-safe trait
//! ([`DynFilter`]), and the concrete filter of a model, a CLF and a map.

use crate::clf::{AnyClf, quadratic};
use crate::errors::{bad_argument, py_err};
use crate::models::AnyModel;
use crate::user_model::{Fixed, USER_DIMS, for_user_dims};
use crate::world::MarginMap;
use lbcbf_dynamics::{CartPole, ControlAffine, PlanarMultirotor, Rover};
use lbcbf_filter::{FilterBuilder, FilterSettings, FilterStatus, SwitchingFilter};
use lbcbf_lyapunov::Clf;
use lbcbf_sim::{LoopSettings, Trajectory};
use nalgebra::{SVector, Vector2};
use pyo3::prelude::*;
use std::fmt::Debug;

/// What one step reports besides `u`.
#[derive(Debug, Clone, Copy)]
pub struct StepInfo {
    pub(crate) status: FilterStatus,
    pub(crate) index: usize,
    pub(crate) h: f64,
    pub(crate) h_max: Option<f64>,
    pub(crate) switched: bool,
    pub(crate) nu: f64,
    pub(crate) guaranteed: bool,
    pub(crate) q: [f64; 2],
    /// The heading layer (a footprint's filter; `None`: one margin map).
    pub(crate) layer: Option<usize>,
}

/// The errors a model's evaluation left behind (only user models have any).
pub trait ModelErrors {
    /// The first error since the last call, if any.
    fn take_error(&self) -> Option<PyErr> {
        None
    }
    /// Whether the model may be evaluated off the interpreter, in parallel.
    fn parallel(&self) -> bool {
        true
    }
}
impl ModelErrors for PlanarMultirotor {}
impl ModelErrors for CartPole {}
impl ModelErrors for Rover {}
impl<const N: usize, const M: usize> ModelErrors for Fixed<N, M> {
    fn take_error(&self) -> Option<PyErr> {
        Fixed::take_error(self)
    }
    fn parallel(&self) -> bool {
        false
    }
}

/// A filter of any model and CLF, through slices.
pub trait DynFilter: Send + Sync + Debug {
    /// State dimension.
    fn n(&self) -> usize;
    /// Input dimension.
    fn m(&self) -> usize;
    /// One step; writes the input into `u` (length `m`).
    fn step(&mut self, t: f64, x: &[f64], u_ref: &[f64], u: &mut [f64]) -> PyResult<StepInfo>;
    /// Forgets the active index, the clock and the pending commands.
    fn reset(&mut self);
    /// The active index.
    fn active(&self) -> Option<usize>;
    /// A copy.
    fn boxed_clone(&self) -> Box<dyn DynFilter>;
    /// Whether steps may run in parallel off the interpreter.
    fn parallel(&self) -> bool;
    /// Replaces the margin map's scan layer (`MarginMap::set_scan`).
    fn set_scan(&mut self, hits: &[Vector2<f64>], rho: f64) -> PyResult<usize>;
    /// The Rust closed loop with a constant reference (lbcbf-sim).
    fn simulate(
        &mut self,
        world: &lbcbf_geometry::World,
        x0: &[f64],
        u_ref: &[f64],
        settings: &LoopSettings,
    ) -> PyResult<Trajectory>;
}

impl<S, C, const N: usize, const M: usize> DynFilter for SwitchingFilter<S, C, N, M>
where
    S: ControlAffine<N, M> + ModelErrors + Clone + Send + Sync + Debug + 'static,
    C: Clf<N> + Clone + Send + Sync + Debug + 'static,
{
    fn n(&self) -> usize {
        N
    }

    fn m(&self) -> usize {
        M
    }

    #[inline]
    fn step(&mut self, t: f64, x: &[f64], u_ref: &[f64], u: &mut [f64]) -> PyResult<StepInfo> {
        let out = self.step_slice(t, x, u_ref);
        if let Some(e) = self.model().take_error() {
            return Err(e);
        }
        let out = out.map_err(py_err)?;
        u.copy_from_slice(out.u.as_slice());
        Ok(StepInfo {
            status: out.status,
            index: out.index,
            h: out.h_active,
            h_max: out.h_max,
            switched: out.switched,
            nu: out.nu,
            guaranteed: out.guaranteed,
            q: [out.q.x, out.q.y],
            layer: None,
        })
    }

    fn reset(&mut self) {
        SwitchingFilter::reset(self);
    }

    fn active(&self) -> Option<usize> {
        SwitchingFilter::active(self)
    }

    fn boxed_clone(&self) -> Box<dyn DynFilter> {
        Box::new(self.clone())
    }

    fn parallel(&self) -> bool {
        self.model().parallel()
    }

    fn set_scan(&mut self, hits: &[Vector2<f64>], rho: f64) -> PyResult<usize> {
        self.map_mut().set_scan(hits, rho).map_err(py_err)
    }

    fn simulate(
        &mut self,
        world: &lbcbf_geometry::World,
        x0: &[f64],
        u_ref: &[f64],
        settings: &LoopSettings,
    ) -> PyResult<Trajectory> {
        if x0.len() != N || u_ref.len() != M {
            return Err(bad_argument(format!(
                "x0 must have length {N} and u_ref length {M}"
            )));
        }
        let model = self.model().clone();
        let x0 = SVector::<f64, N>::from_column_slice(x0);
        let r = SVector::<f64, M>::from_column_slice(u_ref);
        let mut reference = move |_t: f64, _x: &SVector<f64, N>| r;
        let mut world = world.clone();
        let traj = lbcbf_sim::simulate(
            &model,
            Some(self),
            &mut reference,
            &mut world,
            &x0,
            settings,
            None,
        );
        if let Some(e) = model.take_error() {
            return Err(e);
        }
        traj.map_err(py_err)
    }
}

fn built<S, C, const N: usize, const M: usize>(
    model: S,
    clf: C,
    map: &MarginMap,
    settings: FilterSettings,
    model_error: Option<&[f64]>,
) -> PyResult<Box<dyn DynFilter>>
where
    S: ControlAffine<N, M> + ModelErrors + Clone + Send + Sync + Debug + 'static,
    C: Clf<N> + Clone + Send + Sync + Debug + 'static,
{
    let mut builder = FilterBuilder::new(model, clf).settings(settings);
    if let Some(err) = model_error {
        builder = builder.model_error(err);
    }
    let f: SwitchingFilter<S, C, N, M> = builder.build_on_map(map.inner.clone()).map_err(py_err)?;
    Ok(Box::new(f))
}

fn mismatch(model: &AnyModel, clf: &AnyClf) -> PyErr {
    bad_argument(format!(
        "no filter for this model and CLF: {} with a CLF of dimension {} (use LqrClf(model, Q, R) \
         for the multirotor, the cart-pole and user models, RoverClf for the rover)",
        match model {
            AnyModel::Multirotor(_) => "Multirotor".to_string(),
            AnyModel::CartPole(_) => "CartPole".to_string(),
            AnyModel::Rover(_) => "Rover".to_string(),
            AnyModel::User(u) => format!("Model(n={}, m={})", u.n, u.m),
        },
        clf.n()
    ))
}

/// The concrete filter of a model, a CLF and a map.
pub(crate) fn build(
    model: &AnyModel,
    clf: &AnyClf,
    map: &MarginMap,
    settings: FilterSettings,
    model_error: Option<&[f64]>,
) -> PyResult<Box<dyn DynFilter>> {
    let e = model_error;
    match (model, clf) {
        (AnyModel::Multirotor(m), AnyClf::Q6(c)) => built(m.clone(), c.clone(), map, settings, e),
        (AnyModel::CartPole(m), AnyClf::Q4(c)) => built(m.clone(), c.clone(), map, settings, e),
        (AnyModel::Rover(m), AnyClf::Rover(c)) => built(m.clone(), c.clone(), map, settings, e),
        (AnyModel::User(u), clf) => {
            if settings.timing.is_sampled() {
                return Err(bad_argument(
                    "sampled timing (period > 0) needs interval bounds of the model: use a built-in model",
                ));
            }
            for_user_dims!(
                u.n,
                u.m,
                |N, M| {
                    let fixed = u.fixed::<N, M>()?;
                    match quadratic::<N>(clf) {
                        Some(c) => built(fixed, c, map, settings, e),
                        None => Err(mismatch(model, clf)),
                    }
                },
                Err(bad_argument(format!("user models support {USER_DIMS}")))
            )
        }
        _ => Err(mismatch(model, clf)),
    }
}
