//! A rolling window of a map: `W(q)` over the cells around the robot.

use lbcbf_geometry::World;
use lbcbf_grid::{MarginMap, MarginSettings};
use lbcbf_lyapunov::Clf;
use nalgebra::Vector2;

use crate::error::MapError;
use crate::occupancy::OccupancyGrid;
use crate::{MapSettings, margin_map};

/// The world and `W(q)` of the square window of side `size` \[m\] centred
/// (to the nearest cell) at `centre`, clipped to the map: the cells inside
/// as obstacles, the window's edges as walls. Its `C` is contained in the
/// whole map's: a wall stands for whatever lies outside.
pub fn window_map<C: Clf<N>, const N: usize>(
    grid: &OccupancyGrid,
    clf: &C,
    robot_radius: f64,
    centre: &Vector2<f64>,
    size: f64,
    settings: &MapSettings,
    margin: MarginSettings,
) -> Result<(World, MarginMap), MapError> {
    if !(size > 0.0 && size.is_finite()) {
        return Err(MapError::InvalidSetting {
            name: "window size",
            value: size,
            expected: "positive and finite [m]",
        });
    }
    let res = grid.resolution();
    let rel = (centre - grid.origin()) / res;
    let half = (0.5 * size / res).round();
    let lo = |c: f64| (c.round() - half).max(0.0) as usize;
    let hi = |c: f64| (c.round() + half).max(0.0) as usize;
    let sub = grid
        .crop(lo(rel.x), hi(rel.x), lo(rel.y), hi(rel.y))
        .ok_or(MapError::InvalidSetting {
            name: "window centre",
            value: centre.x,
            expected: "a window that overlaps the map",
        })?;
    margin_map(&sub, clf, robot_radius, settings, margin)
}
