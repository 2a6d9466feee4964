//! `Footprint` and `HeadingLayers`: a rover's footprint covered by disks,
//! and the margin maps of its heading layers (a `SafetyFilter`'s map).

use lbcbf_dynamics::Rover;
use lbcbf_filter::{FilterSettings, FootprintFilter, ModelError};
use lbcbf_grid::{
    CoverDisk, Footprint as RsFootprint, HeadingLayer, MarginSettings, footprint_layers,
};
use lbcbf_sim::{LoopSettings, Trajectory};
use nalgebra::{Vector2, Vector4};
use pyo3::prelude::*;

use crate::clf::AnyClf;
use crate::dyn_filter::{DynFilter, StepInfo};
use crate::errors::{bad_argument, py_err};
use crate::models::AnyModel;
use crate::world::World;

/// A robot's footprint as a union of disks in its body frame (x forward):
/// `Footprint([(x, y, radius), ...])`, or `Footprint.rectangle(length,
/// width, disks=3)` (equal disks along the length).
#[pyclass(frozen, module = "lbcbf")]
#[derive(Debug, Clone)]
pub struct Footprint {
    /// The footprint.
    pub inner: RsFootprint,
}

#[pymethods]
impl Footprint {
    /// The cover `disks`, each `(x, y, radius)` in the body frame.
    #[new]
    fn new(disks: Vec<(f64, f64, f64)>) -> PyResult<Self> {
        let disks = disks
            .into_iter()
            .map(|(x, y, radius)| CoverDisk {
                offset: [x, y],
                radius,
            })
            .collect();
        Ok(Self {
            inner: RsFootprint::new(disks).map_err(py_err)?,
        })
    }

    /// A `length x width` rectangle centred on the reference point,
    /// covered by `disks` equal disks along its length.
    #[staticmethod]
    #[pyo3(signature = (length, width, disks = 3))]
    fn rectangle(length: f64, width: f64, disks: usize) -> PyResult<Self> {
        Ok(Self {
            inner: RsFootprint::rectangle(length, width, disks).map_err(py_err)?,
        })
    }

    /// The disks, `(x, y, radius)` each.
    #[getter]
    fn disks(&self) -> Vec<(f64, f64, f64)> {
        self.inner
            .disks()
            .iter()
            .map(|d| (d.offset[0], d.offset[1], d.radius))
            .collect()
    }

    /// The radius of the smallest disk about the reference point holding
    /// every cover disk.
    #[getter]
    fn circumradius(&self) -> f64 {
        self.inner.circumradius()
    }
}

/// The margin maps of a footprint's heading layers: `layers` target
/// headings `2 pi k / layers` of the rover CLF's heading term, each with
/// `W_k(q)` keeping the whole footprint clear in the world's shapes
/// (docs/method.md, *A footprint that is not a disk*). Pass it to
/// `SafetyFilter` in place of a `MarginMap`, with the rover and the same
/// `RoverClf`. The world's own robot radius is not used; worlds from
/// occupancy maps are refused (the layers need the obstacles' shapes).
#[pyclass(frozen, module = "lbcbf")]
#[derive(Debug)]
pub struct HeadingLayers {
    /// The layers.
    pub layers: Vec<HeadingLayer>,
    /// Their footprint.
    pub footprint: RsFootprint,
}

#[pymethods]
impl HeadingLayers {
    /// Builds the layers of `footprint` in `world` for the rover CLF
    /// `clf`, at level `b` on a grid of `spacing`.
    #[new]
    #[pyo3(signature = (world, clf, footprint, b, spacing, *, layers = 16, epsilon = 1e-6))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        world: &World,
        clf: &Bound<'_, PyAny>,
        footprint: &Footprint,
        b: f64,
        spacing: f64,
        layers: usize,
        epsilon: f64,
    ) -> PyResult<Self> {
        let AnyClf::Rover(clf) = AnyClf::extract(clf)? else {
            return Err(bad_argument("HeadingLayers needs a RoverClf"));
        };
        if world.occupancy.is_some() {
            return Err(bad_argument(
                "HeadingLayers needs a world of shapes (World.from_json), not an occupancy map",
            ));
        }
        let settings = MarginSettings {
            b,
            epsilon,
            ..MarginSettings::default()
        };
        let w = &world.inner;
        let fp = footprint.inner.clone();
        let built = py
            .detach(|| footprint_layers(w, &clf, &fp, layers, spacing, settings))
            .map_err(py_err)?;
        Ok(Self {
            layers: built,
            footprint: fp,
        })
    }

    /// The layers' target headings \[rad\].
    #[getter]
    fn headings(&self) -> Vec<f64> {
        self.layers.iter().map(|l| l.heading).collect()
    }

    /// The grid points kept in each layer.
    #[getter]
    fn kept(&self) -> Vec<usize> {
        self.layers.iter().map(|l| l.map.kept()).collect()
    }
}

