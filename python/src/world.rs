//! `World` (the crates' JSON world format) and `MarginMap` (the grid `Q`
//! and `W(q)` built for one CLF).

use std::sync::Arc;

use lbcbf_geometry::{Inflation, World as RsWorld};
use lbcbf_grid::{ArgmaxIndex, GridAlignment, MarginMap as RsMarginMap, MarginSettings};
use lbcbf_map::{MapSettings, OccupancyGrid, free_world, margin_map};
use nalgebra::Vector2;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use crate::clf::{AnyClf, with_clf};
use crate::convert::{Vec1, fill, state_for, to_array};
use crate::errors::{bad_argument, py_err};

/// A world: bounds, obstacles and the robot radius, as the crates' JSON
/// format describes it (`World.from_json`).
#[pyclass(frozen, module = "lbcbf")]
#[derive(Debug)]
pub struct World {
    /// The world.
    pub inner: RsWorld,
    /// The occupancy grid it was made from ([`World::from_map`]).
    pub occupancy: Option<Arc<OccupancyGrid>>,
    /// Whether that grid's unknown cells are obstacles.
    pub unknown_is_obstacle: bool,
}

#[pymethods]
impl World {
    /// Parses and validates a world in the crates' JSON format (fields
    /// `bounds_min`, `bounds_max`, `obstacles`, `robot_radius`, optional
    /// `start`, `goal`, `boundary`).
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Self> {
        Ok(Self {
            inner: RsWorld::from_json(text).map_err(py_err)?,
            occupancy: None,
            unknown_is_obstacle: true,
        })
    }

    /// The paper's Section V-A world `index` (1..=4) for `seed` (the
    /// experiments' `RandomGridWorld::multirotor`: 2.5 m squares on a
    /// 20 m x 20 m grid, a start and a goal; `seed = 0` are the worlds of
    /// `cargo xtask experiments`).
    #[staticmethod]
    #[pyo3(signature = (index, seed = 0))]
    fn paper_multirotor(index: u64, seed: u64) -> PyResult<Self> {
        if !(1..=4).contains(&index) {
            return Err(bad_argument(format!(
                "index = {index}: the paper has worlds 1..=4"
            )));
        }
        let world_seed = seed
            .checked_mul(1000)
            .and_then(|s| s.checked_add(index))
            .ok_or_else(|| bad_argument(format!("seed = {seed} is too large")))?;
        Ok(Self {
            inner: lbcbf_geometry::RandomGridWorld::multirotor()
                .generate(world_seed)
                .map_err(py_err)?,
            occupancy: None,
            unknown_is_obstacle: true,
        })
    }

    /// Loads a ROS map_server map (YAML + PGM/PNG; Nav2's classification,
    /// unknown cells obstacles unless `unknown_is_obstacle=False`) for a
    /// robot of radius `robot_radius`. The world is the free cells'
    /// bounding box, walled; a `MarginMap` over it uses the map's cells
    /// (its spacing must be a whole number of map cells). An image of more
    /// than `max_cells` pixels (default 64 M) is refused from its header,
    /// before its pixels are decoded.
    #[staticmethod]
    #[pyo3(signature = (yaml_path, robot_radius, unknown_is_obstacle = true, *, max_cells = OccupancyGrid::MAX_CELLS))]
    fn from_map(
        yaml_path: std::path::PathBuf,
        robot_radius: f64,
        unknown_is_obstacle: bool,
        max_cells: u64,
    ) -> PyResult<Self> {
        let grid = OccupancyGrid::load_capped(&yaml_path, max_cells).map_err(py_err)?;
        let inner = free_world(&grid, robot_radius, unknown_is_obstacle).map_err(py_err)?;
        Ok(Self {
            inner,
            occupancy: Some(Arc::new(grid)),
            unknown_is_obstacle,
        })
    }

    /// The map's `(width, height, resolution)` in cells and metres (`None`
    /// for a JSON world).
    #[getter]
    fn map_shape(&self) -> Option<(usize, usize, f64)> {
        self.occupancy
            .as_ref()
            .map(|g| (g.width(), g.height(), g.resolution()))
    }

    /// The world as JSON.
    fn to_json(&self) -> String {
        self.inner.to_json()
    }

    /// `(bounds_min, bounds_max)`.
    #[getter]
    fn bounds(&self) -> ([f64; 2], [f64; 2]) {
        let (lo, hi) = self.inner.bounds();
        ([lo.x, lo.y], [hi.x, hi.y])
    }

    /// The robot radius.
    #[getter]
    fn robot_radius(&self) -> f64 {
        self.inner.robot_radius()
    }

    /// The number of obstacles.
    #[getter]
    fn n_obstacles(&self) -> usize {
        self.inner.obstacles().len()
    }

    /// The start position, if the world has one.
    #[getter]
    fn start(&self) -> Option<[f64; 2]> {
        self.inner.start().map(|p| [p.x, p.y])
    }

    /// The goal position, if the world has one.
    #[getter]
    fn goal(&self) -> Option<[f64; 2]> {
        self.inner.goal().map(|p| [p.x, p.y])
    }

    /// The distance from the robot disk at `p` to the nearest obstacle or
    /// wall (negative inside).
    fn clearance(&self, p: Vec1<'_>) -> PyResult<f64> {
        let mut v = Vector2::zeros();
        fill("p", &p, v.as_mut_slice())?;
        Ok(self.inner.clearance(&v))
    }

    /// Whether the robot disk at `p` collides.
    fn in_collision(&self, p: Vec1<'_>) -> PyResult<bool> {
        let mut v = Vector2::zeros();
        fill("p", &p, v.as_mut_slice())?;
        Ok(self.inner.in_collision(&v))
    }
}

