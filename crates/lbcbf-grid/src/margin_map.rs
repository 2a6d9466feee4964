//! The margin map `W(q)`: build with pruning, incremental updates.

use lbcbf_geometry::{InflatedShape, Metric, MetricObstacle, Obstacle, World, inflate};
use lbcbf_lyapunov::{Clf, PositionBound};
use nalgebra::{Matrix2, Vector2};
use rayon::prelude::*;

use crate::error::GridError;
use crate::grid::Grid;
use crate::hull::UpperHull;
use crate::pyramid::MaxPyramid;
use crate::settings::MarginSettings;

/// No obstacle within the pruning distance: `W(q) = b - epsilon`.
pub(crate) const NO_OBSTACLE: u32 = u32::MAX;

/// One configuration-space obstacle as the margin map sees it.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Slot {
    pub(crate) metric: MetricObstacle,
    pub(crate) lo: Vector2<f64>,
    pub(crate) hi: Vector2<f64>,
}

/// The margin map of the paper's (16), (21):
///
/// ```text
/// W(q) = min{ b, min_i phi(dist_T(q, O_i ⊕ B_r)) } - epsilon
/// ```
///
/// over the grid `Q` ([`Grid`]), for a CLF with position bound
/// `Vmin(dp) >= phi(|T dp|)`. Points with `W(q) <= 0` are dropped (their
/// `C_q` is empty). Walls count as half-plane obstacles.
///
/// # Building
///
/// For each point, obstacles are pruned by the bound
/// `dist_T >= sigma_min(T) dist(q, AABB)`: only an obstacle that could give
/// `phi < b` (or beat the nearest one so far, for `b = ∞`) is measured.
/// Large grids are built in parallel (rayon).
///
/// # Updating
///
/// [`MarginMap::set_obstacle`], [`MarginMap::add_obstacle`] and
/// [`MarginMap::remove_obstacle`] recompute only the points the change can
/// affect: those whose nearest obstacle was the old one, and those within
/// the pruning distance of the new one.
///
/// # The argmax
///
/// `h_q(x) = W(q) - V(x - E q) = c_q + q . z(x) - V(x)` with
/// `c_q = W(q) - 1/2 q^T P q` ([`Clf`]'s translation structure); the exact
/// argmax ([`MarginMap::argmax`]) is a branch and bound over a max-pyramid
/// of `W`, see `argmax.rs`.
#[derive(Debug, Clone, PartialEq)]
pub struct MarginMap {
    pub(crate) grid: Grid,
    pub(crate) settings: MarginSettings,
    pub(crate) bound: PositionBound,
    pub(crate) metric: Metric,
    /// `P` of the translation structure (`diag(P00, 1)` when `n_q = 1`).
    pub(crate) p_form: Matrix2<f64>,
    pub(crate) p_inv: Matrix2<f64>,
    pub(crate) p_diagonal: bool,
    pub(crate) p_lambda_min: f64,
    /// `phi^{-1}(b)`: obstacles farther than this (in the metric) do not matter.
    pub(crate) s_b: f64,
    pub(crate) robot_radius: f64,
    pub(crate) n_walls: usize,
    pub(crate) slots: Vec<Option<Slot>>,
    pub(crate) dist: Vec<f64>,
    pub(crate) nearest: Vec<u32>,
    pub(crate) w: Vec<f64>,
    pub(crate) c: Vec<f64>,
    pub(crate) pyramid: MaxPyramid,
    /// The upper hull of the lifted points `(q, c_q)` (the argmax walk).
    pub(crate) hull: Option<UpperHull>,
    pub(crate) kept: usize,
}

fn slot(shape: &InflatedShape, metric: &Metric) -> Slot {
    let (lo, hi) = shape.aabb();
    Slot {
        metric: metric.transform(shape),
        lo,
        hi,
    }
}

#[inline]
fn aabb_distance(q: &Vector2<f64>, lo: &Vector2<f64>, hi: &Vector2<f64>) -> f64 {
    let dx = (lo.x - q.x).max(0.0).max(q.x - hi.x);
    let dy = (lo.y - q.y).max(0.0).max(q.y - hi.y);
    dx.hypot(dy)
}

