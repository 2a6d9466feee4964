//! The safe set where users look: `C` at the robot's speed and heading as
//! a `nav_msgs/OccupancyGrid`, and a `visualization_msgs/MarkerArray` with
//! the active CBF's level set, the braking point and the commands (RViz
//! and Foxglove show both without a plugin).

use lbcbf_dynamics::Rover;
use lbcbf_filter::{FilterStatus, LinearAlpha, SwitchingFilter};
use lbcbf_lyapunov::{Clf, RoverClf};
use nalgebra::{Vector2, Vector4};
use serde::Deserialize;

use crate::error::NodeError;
use crate::msgs::{Header, OccupancyGridMsg, Time, Twist};
use crate::viz_msgs::{Marker, MarkerArray, MarkerKind, Rgba};

type Filter = SwitchingFilter<Rover, RoverClf, 4, 2, LinearAlpha>;

/// At most this many cells in the safe-set grid (`size / resolution`
/// squared): its cost is one exact argmax a cell, inside a tick.
pub const MAX_VIEW_CELLS: f64 = 40_000.0;

/// The view's settings (`view:` in the YAML).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ViewConfig {
    /// How often the grid and the markers are published \[s\]; `0`: never.
    /// Default `1`.
    pub period: f64,
    /// The side of the square grid about the robot \[m\], `> 0`. Default `4`.
    pub size: f64,
    /// The grid's cell \[m\], `> 0`, at most `40,000` cells. Default `0.1`.
    pub resolution: f64,
}

impl Default for ViewConfig {
    fn default() -> Self {
        Self {
            period: 1.0,
            size: 4.0,
            resolution: 0.1,
        }
    }
}

impl ViewConfig {
    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<(), NodeError> {
        let bad = |field: &'static str, v: f64, expected: &'static str| NodeError::InvalidConfig {
            field,
            value: v.to_string(),
            expected,
        };
        if !(self.period >= 0.0 && self.period.is_finite()) {
            return Err(bad("view.period", self.period, ">= 0 and finite"));
        }
        if !(self.size > 0.0 && self.size.is_finite()) {
            return Err(bad("view.size", self.size, "> 0 and finite"));
        }
        let cells = (self.size / self.resolution).powi(2);
        if !(self.resolution > 0.0 && cells <= MAX_VIEW_CELLS) {
            return Err(bad(
                "view.resolution",
                self.resolution,
                "> 0, at most 40,000 cells of view.size",
            ));
        }
        Ok(())
    }
}

/// What the last filtered tick saw and sent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepView {
    /// The state `(x, y, v, theta)` in the map frame.
    pub x: Vector4<f64>,
    /// The planner's command.
    pub cmd: Twist,
    /// The command sent.
    pub sent: Twist,
    /// The filter's status.
    pub status: FilterStatus,
    /// The active grid index.
    pub index: usize,
}

/// `C` at the speed and heading of `step`: the cells of a `cfg.size`
/// square about the robot where `max_q h_q >= 0` are free (`0`), the
/// others occupied (`100`). `W(q)` as the map holds it (without the
/// obstacles' told motion since the map).
pub fn safe_set_grid(
    filter: &Filter,
    step: &StepView,
    cfg: &ViewConfig,
    frame: &str,
    stamp: Time,
) -> OccupancyGridMsg {
    let n = (cfg.size / cfg.resolution).round().max(1.0) as usize;
    let r = cfg.resolution;
    // the origin on the resolution's lattice: the cells stay put as the
    // robot moves
    let o = Vector2::new(
        ((step.x[0] - 0.5 * cfg.size) / r).floor() * r,
        ((step.x[1] - 0.5 * cfg.size) / r).floor() * r,
    );
    let mut data = Vec::with_capacity(n * n);
    let mut y = step.x;
    for j in 0..n {
        for i in 0..n {
            y[0] = o.x + (i as f64 + 0.5) * r;
            y[1] = o.y + (j as f64 + 0.5) * r;
            let inside = filter.h_max(&y).is_ok_and(|a| a.h >= 0.0);
            data.push(if inside { 0 } else { 100 });
        }
    }
    OccupancyGridMsg {
        header: Header {
            stamp,
            frame_id: frame.to_string(),
        },
        map_load_time: stamp,
        resolution: r as f32,
        width: n as u32,
        height: n as u32,
        origin_position: [o.x, o.y, 0.0],
        origin_orientation: [0.0, 0.0, 0.0, 1.0],
        data,
    }
}

