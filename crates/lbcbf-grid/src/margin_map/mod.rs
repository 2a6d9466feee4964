//! The margin map `W(q)`: build with pruning, incremental updates.

use lbcbf_geometry::{InflatedShape, Metric, MetricObstacle, Obstacle, World, inflate};
use lbcbf_lyapunov::{Clf, PositionBound};
use lbcbf_validate::Validate;
use nalgebra::{Matrix2, Vector2};
use rayon::prelude::*;

use crate::clf_identity::ClfIdentity;
use crate::error::GridError;
use crate::grid::Grid;
use crate::hull::HullIndex;
use crate::index_box::IndexBox;
use crate::pyramid::MaxPyramid;
use crate::settings::{ArgmaxIndex, MarginSettings};
use lbcbf_validate::{InvalidSetting, require};

/// No obstacle within the pruning distance: `W(q) = b - epsilon`.
pub(crate) const NO_OBSTACLE: u32 = u32::MAX;
/// The nearest obstacle is the static field's (an occupancy map).
pub(crate) const STATIC_FIELD: u32 = u32::MAX - 1;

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
/// Large grids are built in parallel (rayon). When every slot is a wall (an
/// occupancy map's world, whose cells come as the static field of
/// [`MarginMap::build_with_static`]), the points beyond the walls' reach
/// take the field's distance without a search, and the others measure the
/// walls in closed form.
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
/// argmax ([`MarginMap::argmax`]) walks on the upper convex hull of the
/// lifted points `(q, c_q)` or runs a branch and bound over a max-pyramid of
/// `W` ([`crate::ArgmaxIndex`]), see `argmax.rs` and `hull/`.
#[derive(Debug, Clone, PartialEq)]
pub struct MarginMap {
    pub(crate) grid: Grid,
    pub(crate) settings: MarginSettings,
    pub(crate) bound: PositionBound,
    /// The CLF this map was built for (checked on every use).
    pub(crate) clf: ClfIdentity,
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
    /// Per grid point, the metric distance to the static obstacles given as
    /// a field ([`MarginMap::build_with_static`]; empty: none). Obstacle
    /// slots (shapes, scan points) come on top and are updated as usual.
    pub(crate) static_dist: Vec<f64>,
    /// Range-sensor hits ([`MarginMap::set_scan`]).
    pub(crate) scan: crate::scan::ScanLayer,
    pub(crate) dist: Vec<f64>,
    pub(crate) nearest: Vec<u32>,
    pub(crate) w: Vec<f64>,
    /// The lift `l_q = W(q) - 1/2 q^T P q` of every grid point (dropped ones
    /// included: `c_q` of the kept ones).
    pub(crate) lift: Vec<f64>,
    /// The tie-breaking term's scale `eta` and the grid centre (indices).
    pub(crate) eta: f64,
    pub(crate) centre: (f64, f64),
    pub(crate) pyramid: MaxPyramid,
    /// The upper hull of the lifted points (the argmax walk).
    pub(crate) hull: Option<HullIndex>,
    /// Updates that rebuilt the hull instead of repairing it.
    pub(crate) hull_rebuilds: usize,
    pub(crate) kept: usize,
}

/// A replaced obstacle slot and the influence box of its new shape.
#[derive(Debug, Clone, Copy)]
struct Change {
    slot: u32,
    new: Option<IndexBox>,
    /// The AABBs of the old and the new shape, and the pruning distance
    /// `pad = phi^{-1}(b) / sigma_min(T)` around them.
    aabbs: [Option<(Vector2<f64>, Vector2<f64>)>; 2],
    pad: f64,
}

/// Where a build from scratch can skip the slot search.
#[derive(Debug, Clone, Copy, Default)]
struct Fresh {
    /// Points beyond every slot's reach ([`MarginMap::interior`]).
    interior: Option<IndexBox>,
    /// Every slot a half-plane ([`MarginMap::walls_only`]).
    walls_only: bool,
}

/// One row's per-point data.
struct RowMut<'a> {
    dist: &'a mut [f64],
    nearest: &'a mut [u32],
    w: &'a mut [f64],
    lift: &'a mut [f64],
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
fn aabb_distance2(q: &Vector2<f64>, lo: &Vector2<f64>, hi: &Vector2<f64>) -> f64 {
    let dx = (lo.x - q.x).max(0.0).max(q.x - hi.x);
    let dy = (lo.y - q.y).max(0.0).max(q.y - hi.y);
    dx * dx + dy * dy
}

/// The static field as metric distances to the inflated obstacles:
/// `sigma_min (euclidean - r)_+`, checked (length, no NaN, `>= 0`).
fn static_metric(
    mut euclidean: Vec<f64>,
    len: usize,
    sigma_min: f64,
    r: f64,
) -> Result<Vec<f64>, GridError> {
    if euclidean.len() != len {
        return Err(GridError::StaticField {
            what: "length",
            expected: format!("{len} (one per grid point)"),
            got: euclidean.len().to_string(),
        });
    }
    // checked first, then mapped: two tight loops (a fallible collect runs
    // one point at a time)
    if let Some(e) = euclidean.iter().find(|e| !(**e >= 0.0)) {
        return Err(GridError::StaticField {
            what: "distance",
            expected: ">= 0 (inf: no obstacle)".into(),
            got: e.to_string(),
        });
    }
    // in place: no second array to allocate and first touch
    for e in &mut euclidean {
        *e = sigma_min * (*e - r).max(0.0);
    }
    Ok(euclidean)
}