impl MarginMap {
    /// Builds the margin map of `world` on a grid of spacing `d` for the CLF
    /// `clf` (its position bound, translation structure and `n_q`).
    ///
    /// ```
    /// use lbcbf_geometry::{Boundary, Obstacle, World};
    /// use lbcbf_grid::{MarginMap, MarginSettings};
    /// use lbcbf_lyapunov::RoverClf;
    /// let world = World::new([0.0, 0.0], [3.0, 3.0], vec![Obstacle::ball([1.5, 1.5], 0.25)],
    ///                        0.25, None, None, Boundary::Walls).unwrap();
    /// let clf = RoverClf::new(Default::default()).unwrap();
    /// let map = MarginMap::build(&world, &clf, 0.1, MarginSettings { b: 0.1, ..Default::default() }).unwrap();
    /// assert!(map.kept() > 0 && map.kept() < map.grid().len());
    /// ```
    pub fn build<C: Clf<N>, const N: usize>(
        world: &World,
        clf: &C,
        d: f64,
        settings: MarginSettings,
    ) -> Result<Self, GridError> {
        settings.validate()?;
        let n_q = clf.embedding().n_q();
        let grid = Grid::for_world(world, d, n_q, settings.max_cells, settings.alignment)?;
        let bound = *clf.position_bound();
        let metric = Metric::new(bound.t)?;
        let mut p_form = clf.translation_form();
        if n_q == 1 {
            p_form = Matrix2::new(p_form[(0, 0)], 0.0, 0.0, 1.0);
        }
        let p_inv = p_form.try_inverse().ok_or(GridError::InvalidSetting {
            name: "translation form P",
            value: p_form.determinant(),
            expected: "positive definite",
        })?;
        let p_diagonal = p_form[(0, 1)].abs() <= 1e-14 * p_form.amax();
        let p_lambda_min = p_form.symmetric_eigenvalues().min();
        if !(p_lambda_min > 0.0) {
            return Err(GridError::InvalidSetting {
                name: "translation form P",
                value: p_lambda_min,
                expected: "positive definite",
            });
        }
        let inflated = world.inflated(settings.inflation);
        let n_walls = world.inflated_walls().len();
        let slots = inflated.iter().map(|s| Some(slot(s, &metric))).collect();
        let cells = grid.len();
        let mut map = Self {
            grid,
            settings,
            bound,
            metric,
            p_form,
            p_inv,
            p_diagonal,
            p_lambda_min,
            s_b: bound.phi.inverse(settings.b),
            robot_radius: world.robot_radius(),
            n_walls,
            slots,
            dist: vec![0.0; cells],
            nearest: vec![NO_OBSTACLE; cells],
            w: vec![0.0; cells],
            c: vec![f64::NEG_INFINITY; cells],
            pyramid: MaxPyramid::build(&[], 0, 0),
            hull: None,
            kept: 0,
        };
        map.compute_all();
        if map.kept == 0 {
            return Err(GridError::EmptyFreeSpace { cells });
        }
        Ok(map)
    }

    /// The nearest obstacle of point `q` (metric distance, slot) among the
    /// obstacles that can matter (closer than `limit`).
    #[inline]
    fn nearest_of(&self, q: &Vector2<f64>, limit: f64) -> (f64, u32) {
        let y = self.metric.apply(q);
        let smin = self.metric.sigma_min();
        let (mut best, mut arg) = (limit, NO_OBSTACLE);
        for (k, s) in self.slots.iter().enumerate() {
            let Some(s) = s else { continue };
            if smin * aabb_distance(q, &s.lo, &s.hi) >= best {
                continue;
            }
            let d = s.metric.distance(&y);
            if d < best {
                best = d;
                arg = k as u32;
            }
        }
        (best, arg)
    }