/// The colour of the sent command by the filter's status.
fn status_colour(status: FilterStatus) -> Rgba {
    match status {
        FilterStatus::Nominal => Rgba {
            r: 0.1,
            g: 0.7,
            b: 0.2,
            a: 1.0,
        },
        FilterStatus::Modified => Rgba {
            r: 1.0,
            g: 0.6,
            b: 0.0,
            a: 1.0,
        },
        FilterStatus::Fallback => Rgba {
            r: 0.9,
            g: 0.1,
            b: 0.1,
            a: 1.0,
        },
    }
}

/// The arrow `id` from the robot along a command: where it leads in one
/// second (speed along the heading turned by half the turn).
fn command_arrow(
    frame: &str,
    stamp: Time,
    id: i32,
    x: &Vector4<f64>,
    twist: &Twist,
    color: Rgba,
) -> Marker {
    let mut m = Marker::new(frame, stamp, "lbcbf_command", id, MarkerKind::Arrow);
    let (v, w) = (twist.linear[0], twist.angular[2]);
    let heading = x[3] + 0.5 * w;
    m.points = vec![
        [x[0], x[1], 0.05],
        [x[0] + v * heading.cos(), x[1] + v * heading.sin(), 0.05],
    ];
    m.scale = [0.03, 0.06, 0.06];
    m.color = color;
    m
}

/// The markers of `step`: the active CBF's level set `{p : h_j(p, v,
/// theta) = 0}` (a circle about `q_j` less the braking offset, for the
/// rover's CLF), the braking point `z(x)`, the planner's command (grey)
/// and the command sent (green nominal, orange modified, red fallback).
pub fn markers(filter: &Filter, step: &StepView, frame: &str, stamp: Time) -> MarkerArray {
    let x = &step.x;
    let clf = filter.clf();
    let (z, v_x) = clf.lifted_point_and_value(x);
    let mut level = Marker::new(frame, stamp, "lbcbf_level_set", 0, MarkerKind::LineStrip);
    level.scale = [0.02, 0.0, 0.0];
    level.color = Rgba {
        r: 0.2,
        g: 0.4,
        b: 1.0,
        a: 1.0,
    };
    if filter.map().is_kept(step.index) {
        let q = filter.map().q(step.index);
        // V(x - E q) = 1/2 |z - q|^2 + (V(x) - 1/2 |z|^2) for the rover
        let rest = v_x - 0.5 * z.norm_squared();
        let rho2 = 2.0 * (filter.map().w(step.index) - rest);
        if rho2 > 0.0 {
            let (rho, offset) = (rho2.sqrt(), z - Vector2::new(x[0], x[1]));
            let c = q - offset;
            level.points = (0..=48)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / 48.0;
                    [c.x + rho * a.cos(), c.y + rho * a.sin(), 0.02]
                })
                .collect();
        }
    }
    let mut brake = Marker::new(frame, stamp, "lbcbf_braking_point", 1, MarkerKind::Sphere);
    brake.position = [z.x, z.y, 0.05];
    brake.scale = [0.08; 3];
    brake.color = Rgba {
        r: 0.6,
        g: 0.1,
        b: 0.8,
        a: 1.0,
    };
    let grey = Rgba {
        r: 0.5,
        g: 0.5,
        b: 0.5,
        a: 0.8,
    };
    let planned = command_arrow(frame, stamp, 2, x, &step.cmd, grey);
    let sent = command_arrow(frame, stamp, 3, x, &step.sent, status_colour(step.status));
    MarkerArray {
        markers: vec![level, brake, planned, sent],
    }
}
