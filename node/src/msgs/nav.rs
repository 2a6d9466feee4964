//! `nav_msgs`: odometry and the occupancy grid.

use super::{Header, RosMessage, Time, Twist, finite, invalid, unit_quaternion, yaw_of};
use crate::cdr::{CdrReader, CdrWriter};
use crate::error::NodeError;

/// `nav_msgs/msg/Odometry`: pose (with covariance) in `header.frame_id`,
/// twist (with covariance) in `child_frame_id`.
#[derive(Debug, Clone, PartialEq)]
pub struct Odometry {
    /// Stamp and the pose's frame.
    pub header: Header,
    /// The twist's frame (the robot's body).
    pub child_frame_id: String,
    /// Position `(x, y, z)` \[m\].
    pub position: [f64; 3],
    /// Orientation quaternion `(x, y, z, w)`.
    pub orientation: [f64; 4],
    /// The pose's covariance (row-major 6 x 6).
    pub pose_covariance: [f64; 36],
    /// The body velocity.
    pub twist: Twist,
    /// The twist's covariance (row-major 6 x 6).
    pub twist_covariance: [f64; 36],
}

impl Odometry {
    /// The heading (yaw) of the orientation \[rad\].
    pub fn yaw(&self) -> f64 {
        yaw_of(&self.orientation)
    }

    /// A planar odometry at `(x, y)` with heading `theta` and forward speed
    /// `v` (turn rate `omega`), zero covariances.
    pub fn planar(frame: &str, stamp: Time, p: [f64; 2], theta: f64, v: f64, omega: f64) -> Self {
        let (s, c) = (0.5 * theta).sin_cos();
        Self {
            header: Header {
                stamp,
                frame_id: frame.to_string(),
            },
            child_frame_id: "base_link".to_string(),
            position: [p[0], p[1], 0.0],
            orientation: [0.0, 0.0, s, c],
            pose_covariance: [0.0; 36],
            twist: Twist::planar(v, omega),
            twist_covariance: [0.0; 36],
        }
    }
}

impl RosMessage for Odometry {
    const TYPE: &'static str = "nav_msgs/msg/Odometry";
    fn write(&self, w: &mut CdrWriter) {
        self.header.write(w);
        w.string(&self.child_frame_id);
        w.f64s(&self.position);
        w.f64s(&self.orientation);
        w.f64s(&self.pose_covariance);
        self.twist.write_fields(w);
        w.f64s(&self.twist_covariance);
    }
    fn read(r: &mut CdrReader<'_>) -> Result<Self, NodeError> {
        let m = Self {
            header: Header::read(r)?,
            child_frame_id: r.string()?,
            position: r.f64s()?,
            orientation: r.f64s()?,
            pose_covariance: r.f64s()?,
            twist: Twist::read_fields(r, Self::TYPE)?,
            twist_covariance: r.f64s()?,
        };
        finite(Self::TYPE, "pose.pose.position", &m.position)?;
        unit_quaternion(Self::TYPE, "pose.pose.orientation", &m.orientation)?;
        Ok(m)
    }
}

/// `nav_msgs/msg/OccupancyGrid`: cells row-major from the origin (`data[j *
/// width + i]`), `-1` unknown, `0..=100` occupancy probability in percent.
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGridMsg {
    /// Stamp and the map's frame.
    pub header: Header,
    /// `info.map_load_time`.
    pub map_load_time: Time,
    /// `info.resolution` \[m/cell\].
    pub resolution: f32,
    /// `info.width` \[cells\].
    pub width: u32,
    /// `info.height` \[cells\].
    pub height: u32,
    /// `info.origin.position` \[m\]: the lower-left corner of cell `(0, 0)`.
    pub origin_position: [f64; 3],
    /// `info.origin.orientation` (x, y, z, w).
    pub origin_orientation: [f64; 4],
    /// The cells.
    pub data: Vec<i8>,
}

impl RosMessage for OccupancyGridMsg {
    const TYPE: &'static str = "nav_msgs/msg/OccupancyGrid";
    fn write(&self, w: &mut CdrWriter) {
        self.header.write(w);
        self.map_load_time.write(w);
        w.f32(self.resolution);
        w.u32(self.width);
        w.u32(self.height);
        w.f64s(&self.origin_position);
        w.f64s(&self.origin_orientation);
        w.i8_seq(&self.data);
    }
    fn read(r: &mut CdrReader<'_>) -> Result<Self, NodeError> {
        let m = Self {
            header: Header::read(r)?,
            map_load_time: Time::read(r)?,
            resolution: r.f32()?,
            width: r.u32()?,
            height: r.u32()?,
            origin_position: r.f64s()?,
            origin_orientation: r.f64s()?,
            data: r.i8_seq()?,
        };
        let t = Self::TYPE;
        if !(m.resolution > 0.0 && m.resolution.is_finite()) {
            return Err(invalid(t, "info.resolution", format!("{}", m.resolution)));
        }
        finite(t, "info.origin.position", &m.origin_position)?;
        finite(t, "info.origin.orientation", &m.origin_orientation)?;
        let cells = u64::from(m.width) * u64::from(m.height);
        if cells == 0 || cells != m.data.len() as u64 {
            return Err(invalid(
                t,
                "data",
                format!(
                    "{} cells for a {} x {} grid",
                    m.data.len(),
                    m.width,
                    m.height
                ),
            ));
        }
        if let Some(v) = m.data.iter().find(|&&v| !(-1..=100).contains(&v)) {
            return Err(invalid(
                t,
                "data",
                format!("cell value {v} outside -1..=100"),
            ));
        }
        Ok(m)
    }
}
