//! The map: an `OccupancyGrid` message (or a map_server file) to `W(q)`.

use lbcbf_grid::MarginMap;
use lbcbf_lyapunov::RoverClf;
use lbcbf_map::{Cell, OccupancyGrid, margin_map};

use crate::config::NodeConfig;
use crate::error::NodeError;
use crate::msgs::{OccupancyGridMsg, RosMessage, yaw_of};

/// A map message as a grid ([`grid_of`]) with its frame.
pub fn grid_with_frame(
    msg: &OccupancyGridMsg,
    cfg: &NodeConfig,
) -> Result<(OccupancyGrid, String), NodeError> {
    grid_of(msg, cfg).map(|grid| (grid, msg.header.frame_id.clone()))
}

/// The occupancy grid of a map message: `-1` unknown, `>= occupied_thresh`
/// occupied, `<= free_thresh` free, between them unknown. Errors: a rotated
/// map (origin yaw `!= 0`).
pub fn grid_of(msg: &OccupancyGridMsg, cfg: &NodeConfig) -> Result<OccupancyGrid, NodeError> {
    let yaw = yaw_of(&msg.origin_orientation);
    if yaw.abs() > 1e-9 {
        return Err(NodeError::InvalidMessage {
            what: OccupancyGridMsg::TYPE,
            field: "info.origin.orientation",
            message: format!("yaw {yaw} rad: only yaw = 0 maps are handled"),
        });
    }
    let (occ, free) = (cfg.map.occupied_thresh, cfg.map.free_thresh);
    let cells = msg
        .data
        .iter()
        .map(|&v| match v {
            v if v < 0 => Cell::Unknown,
            v if v >= occ => Cell::Occupied,
            v if v <= free => Cell::Free,
            _ => Cell::Unknown,
        })
        .collect();
    Ok(OccupancyGrid::new(
        msg.width as usize,
        msg.height as usize,
        f64::from(msg.resolution),
        [msg.origin_position[0], msg.origin_position[1]],
        cells,
    )?)
}

/// `W(q)` over `grid` for the node's CLF and robot (`lbcbf_map::margin_map`,
/// the branch-and-bound argmax index, which the scan layer updates).
pub fn build_map(
    grid: &OccupancyGrid,
    clf: &RoverClf,
    cfg: &NodeConfig,
) -> Result<MarginMap, NodeError> {
    let (_, map) = margin_map(
        grid,
        clf,
        cfg.robot.radius,
        &cfg.map_settings(),
        cfg.margin_settings(),
    )?;
    Ok(map)
}