/// Whether the AABB bound `sigma_min dist(q, AABB) <= dist_T` rules the
/// slot out against the distance `best` (squared, no root; never for an
/// infinite `best`).
#[inline]
fn beyond(smin2: f64, q: &Vector2<f64>, lo: &Vector2<f64>, hi: &Vector2<f64>, best: f64) -> bool {
    best.is_finite() && smin2 * aabb_distance2(q, lo, hi) > best * best
}

mod access;
mod build;
mod compute;
mod nearest;
mod update;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::GridAlignment;
    use lbcbf_geometry::Boundary;
    use lbcbf_lyapunov::{RoverClf, RoverClfParams};
    use rand::{RngExt, SeedableRng};

    /// A seeded static field over `grid`: distances as from a few point
    /// obstacles (some inside the walls' reach, some in the middle).
    fn field(grid: &Grid, seed: u64) -> Vec<f64> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut next = move || -> f64 { rng.random() };
        let (lo, span) = (
            grid.origin(),
            Vector2::new(grid.nx() as f64, grid.ny() as f64) * grid.d(),
        );
        let hits: Vec<Vector2<f64>> = (0..6)
            .map(|_| lo + Vector2::new(next() * span.x, next() * span.y))
            .collect();
        (0..grid.len())
            .map(|k| {
                let q = grid.point(k);
                hits.iter()
                    .map(|h| (q - h).norm())
                    .fold(f64::INFINITY, f64::min)
            })
            .collect()
    }

    /// In a walled world the points beyond the walls' reach skip the
    /// search, and the others measure each wall in closed form: at every
    /// point the stored distance (and `W`, the lift, where the nearest
    /// obstacle is the same) is what the full search returns, and beyond
    /// the walls' reach the nearest obstacle too, for the rover's Euclidean bound and an
    /// anisotropic one, both alignments, with and without a robot radius;
    /// with an obstacle of its own the world takes no shortcut.
    #[test]
    fn interior_points_equal_the_full_search() {
        let rover = RoverClf::new(RoverClfParams {
            a_m: 0.18,
            ..Default::default()
        })
        .unwrap();
        let s = nalgebra::Matrix4::new(
            3.0, 0.4, 1.0, 0.2, //
            0.4, 1.0, 0.1, 0.5, //
            1.0, 0.1, 2.0, 0.3, //
            0.2, 0.5, 0.3, 1.5,
        );
        let aniso = lbcbf_lyapunov::QuadraticClf::new(
            s,
            lbcbf_dynamics::Embedding::new(4, &[0, 1]).unwrap(),
        )
        .unwrap();
        let (mut shortcuts, mut ties, mut points) = (0, 0, 0);
        for (case, (r, alignment)) in [
            (0.0, GridAlignment::CellCenters),
            (0.2, GridAlignment::CellCenters),
            (0.1, GridAlignment::Nodes),
        ]
        .into_iter()
        .enumerate()
        {
            let world = World::new(
                [-1.0, 0.5],
                [3.0, 3.5],
                Vec::new(),
                r,
                None,
                None,
                Boundary::Walls,
            )
            .unwrap();
            let settings = MarginSettings {
                b: 0.05,
                alignment,
                ..Default::default()
            };
            let grid = Grid::for_world(&world, 0.05, 2, settings.max_cells, alignment).unwrap();
            let e = field(&grid, case as u64);
            let maps = [
                MarginMap::build_with_static(&world, &rover, 0.05, settings, &e).unwrap(),
                MarginMap::build_with_static(&world, &aniso, 0.05, settings, &e).unwrap(),
            ];
            for map in maps {
                let inner = map.interior().expect("walls only: an interior");
                assert!(map.walls_only(), "walls only: measured in closed form");
                points += map.grid.len();
                assert!(inner.i0 > 0 && inner.i1 < map.grid.nx());
                for k in 0..map.grid.len() {
                    let (i, j) = (k % map.grid.nx(), k / map.grid.nx());
                    let q = map.grid.point_ij(i, j);
                    let full = map.with_static(k, |limit| map.nearest_of(&q, limit, NO_OBSTACLE));
                    // (in the walls' strips an exact tie may go to another
                    // obstacle: the search starts from the neighbour's)
                    assert_eq!(map.dist[k], full.0, "case {case}, point {k}");
                    if map.nearest[k] == full.1 {
                        let values = map.cell_values(&q, i, j, full.0, full.1);
                        assert_eq!((map.w[k], map.lift[k]), values, "case {case}, point {k}");
                    } else {
                        ties += 1;
                    }
                    if inner.contains(i, j) {
                        assert_eq!(map.nearest[k], full.1, "case {case}, point {k}");
                        shortcuts += 1;
                    }
                }
            }
            let crowded = World::new(
                [-1.0, 0.5],
                [3.0, 3.5],
                vec![lbcbf_geometry::Obstacle::ball([1.0, 2.0], 0.2)],
                r,
                None,
                None,
                Boundary::Walls,
            )
            .unwrap();
            let map = MarginMap::build_with_static(&crowded, &rover, 0.05, settings, &e).unwrap();
            assert!(map.interior().is_none(), "an obstacle inside: no shortcut");
            assert!(!map.walls_only());
        }
        assert!(shortcuts > 10_000, "the shortcut ran at {shortcuts} points");
        // exact ties (a wall as near as the field, inside both) are few
        assert!(ties * 20 < points, "{ties} ties of {points} points");
    }
}
