//! `geometry_msgs` and `tf2_msgs`: commands and transforms.

use super::{Header, RosMessage, Time, finite, unit_quaternion};
use crate::cdr::{CdrReader, CdrWriter};
use crate::error::NodeError;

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
    pub(super) fn write_fields(&self, w: &mut CdrWriter) {
        w.f64s(&self.linear);
        w.f64s(&self.angular);
    }
    pub(super) fn read_fields(
        r: &mut CdrReader<'_>,
        what: &'static str,
    ) -> Result<Self, NodeError> {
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
