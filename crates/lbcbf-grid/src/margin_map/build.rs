//! Building a margin map: the grid, the metric, the static field, the first computation.

use super::*;
use lbcbf_lyapunov::decompose::min_eigenvalue;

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
        Self::build_inner(world, clf, d, settings, None)
    }

    /// [`MarginMap::build`] with static obstacles given as a distance field
    /// (an occupancy map's blocked cells): `euclidean[k]` is the Euclidean
    /// distance from grid point `k` ([`Grid::for_world`] of the same world,
    /// spacing and settings) to the nearest static obstacle, *before*
    /// inflation (`0` inside one, `inf` for none). The world's own obstacles
    /// and walls, and later [`MarginMap::set_obstacle`] changes, come on top.
    ///
    /// The field enters `W(q)` as the metric distance
    /// `sigma_min(T) (euclidean - r)_+` to the obstacles grown by the robot
    /// radius `r` (exact inflation): the exact metric distance when `T` is a
    /// multiple of the identity (the rover's CLF), a lower bound otherwise
    /// (`|T v| >= sigma_min(T) |v|`), so `W(q)` never exceeds the true margin.
    pub fn build_with_static<C: Clf<N>, const N: usize>(
        world: &World,
        clf: &C,
        d: f64,
        settings: MarginSettings,
        euclidean: &[f64],
    ) -> Result<Self, GridError> {
        Self::build_inner(world, clf, d, settings, Some(euclidean.to_vec()))
    }

    /// [`MarginMap::build_with_static`] taking the distances by value: the
    /// map keeps their array (converted in place) instead of a copy, which
    /// saves allocating and first touching one array per build (a rolling
    /// window's re-centre).
    pub fn build_with_static_owned<C: Clf<N>, const N: usize>(
        world: &World,
        clf: &C,
        d: f64,
        settings: MarginSettings,
        euclidean: Vec<f64>,
    ) -> Result<Self, GridError> {
        Self::build_inner(world, clf, d, settings, Some(euclidean))
    }

    pub(super) fn build_inner<C: Clf<N>, const N: usize>(
        world: &World,
        clf: &C,
        d: f64,
        settings: MarginSettings,
        euclidean: Option<Vec<f64>>,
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
        let p_inv = p_form.try_inverse().ok_or(InvalidSetting::new(
            "translation form P",
            p_form.determinant(),
            "positive definite",
        ))?;
        let p_diagonal = p_form[(0, 1)].abs() <= 1e-14 * p_form.amax();
        let p_lambda_min = min_eigenvalue(&nalgebra::DMatrix::from_column_slice(
            2,
            2,
            p_form.as_slice(),
        ));
        require(
            p_lambda_min > 0.0,
            "translation form P",
            p_lambda_min,
            "positive definite",
        )?;
        let static_dist = match euclidean {
            None => Vec::new(),
            Some(e) => static_metric(e, grid.len(), metric.sigma_min(), world.robot_radius())?,
        };
        let inflated = world.inflated(settings.inflation);
        let n_walls = world.inflated_walls().len();
        let slots = inflated.iter().map(|s| Some(slot(s, &metric))).collect();
        let cells = grid.len();
        let centre = ((grid.nx() - 1) as f64 / 2.0, (grid.ny() - 1) as f64 / 2.0);
        // 1/2 eta (di^2 + di dj + dj^2) <= 3/4 eta (di^2 + dj^2) <= rho
        let radius2 = (centre.0 * centre.0 + centre.1 * centre.1).max(1.0);
        let eta = settings.lift_regularization * settings.epsilon / (0.75 * radius2);
        let mut map = Self {
            grid,
            settings,
            bound,
            clf: ClfIdentity::of(clf),
            metric,
            p_form,
            p_inv,
            p_diagonal,
            p_lambda_min,
            s_b: bound.phi.inverse(settings.b),
            robot_radius: world.robot_radius(),
            n_walls,
            slots,
            static_dist,
            scan: Default::default(),
            // zeroed (no fill pass): `compute_all` writes every point
            dist: vec![0.0; cells],
            nearest: vec![0; cells],
            w: vec![0.0; cells],
            lift: vec![0.0; cells],
            eta,
            centre,
            pyramid: MaxPyramid::build(&[], 0, 0),
            hull: None,
            hull_rebuilds: 0,
            kept: 0,
        };
        map.compute_all();
        if map.kept == 0 {
            return Err(GridError::EmptyFreeSpace { cells });
        }
        Ok(map)
    }
}