/// The footprint filter of `layers` for the rover `model` and its CLF
/// `clf` (the CLF the layers were built from, heading aside).
pub fn footprint_filter(
    model: &AnyModel,
    clf: &AnyClf,
    layers: &HeadingLayers,
    settings: FilterSettings,
    model_error: Option<&[f64]>,
) -> PyResult<Box<dyn DynFilter>> {
    let (AnyModel::Rover(rover), AnyClf::Rover(c)) = (model, clf) else {
        return Err(bad_argument(
            "HeadingLayers filter the rover: use Rover and RoverClf",
        ));
    };
    let same = layers.layers.iter().all(|l| {
        let p = l.clf.params();
        (p.a_m, p.mu_v, p.mu_theta) == (c.params().a_m, c.params().mu_v, c.params().mu_theta)
    });
    if !same {
        return Err(bad_argument(
            "the RoverClf differs from the one the HeadingLayers were built for (a_m, mu_v, mu_theta)",
        ));
    }
    let mut f = FootprintFilter::new(
        rover.clone(),
        layers.footprint.clone(),
        layers.layers.clone(),
        settings,
    )
    .map_err(py_err)?;
    if let Some(err) = model_error {
        f.set_model_error(ModelError::new(err).map_err(py_err)?);
    }
    Ok(Box::new(f))
}

impl DynFilter for FootprintFilter<Rover> {
    fn n(&self) -> usize {
        4
    }

    fn m(&self) -> usize {
        2
    }

    fn step(&mut self, t: f64, x: &[f64], u_ref: &[f64], u: &mut [f64]) -> PyResult<StepInfo> {
        if x.len() != 4 || u_ref.len() != 2 || u.len() != 2 {
            return Err(bad_argument("the rover's x has length 4 and u length 2"));
        }
        let out = FootprintFilter::step(
            self,
            t,
            &Vector4::from_column_slice(x),
            &Vector2::from_column_slice(u_ref),
        )
        .map_err(py_err)?;
        let o = out.output;
        u.copy_from_slice(o.u.as_slice());
        Ok(StepInfo {
            status: o.status,
            index: o.index,
            h: o.h_active,
            h_max: o.h_max,
            switched: o.switched || out.layer_switched,
            nu: o.nu,
            guaranteed: o.guaranteed,
            q: [o.q.x, o.q.y],
            layer: Some(out.layer),
        })
    }

    fn reset(&mut self) {
        FootprintFilter::reset(self);
    }

    fn active(&self) -> Option<usize> {
        self.active_layer()
            .and_then(|k| self.layers().get(k))
            .and_then(|f| f.active())
    }

    fn boxed_clone(&self) -> Box<dyn DynFilter> {
        Box::new(self.clone())
    }

    fn parallel(&self) -> bool {
        true
    }

    fn set_scan(&mut self, hits: &[Vector2<f64>], rho: f64) -> PyResult<usize> {
        FootprintFilter::set_scan(self, hits, rho).map_err(py_err)
    }

    fn simulate(
        &mut self,
        _world: &lbcbf_geometry::World,
        _x0: &[f64],
        _u_ref: &[f64],
        _settings: &LoopSettings,
    ) -> PyResult<Trajectory> {
        Err(bad_argument(
            "simulate runs one margin map's filter: step a HeadingLayers filter in your own loop",
        ))
    }
}