    /// `W` from the nearest metric distance.
    #[inline]
    fn w_of(&self, dist: f64, nearest: u32) -> f64 {
        let b = self.settings.b;
        let phi = if nearest == NO_OBSTACLE {
            b
        } else {
            self.bound.phi.eval(dist).min(b)
        };
        phi - self.settings.epsilon
    }

    #[inline]
    fn finish_cell(&mut self, k: usize) {
        let w = self.w_of(self.dist[k], self.nearest[k]);
        self.w[k] = w;
        self.c[k] = if w > 0.0 {
            let q = self.grid.point(k);
            w - 0.5 * q.dot(&(self.p_form * q))
        } else {
            f64::NEG_INFINITY
        };
    }

    fn compute_all(&mut self) {
        let cells = self.grid.len();
        let limit = self.s_b;
        let results: Vec<(f64, u32)> = if cells >= self.settings.parallel_threshold {
            (0..cells)
                .into_par_iter()
                .with_min_len(1024)
                .map(|k| self.nearest_of(&self.grid.point(k), limit))
                .collect()
        } else {
            (0..cells)
                .map(|k| self.nearest_of(&self.grid.point(k), limit))
                .collect()
        };
        for (k, (d, n)) in results.into_iter().enumerate() {
            self.dist[k] = d;
            self.nearest[k] = n;
            self.finish_cell(k);
        }
        self.kept = self.w.iter().filter(|&&w| w > 0.0).count();
        self.pyramid = MaxPyramid::build(&self.w, self.grid.nx(), self.grid.ny());
        self.hull = UpperHull::build(&self.c, self.grid.nx());
    }

    /// The index box of points within the pruning distance of a slot's AABB
    /// (the whole grid when `b = ∞`).
    fn influence_box(&self, lo: &Vector2<f64>, hi: &Vector2<f64>) -> (usize, usize, usize, usize) {
        let pad = self.s_b / self.metric.sigma_min();
        if pad.is_finite() {
            self.grid
                .index_box(&lo.add_scalar(-pad), &hi.add_scalar(pad))
        } else {
            (0, self.grid.nx(), 0, self.grid.ny())
        }
    }

    /// Replaces obstacle slot `k` (or clears it with `None`) and recomputes
    /// only the affected points. Returns the number of points recomputed.
    fn replace_slot(&mut self, k: usize, new: Option<Slot>) -> usize {
        let old = self.slots[k].take();
        let nx = self.grid.nx();
        let (mut i0, mut i1, mut j0, mut j1) = (usize::MAX, 0, usize::MAX, 0);
        let mut grow = |a0: usize, a1: usize, b0: usize, b1: usize| {
            if a0 < a1 && b0 < b1 {
                i0 = i0.min(a0);
                i1 = i1.max(a1);
                j0 = j0.min(b0);
                j1 = j1.max(b1);
            }
        };
        let mut touched = 0usize;
        // 1. points whose nearest obstacle was the old one: full recompute
        if let Some(old) = &old {
            let (a0, a1, b0, b1) = self.influence_box(&old.lo, &old.hi);
            for j in b0..b1 {
                for i in a0..a1 {
                    let c = j * nx + i;
                    if self.nearest[c] == k as u32 {
                        let (d, n) = self.nearest_of(&self.grid.point(c), self.s_b);
                        self.dist[c] = d;
                        self.nearest[c] = n;
                        self.finish_cell(c);
                        touched += 1;
                    }
                }
            }
            grow(a0, a1, b0, b1);
        }
        // 2. points the new obstacle can come closer to
        if let Some(new) = &new {
            let (a0, a1, b0, b1) = self.influence_box(&new.lo, &new.hi);
            let smin = self.metric.sigma_min();
            for j in b0..b1 {
                for i in a0..a1 {
                    let c = j * nx + i;
                    let q = self.grid.point(c);
                    if smin * aabb_distance(&q, &new.lo, &new.hi) >= self.dist[c] {
                        continue;
                    }
                    let d = new.metric.distance(&self.metric.apply(&q));
                    if d < self.dist[c] {
                        self.dist[c] = d;
                        self.nearest[c] = k as u32;
                        self.finish_cell(c);
                        touched += 1;
                    }
                }
            }
            grow(a0, a1, b0, b1);
        }
        self.slots[k] = new;
        if i0 < i1 {
            let mut kept = self.kept as isize;
            for j in j0..j1 {
                for i in i0..i1 {
                    let c = j * nx + i;
                    let was = self.pyramid.levels[0].data[c] > f64::NEG_INFINITY;
                    let is = self.w[c] > 0.0;
                    kept += isize::from(is) - isize::from(was);
                }
            }
            self.kept = kept.max(0) as usize;
            self.pyramid.update(&self.w, i0, i1, j0, j1);
            self.hull = UpperHull::build(&self.c, self.grid.nx());
        }
        touched
    }

