//! The ROS 2 messages the node reads and writes, field for field as in
//! their `.msg` definitions, with their CDR encoding.
//!
//! Decoding checks what the filter relies on: the numbers the node uses are
//! finite (a scan's ranges may be `inf` or `NaN`, REP 117's "no return", and
//! are skipped instead), and the lengths agree (an occupancy grid has
//! `width * height` cells, a scan has one range per beam).

use crate::cdr::{CdrReader, CdrWriter};
use crate::error::NodeError;

/// A ROS 2 message with its CDR encoding.
pub trait RosMessage: Sized {
    /// The ROS type name (`package/msg/Type`).
    const TYPE: &'static str;
    /// Writes the fields.
    fn write(&self, w: &mut CdrWriter);
    /// Reads and checks the fields.
    fn read(r: &mut CdrReader<'_>) -> Result<Self, NodeError>;

    /// The CDR payload, header included.
    fn to_cdr(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        self.write(&mut w);
        w.into_bytes()
    }

    /// Decodes a CDR payload (header included): a typed error on any
    /// malformed input, never a panic.
    fn from_cdr(payload: &[u8]) -> Result<Self, NodeError> {
        let mut r = CdrReader::new(payload, Self::TYPE)?;
        let m = Self::read(&mut r)?;
        r.finish()?;
        Ok(m)
    }
}

pub(crate) fn invalid(what: &'static str, field: &'static str, message: String) -> NodeError {
    NodeError::InvalidMessage {
        what,
        field,
        message,
    }
}

pub(crate) fn finite(what: &'static str, field: &'static str, v: &[f64]) -> Result<(), NodeError> {
    match v.iter().find(|x| !x.is_finite()) {
        Some(x) => Err(invalid(what, field, format!("{x} is not finite"))),
        None => Ok(()),
    }
}

/// A finite quaternion of unit norm (to 1e-3).
fn unit_quaternion(what: &'static str, field: &'static str, q: &[f64; 4]) -> Result<(), NodeError> {
    finite(what, field, q)?;
    let norm: f64 = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    if (norm - 1.0).abs() > 1e-3 {
        return Err(invalid(
            what,
            field,
            format!("quaternion of norm {norm}, expected 1"),
        ));
    }
    Ok(())
}

/// `RosMessage` for a type that is also nested in others: its
/// `write_fields` / `read_fields` are the message.
macro_rules! message_of_fields {
    ($ty:ty, $name:literal) => {
        impl RosMessage for $ty {
            const TYPE: &'static str = $name;
            fn write(&self, w: &mut CdrWriter) {
                self.write_fields(w);
            }
            fn read(r: &mut CdrReader<'_>) -> Result<Self, NodeError> {
                Self::read_fields(r, Self::TYPE)
            }
        }
    };
}

/// The yaw \[rad\] of a quaternion `(x, y, z, w)`.
pub fn yaw_of(q: &[f64; 4]) -> f64 {
    let [x, y, z, w] = *q;
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

/// `builtin_interfaces/msg/Time`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, `< 1e9`.
    pub nanosec: u32,
}

impl Time {
    pub(crate) fn write(&self, w: &mut CdrWriter) {
        w.i32(self.sec);
        w.u32(self.nanosec);
    }
    pub(crate) fn read(r: &mut CdrReader<'_>) -> Result<Self, NodeError> {
        Ok(Self {
            sec: r.i32()?,
            nanosec: r.u32()?,
        })
    }
    /// The time in seconds.
    pub fn seconds(&self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }
    /// A time from seconds (`>= 0`).
    pub fn from_seconds(t: f64) -> Self {
        let sec = t.floor();
        Self {
            sec: sec as i32,
            nanosec: (((t - sec) * 1e9) as u32).min(999_999_999),
        }
    }
}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Header {
    /// The time stamp.
    pub stamp: Time,
    /// The coordinate frame.
    pub frame_id: String,
}

impl Header {
    pub(crate) fn write(&self, w: &mut CdrWriter) {
        self.stamp.write(w);
        w.string(&self.frame_id);
    }
    pub(crate) fn read(r: &mut CdrReader<'_>) -> Result<Self, NodeError> {
        Ok(Self {
            stamp: Time::read(r)?,
            frame_id: r.string()?,
        })
    }
}

/// `geometry_msgs/msg/Twist`: `linear` \[m/s\] and `angular` \[rad/s\]
/// velocities. The rover uses `linear.x` (forward speed) and `angular.z`
/// (turn rate).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Twist {
    /// Linear velocity `(x, y, z)`.
    pub linear: [f64; 3],
    /// Angular velocity `(x, y, z)`.
    pub angular: [f64; 3],
}