fn parse<T: Copy>(what: &str, value: &str, options: &[(&str, T)]) -> PyResult<T> {
    options
        .iter()
        .find(|(k, _)| *k == value)
        .map(|(_, v)| *v)
        .ok_or_else(|| {
            let names: Vec<&str> = options.iter().map(|(k, _)| *k).collect();
            bad_argument(format!("{what} = {value:?}: expected one of {names:?}"))
        })
}

/// The margin map: the grid `Q` of spacing `spacing` over the world and
/// `W(q) = min{b, phi(dist(q, inflated obstacles))} - epsilon` (paper
/// (16), (21)) for the CLF `clf`; points with `W <= 0` are dropped.
#[pyclass(module = "lbcbf")]
#[derive(Debug)]
pub struct MarginMap {
    /// The map.
    pub inner: RsMarginMap,
    /// The CLF it was built for.
    pub clf: AnyClf,
}

#[pymethods]
impl MarginMap {
    /// Builds `W(q)`. `inflation`: `"exact"` (the Minkowski sum, default) or
    /// `"inf_norm_box"` (the paper's (22)); `alignment`: `"cell_centers"`
    /// (default) or `"nodes"`; `argmax_index`: `"hull"` (default) or
    /// `"branch_and_bound"`.
    #[new]
    #[pyo3(signature = (world, clf, b, spacing, *, epsilon = 1e-6, inflation = "exact", alignment = "cell_centers", argmax_index = "hull"))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        world: &World,
        clf: &Bound<'_, PyAny>,
        b: f64,
        spacing: f64,
        epsilon: f64,
        inflation: &str,
        alignment: &str,
        argmax_index: &str,
    ) -> PyResult<Self> {
        let clf = AnyClf::extract(clf)?;
        let settings = MarginSettings {
            b,
            epsilon,
            inflation: parse(
                "inflation",
                inflation,
                &[
                    ("exact", Inflation::Exact),
                    ("inf_norm_box", Inflation::InfNormBox),
                ],
            )?,
            alignment: parse(
                "alignment",
                alignment,
                &[
                    ("cell_centers", GridAlignment::CellCenters),
                    ("nodes", GridAlignment::Nodes),
                ],
            )?,
            argmax_index: parse(
                "argmax_index",
                argmax_index,
                &[
                    ("hull", ArgmaxIndex::Hull),
                    ("branch_and_bound", ArgmaxIndex::BranchAndBound),
                ],
            )?,
            ..MarginSettings::default()
        };
        let w = &world.inner;
        let inner = match &world.occupancy {
            None => py
                .detach(|| with_clf!(&clf, |c| RsMarginMap::build(w, c, spacing, settings)))
                .map_err(py_err)?,
            Some(grid) => {
                let cells = spacing / grid.resolution();
                if !(cells >= 1.0 && (cells - cells.round()).abs() < 1e-9) {
                    return Err(bad_argument(format!(
                        "spacing {spacing} on a map of resolution {}: a whole number of cells (>= 1) is needed",
                        grid.resolution()
                    )));
                }
                let map_settings = MapSettings {
                    unknown_is_obstacle: world.unknown_is_obstacle,
                    spacing_cells: cells.round() as usize,
                };
                let r = w.robot_radius();
                py.detach(|| {
                    with_clf!(&clf, |c| margin_map(grid, c, r, &map_settings, settings)
                        .map(|(_, m)| m))
                })
                .map_err(py_err)?
            }
        };
        Ok(Self { inner, clf })
    }

    /// `W(q)` for every grid point, row-major (`<= 0`: dropped).
    #[getter]
    #[allow(non_snake_case)]
    fn W<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_array(py, self.inner.w_values())
    }

    /// The grid points `q`, one row each (shape `(len, 2)`; the second
    /// column is 0 on 1-D grids).
    #[getter]
    fn points<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rows: Vec<Vec<f64>> = (0..self.inner.grid().len())
            .map(|k| {
                let q = self.inner.q(k);
                vec![q.x, q.y]
            })
            .collect();
        PyArray2::from_vec2(py, &rows).map_err(|e| bad_argument(e.to_string()))
    }

    /// Which points are kept (`W > 0`).
    #[getter]
    fn kept<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        let v: Vec<bool> = (0..self.inner.grid().len())
            .map(|k| self.inner.is_kept(k))
            .collect();
        PyArray1::from_vec(py, v)
    }

    /// The grid shape `(nx, ny)`.
    #[getter]
    fn shape(&self) -> (usize, usize) {
        (self.inner.grid().nx(), self.inner.grid().ny())
    }

    /// The number of grid points (kept or not).
    fn __len__(&self) -> usize {
        self.inner.grid().len()
    }

    /// `h(x) = max_q h_q(x)` and its argmax index: `(h, index)`.
    fn h_max(&self, x: Vec1<'_>) -> PyResult<(f64, usize)> {
        with_clf!(&self.clf, |c| {
            let v = state_for(c, "x", &x)?;
            let best = self.inner.argmax(c, &v, None).map_err(py_err)?;
            Ok((best.h, best.index))
        })
    }

    /// `h_k(x) = W(q_k) - V(x - E q_k)` (`-inf` for a dropped point).
    fn h(&self, x: Vec1<'_>, k: usize) -> PyResult<f64> {
        if k >= self.inner.grid().len() {
            return Err(bad_argument(format!(
                "index {k} outside the grid of {} points",
                self.inner.grid().len()
            )));
        }
        with_clf!(&self.clf, |c| {
            let v = state_for(c, "x", &x)?;
            Ok(self.inner.h(c, &v, k))
        })
    }
}
