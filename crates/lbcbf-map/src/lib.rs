//! ROS map_server occupancy grids for lbcbf: loading, the exact distance
//! field, and the margin map `W(q)` over a map.
//!
//! # The format
//!
//! A map is a YAML file ([`MapMeta`]: `image`, `resolution`,
//! `origin: [x, y, yaw]`, `negate`, `occupied_thresh`, `free_thresh`,
//! `mode`) and an image (PGM P5 or P2, PNG) whose row 0 is the top of the
//! map; `image` is relative to the YAML's folder. Nav2's rule classifies
//! each pixel value `v` ([`OccupancyGrid::classify`]): `p = (255 - v) / 255`
//! (`v / 255` when `negate`), occupied if `p >= occupied_thresh`, free if
//! `p <= free_thresh`, unknown otherwise. Unknown cells are obstacles unless
//! [`MapSettings::unknown_is_obstacle`] is `false`; outside the map is
//! unknown, so the map's edge is a wall.
//!
//! The YAML is read with `serde-saphyr` (pure Rust, no `unsafe`, built for
//! panic-free parsing of untrusted input; `serde_yaml` is archived, and its
//! maintained forks wrap the C libyaml translation), the image with `image`
//! (only its `png` and `pnm` decoders).
//!
//! # W(q) over a map
//!
//! The obstacle cells are closed squares. [`DistanceField`] gives the exact
//! Euclidean distance `e(q)` from a grid point to their union (an exact
//! distance transform on the half-cell lattice, see its docs), and
//! [`margin_map`] builds
//!
//! ```text
//! W(q) = min{ b, phi(sigma_min(T) (e(q) - r)_+) } - epsilon
//! ```
//!
//! (paper (16), (21) with the cells grown by the robot radius `r`). For the
//! rover's CLF (`T = I`) this is the exact margin; for an anisotropic bound
//! (LQR CLFs, `Vmin(dp) >= phi(|T dp|)`) `sigma_min(T) |v| <= |T v|` makes it
//! a lower bound, never above the true margin. Grid spacings are whole
//! multiples of the map's resolution, so every grid point lies on the
//! lattice. Obstacles from the world (shapes, scan points) come on top of
//! the map and are updated incrementally as before
//! (`lbcbf_grid::MarginMap::set_obstacle`).
//!
//! # A rolling window
//!
//! A map of a whole building has millions of grid points. [`window_map`]
//! builds `W(q)` over a square window of the map around the robot (Nav2's
//! local costmap); the window's edges are walls, so its `C` is a subset of
//! the whole map's (sound). The filter takes a re-centred window with
//! `SwitchingFilter::offer_map`, which swaps it in only at a step whose
//! state lies in the new window's `C` (so it never switches to a CBF whose
//! set does not contain the state); the window is built off the control
//! loop. [`RollingWindow`] re-centres without a distance transform: the
//! whole map's field is computed once, and each re-centre reads it.
//!
//! ```
//! use lbcbf_grid::MarginSettings;
//! use lbcbf_lyapunov::{RoverClf, RoverClfParams};
//! use lbcbf_map::{Cell, MapSettings, OccupancyGrid, margin_map};
//! // a 2 m x 2 m room at 0.05 m with a 0.5 m block in the middle
//! let mut cells = vec![Cell::Free; 40 * 40];
//! for j in 15..25 { for i in 15..25 { cells[j * 40 + i] = Cell::Occupied; } }
//! let grid = OccupancyGrid::new(40, 40, 0.05, [0.0, 0.0], cells).unwrap();
//! let clf = RoverClf::new(RoverClfParams { a_m: 0.18, ..Default::default() }).unwrap();
//! let margin = MarginSettings { b: 0.1, ..Default::default() };
//! let (world, map) = margin_map(&grid, &clf, 0.2, &MapSettings::default(), margin).unwrap();
//! assert!(map.kept() > 0 && map.kept() < map.grid().len());
//! assert_eq!(world.robot_radius(), 0.2);
//! ```

#![warn(missing_docs)]

mod distance;
mod error;
mod lidar;
mod occupancy;
mod window;
mod yaml;