impl Twist {
    /// A planar command: forward speed `v` and turn rate `omega`.
    pub fn planar(v: f64, omega: f64) -> Self {
        Self {
            linear: [v, 0.0, 0.0],
            angular: [0.0, 0.0, omega],
        }
    }
    fn write_fields(&self, w: &mut CdrWriter) {
        w.f64s(&self.linear);
        w.f64s(&self.angular);
    }
    fn read_fields(r: &mut CdrReader<'_>, what: &'static str) -> Result<Self, NodeError> {
        let t = Self {
            linear: r.f64s()?,
            angular: r.f64s()?,
        };
        finite(what, "linear", &t.linear)?;
        finite(what, "angular", &t.angular)?;
        Ok(t)
    }
}

message_of_fields!(Twist, "geometry_msgs/msg/Twist");

/// `geometry_msgs/msg/TwistStamped`: a `Twist` with a stamp and the frame
/// it is expressed in (Nav2's command when `enable_stamped_cmd_vel` is set,
/// the default from Kilted on).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TwistStamped {
    /// Stamp and frame.
    pub header: Header,
    /// The command.
    pub twist: Twist,
}

impl RosMessage for TwistStamped {
    const TYPE: &'static str = "geometry_msgs/msg/TwistStamped";
    fn write(&self, w: &mut CdrWriter) {
        self.header.write(w);
        self.twist.write_fields(w);
    }
    fn read(r: &mut CdrReader<'_>) -> Result<Self, NodeError> {
        Ok(Self {
            header: Header::read(r)?,
            twist: Twist::read_fields(r, Self::TYPE)?,
        })
    }
}

/// `geometry_msgs/msg/TransformStamped`: the pose of `child_frame_id` in
/// `header.frame_id`.
#[derive(Debug, Clone, PartialEq)]
pub struct TransformStamped {
    /// Stamp and the parent frame.
    pub header: Header,
    /// The child frame.
    pub child_frame_id: String,
    /// `transform.translation` `(x, y, z)` \[m\].
    pub translation: [f64; 3],
    /// `transform.rotation` `(x, y, z, w)`, a unit quaternion.
    pub rotation: [f64; 4],
}

impl TransformStamped {
    /// A planar transform: `child` at `(x, y)` with heading `yaw` in `parent`.
    pub fn planar(parent: &str, child: &str, stamp: Time, p: [f64; 2], yaw: f64) -> Self {
        let (s, c) = (0.5 * yaw).sin_cos();
        Self {
            header: Header {
                stamp,
                frame_id: parent.to_string(),
            },
            child_frame_id: child.to_string(),
            translation: [p[0], p[1], 0.0],
            rotation: [0.0, 0.0, s, c],
        }
    }

    fn write_fields(&self, w: &mut CdrWriter) {
        self.header.write(w);
        w.string(&self.child_frame_id);
        w.f64s(&self.translation);
        w.f64s(&self.rotation);
    }