    fn inflate_validated(&self, obstacle: &Obstacle) -> Result<Slot, GridError> {
        let o = obstacle.validated()?;
        let shape = inflate(&o, self.robot_radius, self.settings.inflation);
        Ok(slot(&shape, &self.metric))
    }

    /// Moves (replaces) obstacle `index` (an index into the world's
    /// obstacles, in order) and updates only the affected points. Returns the
    /// number of points recomputed.
    pub fn set_obstacle(&mut self, index: usize, obstacle: &Obstacle) -> Result<usize, GridError> {
        let k = self.slot_index(index)?;
        let s = self.inflate_validated(obstacle)?;
        Ok(self.replace_slot(k, Some(s)))
    }

    /// Adds an obstacle; returns its index (for later updates).
    pub fn add_obstacle(&mut self, obstacle: &Obstacle) -> Result<usize, GridError> {
        let s = self.inflate_validated(obstacle)?;
        self.slots.push(None);
        let k = self.slots.len() - 1;
        self.replace_slot(k, Some(s));
        Ok(k - self.n_walls)
    }

    /// Removes obstacle `index` (its index stays reserved; later indices do
    /// not shift). Returns the number of points recomputed.
    pub fn remove_obstacle(&mut self, index: usize) -> Result<usize, GridError> {
        let k = self.slot_index(index)?;
        Ok(self.replace_slot(k, None))
    }

    fn slot_index(&self, index: usize) -> Result<usize, GridError> {
        let k = index + self.n_walls;
        if k < self.slots.len() && self.slots[k].is_some() {
            Ok(k)
        } else {
            Err(GridError::NoSuchObstacle {
                index,
                len: self.slots.len() - self.n_walls,
            })
        }
    }

    /// The grid `Q`.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// The settings.
    pub fn settings(&self) -> &MarginSettings {
        &self.settings
    }

    /// The number of vertices of the upper hull of the lifted points
    /// `(q, c_q)` that [`MarginMap::argmax`] walks on (`None`: no hull, the
    /// argmax uses the branch and bound).
    pub fn hull_vertices(&self) -> Option<usize> {
        self.hull.as_ref().map(|h| h.vertices())
    }

    /// Number of kept points (`W(q) > 0`).
    pub fn kept(&self) -> usize {
        self.kept
    }

    /// `W(q)` at point `k` (`<= 0`: dropped).
    pub fn w(&self, k: usize) -> f64 {
        self.w.get(k).copied().unwrap_or(f64::NEG_INFINITY)
    }

    /// All `W(q)` values, row-major over the grid.
    pub fn w_values(&self) -> &[f64] {
        &self.w
    }

    /// `true` when point `k` is kept.
    pub fn is_kept(&self, k: usize) -> bool {
        self.w(k) > 0.0
    }

    /// The grid point `q` of index `k`.
    pub fn q(&self, k: usize) -> Vector2<f64> {
        self.grid.point(k)
    }

    /// The kept point indices, in increasing order (allocates).
    pub fn kept_indices(&self) -> Vec<usize> {
        (0..self.grid.len()).filter(|&k| self.is_kept(k)).collect()
    }

    /// Recomputes every point from scratch (what an update must equal).
    pub fn rebuild(&mut self) {
        self.compute_all();
    }
}