pub use distance::DistanceField;
pub use error::MapError;
pub use lbcbf_validate::{InvalidSetting, Validate};
pub use lidar::{Disk, Lidar, LidarSettings};
pub use occupancy::{Cell, OccupancyGrid};
pub use window::{RollingWindow, window_map};
pub use yaml::{MapMeta, MapMode};

use lbcbf_geometry::{Boundary, Metric, World};
use lbcbf_grid::{Grid, MarginMap, MarginSettings};
use lbcbf_lyapunov::Clf;
use nalgebra::Vector2;

/// How a map becomes obstacles and a grid, with documented defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapSettings {
    /// Unknown cells are obstacles. Default `true` (a safety filter must
    /// not drive into space nobody has seen).
    pub unknown_is_obstacle: bool,
    /// The grid spacing of `Q` in map cells (`d = spacing_cells *
    /// resolution`), `>= 1`. Default `1`.
    pub spacing_cells: usize,
}

impl Default for MapSettings {
    fn default() -> Self {
        Self {
            unknown_is_obstacle: true,
            spacing_cells: 1,
        }
    }
}

/// The world of the part of a map that holds its free cells (their
/// bounding box, walled): every cell outside it is an obstacle, so the
/// walls stand where obstacles are anyway and `W(q)` inside is the same as
/// over the whole map, on a grid with only the points that can be kept.
pub fn free_world(
    grid: &OccupancyGrid,
    robot_radius: f64,
    unknown_is_obstacle: bool,
) -> Result<World, MapError> {
    walled_world(
        Frame::of(grid),
        robot_radius,
        grid.free_box(unknown_is_obstacle),
    )
}

/// The walled world of the cells `free` (a free box; `None`: no free cell).
fn walled_world(
    frame: Frame,
    robot_radius: f64,
    free: Option<(usize, usize, usize, usize)>,
) -> Result<World, MapError> {
    let (i0, i1, j0, j1) = free.ok_or(MapError::Grid(lbcbf_grid::GridError::EmptyFreeSpace {
        cells: frame.cells,
    }))?;
    let (o, res) = (frame.origin, frame.resolution);
    let at = |i: usize, j: usize| [o.x + i as f64 * res, o.y + j as f64 * res];
    Ok(World::new(
        at(i0, j0),
        at(i1, j1),
        Vec::new(),
        robot_radius,
        None,
        None,
        Boundary::Walls,
    )?)
}

/// Where the cell indices of a grid (or of a box of one) are read: the
/// world position of its cell `(0, 0)`'s corner, the cell size, the number
/// of cells.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Frame {
    pub(crate) origin: Vector2<f64>,
    pub(crate) resolution: f64,
    pub(crate) cells: usize,
}

impl Frame {
    /// The frame of a whole grid.
    pub(crate) fn of(grid: &OccupancyGrid) -> Self {
        Self {
            origin: grid.origin(),
            resolution: grid.resolution(),
            cells: grid.cells().len(),
        }
    }
}

/// The distances \[m\] from every point of `points` (a grid over the map's
/// world) to the map's obstacle cells, exact up to `reach` (beyond it: some
/// value `>= reach`; `inf` for exact everywhere).
pub fn static_distances(
    grid: &OccupancyGrid,
    points: &Grid,
    unknown_is_obstacle: bool,
    reach: f64,
) -> Result<Vec<f64>, MapError> {
    distances_on(
        &DistanceField::within(grid, unknown_is_obstacle, reach)?,
        points,
    )
}

/// The field's distances at every point of `points`.
fn distances_on(field: &DistanceField, points: &Grid) -> Result<Vec<f64>, MapError> {
    field
        .on_grid(&points.origin(), points.d(), points.nx(), points.ny())
        .ok_or(MapError::InvalidSetting(lbcbf_validate::InvalidSetting {
            name: "grid spacing",
            value: points.d(),
            expected: "a whole multiple of the map resolution (points on the half-cell lattice)",
        }))
}