    fn read_fields(r: &mut CdrReader<'_>, what: &'static str) -> Result<Self, NodeError> {
        let m = Self {
            header: Header::read(r)?,
            child_frame_id: r.string()?,
            translation: r.f64s()?,
            rotation: r.f64s()?,
        };
        finite(what, "transform.translation", &m.translation)?;
        unit_quaternion(what, "transform.rotation", &m.rotation)?;
        Ok(m)
    }
}

message_of_fields!(TransformStamped, "geometry_msgs/msg/TransformStamped");

/// `tf2_msgs/msg/TFMessage`: what `/tf` and `/tf_static` carry.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TfMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}

impl RosMessage for TfMessage {
    const TYPE: &'static str = "tf2_msgs/msg/TFMessage";
    fn write(&self, w: &mut CdrWriter) {
        w.u32(u32::try_from(self.transforms.len()).unwrap_or(u32::MAX));
        for t in &self.transforms {
            t.write_fields(w);
        }
    }
    fn read(r: &mut CdrReader<'_>) -> Result<Self, NodeError> {
        // each holds at least a stamp, two string lengths and NULs and
        // seven doubles
        let n = r.count(8 + 10 + 56)?;
        let transforms = (0..n)
            .map(|_| TransformStamped::read_fields(r, Self::TYPE))
            .collect::<Result<_, NodeError>>()?;
        Ok(Self { transforms })
    }
}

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

/// `sensor_msgs/msg/LaserScan`: beam `k` points at `angle_min + k
/// angle_increment` in `header.frame_id`.
#[derive(Debug, Clone, PartialEq)]
pub struct LaserScan {
    /// Stamp (the first beam's time) and the scanner's frame.
    pub header: Header,
    /// The first beam's angle \[rad\].
    pub angle_min: f32,
    /// The last beam's angle \[rad\].
    pub angle_max: f32,
    /// The angle between beams \[rad\].
    pub angle_increment: f32,
    /// Time between beams \[s\].
    pub time_increment: f32,
    /// Time between scans \[s\].
    pub scan_time: f32,
    /// Shortest valid range \[m\].
    pub range_min: f32,
    /// Longest valid range \[m\].
    pub range_max: f32,
    /// Ranges \[m\] (outside `[range_min, range_max]`, `inf` or `NaN`: no
    /// return).
    pub ranges: Vec<f32>,
    /// Intensities (may be empty).
    pub intensities: Vec<f32>,
}

impl RosMessage for LaserScan {
    const TYPE: &'static str = "sensor_msgs/msg/LaserScan";
    fn write(&self, w: &mut CdrWriter) {
        self.header.write(w);
        for v in [
            self.angle_min,
            self.angle_max,
            self.angle_increment,
            self.time_increment,
            self.scan_time,
            self.range_min,
            self.range_max,
        ] {
            w.f32(v);
        }
        w.f32_seq(&self.ranges);
        w.f32_seq(&self.intensities);
    }
    fn read(r: &mut CdrReader<'_>) -> Result<Self, NodeError> {
        let m = Self {
            header: Header::read(r)?,
            angle_min: r.f32()?,
            angle_max: r.f32()?,
            angle_increment: r.f32()?,
            time_increment: r.f32()?,
            scan_time: r.f32()?,
            range_min: r.f32()?,
            range_max: r.f32()?,
            ranges: r.f32_seq()?,
            intensities: r.f32_seq()?,
        };
        let t = Self::TYPE;
        let angles = [
            f64::from(m.angle_min),
            f64::from(m.angle_max),
            f64::from(m.angle_increment),
        ];
        finite(t, "angle_min/angle_max/angle_increment", &angles)?;
        if !(m.range_min >= 0.0 && m.range_max > m.range_min && m.range_max.is_finite()) {
            return Err(invalid(
                t,
                "range_min/range_max",
                format!("[{}, {}]", m.range_min, m.range_max),
            ));
        }
        if m.ranges.len() > 1 {
            let span = f64::from(m.angle_increment) * (m.ranges.len() - 1) as f64;
            let expected = f64::from(m.angle_max) - f64::from(m.angle_min);
            if (span - expected).abs() > f64::from(m.angle_increment).abs() + 1e-6 {
                return Err(invalid(
                    t,
                    "ranges",
                    format!(
                        "{} beams of {} rad span {span} rad, angle_max - angle_min = {expected}",
                        m.ranges.len(),
                        m.angle_increment
                    ),
                ));
            }
        }
        Ok(m)
    }
}

