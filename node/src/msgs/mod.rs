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

mod diagnostic;
mod geometry;
mod nav;
mod sensor;

pub use diagnostic::{DiagnosticArray, DiagnosticStatus};
pub use geometry::{TfMessage, TransformStamped, Twist, TwistStamped};
pub use nav::{OccupancyGridMsg, Odometry};
pub use sensor::LaserScan;