/// The world of `grid`'s free part ([`free_world`]) and its margin map
/// `W(q)` for `clf` and a robot of radius `robot_radius` (see the crate
/// docs).
pub fn margin_map<C: Clf<N>, const N: usize>(
    grid: &OccupancyGrid,
    clf: &C,
    robot_radius: f64,
    settings: &MapSettings,
    margin: MarginSettings,
) -> Result<(World, MarginMap), MapError> {
    settings.validate()?;
    // the free cells' box, once: the world's bounds and the field's extent
    let free = grid.free_box(settings.unknown_is_obstacle);
    let reach = field_reach(clf, &margin, robot_radius, grid.resolution())?;
    // the grid's size is checked against `margin.max_cells` before the
    // field of the map's cells is allocated
    let planned = plan_on(Frame::of(grid), free, clf, robot_radius, settings, margin)?;
    let field = DistanceField::around(grid, settings.unknown_is_obstacle, reach, free)?;
    finish_on(planned, &field, clf, margin)
}

impl Validate for MapSettings {
    type Error = MapError;

    /// Checks every field against its documented range.
    fn validate(&self) -> Result<(), MapError> {
        if self.spacing_cells == 0 {
            return Err(MapError::InvalidSetting(lbcbf_validate::InvalidSetting {
                name: "spacing_cells",
                value: 0.0,
                expected: ">= 1",
            }));
        }
        Ok(())
    }
}

/// How far the distance field must be exact: distances beyond
/// `phi^-1(b) / sigma_min(T) + r` give `W = b - epsilon` whatever they are.
fn field_reach<C: Clf<N>, const N: usize>(
    clf: &C,
    margin: &MarginSettings,
    robot_radius: f64,
    resolution: f64,
) -> Result<f64, MapError> {
    let bound = clf.position_bound();
    let sigma_min = Metric::new(bound.t)?.sigma_min();
    Ok(bound.phi.inverse(margin.b) / sigma_min + robot_radius + resolution)
}

/// The walled world of the free box `free` (cells of `frame`), its grid
/// of points (checked against `margin.max_cells`) and their spacing: what
/// [`finish_on`] builds `W(q)` over, known before any field is allocated.
pub(crate) struct Planned {
    world: World,
    points: Grid,
    d: f64,
}

/// The first half of [`build_on`]: the world and the grid, no field yet.
fn plan_on<C: Clf<N>, const N: usize>(
    frame: Frame,
    free: Option<(usize, usize, usize, usize)>,
    clf: &C,
    robot_radius: f64,
    settings: &MapSettings,
    margin: MarginSettings,
) -> Result<Planned, MapError> {
    let world = walled_world(frame, robot_radius, free)?;
    let d = settings.spacing_cells as f64 * frame.resolution;
    let n_q = clf.embedding().n_q();
    let points = Grid::for_world(&world, d, n_q, margin.max_cells, margin.alignment)?;
    Ok(Planned { world, points, d })
}

/// The second half of [`build_on`]: `W(q)` over the planned grid, the
/// obstacle distances read from `field`.
fn finish_on<C: Clf<N>, const N: usize>(
    planned: Planned,
    field: &DistanceField,
    clf: &C,
    margin: MarginSettings,
) -> Result<(World, MarginMap), MapError> {
    let Planned { world, points, d } = planned;
    let e = distances_on(field, &points)?;
    let map = MarginMap::build_with_static_owned(&world, clf, d, margin, e)?;
    Ok((world, map))
}

/// The walled world of the free box `free` (cells of `frame`) and `W(q)`
/// over it, with the obstacle distances read from `field` (a field of the
/// frame's cells, or of a larger map that contains them, exact up to
/// [`field_reach`]).
fn build_on<C: Clf<N>, const N: usize>(
    frame: Frame,
    free: Option<(usize, usize, usize, usize)>,
    field: &DistanceField,
    clf: &C,
    robot_radius: f64,
    settings: &MapSettings,
    margin: MarginSettings,
) -> Result<(World, MarginMap), MapError> {
    let planned = plan_on(frame, free, clf, robot_radius, settings, margin)?;
    finish_on(planned, field, clf, margin)
}