/// `diagnostic_msgs/msg/DiagnosticStatus`: the node's status topic.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct DiagnosticStatus {
    /// `0` OK, `1` WARN, `2` ERROR, `3` STALE.
    pub level: u8,
    /// The component (`lbcbf`).
    pub name: String,
    /// A one-line summary (the reason for a stop).
    pub message: String,
    /// The hardware id (the node's name).
    pub hardware_id: String,
    /// Key-value pairs (`diagnostic_msgs/msg/KeyValue`).
    pub values: Vec<(String, String)>,
}

impl DiagnosticStatus {
    /// The value of `key`, if present.
    pub fn value(&self, key: &str) -> Option<&str> {
        self.values
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
}

impl RosMessage for DiagnosticStatus {
    const TYPE: &'static str = "diagnostic_msgs/msg/DiagnosticStatus";
    fn write(&self, w: &mut CdrWriter) {
        w.u8(self.level);
        w.string(&self.name);
        w.string(&self.message);
        w.string(&self.hardware_id);
        w.u32(u32::try_from(self.values.len()).unwrap_or(u32::MAX));
        for (k, v) in &self.values {
            w.string(k);
            w.string(v);
        }
    }
    fn read(r: &mut CdrReader<'_>) -> Result<Self, NodeError> {
        let level = r.u8()?;
        let name = r.string()?;
        let message = r.string()?;
        let hardware_id = r.string()?;
        // each pair holds at least two 4-byte lengths and two NULs
        let n = r.count(10)?;
        let values = (0..n)
            .map(|_| Ok((r.string()?, r.string()?)))
            .collect::<Result<_, NodeError>>()?;
        Ok(Self {
            level,
            name,
            message,
            hardware_id,
            values,
        })
    }
}

/// `diagnostic_msgs/msg/DiagnosticArray`: what `/diagnostics` carries
/// (diagnostic_aggregator, rqt_robot_monitor and Foxglove read it).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct DiagnosticArray {
    /// The stamp (no frame).
    pub header: Header,
    /// One status per component.
    pub status: Vec<DiagnosticStatus>,
}

impl RosMessage for DiagnosticArray {
    const TYPE: &'static str = "diagnostic_msgs/msg/DiagnosticArray";
    fn write(&self, w: &mut CdrWriter) {
        self.header.write(w);
        w.u32(u32::try_from(self.status.len()).unwrap_or(u32::MAX));
        for s in &self.status {
            s.write(w);
        }
    }
    fn read(r: &mut CdrReader<'_>) -> Result<Self, NodeError> {
        let header = Header::read(r)?;
        // each status holds at least a level, three 4-byte lengths with
        // their NULs and a count
        let n = r.count(20)?;
        let status = (0..n)
            .map(|_| DiagnosticStatus::read(r))
            .collect::<Result<_, NodeError>>()?;
        Ok(Self { header, status })
    }
}

/// `rosgraph_msgs/msg/Clock`: simulated time (`/clock`, with
/// `use_sim_time`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Clock {
    /// The simulation's time.
    pub clock: Time,
}

impl RosMessage for Clock {
    const TYPE: &'static str = "rosgraph_msgs/msg/Clock";
    fn write(&self, w: &mut CdrWriter) {
        self.clock.write(w);
    }
    fn read(r: &mut CdrReader<'_>) -> Result<Self, NodeError> {
        Ok(Self {
            clock: Time::read(r)?,
        })
    }
}
