//! A ROS 2-facing safety-filter node over Zenoh: it sits between the
//! navigation stack's velocity command and the base driver, where Nav2 puts
//! its velocity smoother and Collision Monitor, and keeps the robot in the
//! safe set `C` of lbcbf's switching CBF filter.
//!
//! # Wire
//!
//! Topics are Zenoh keys named as zenoh-bridge-ros2dds maps ROS 2 topics
//! (the topic name without its leading slash, behind an optional prefix),
//! or as rmw_zenoh names them ([`rmw_zenoh`]: domain, name, type and type
//! hash, with liveliness tokens and attachments);
//! payloads are ROS 2 CDR (little-endian, with the 4-byte encapsulation
//! header; [`cdr`]). In: `geometry_msgs/Twist` on `cmd_vel_nav` (the
//! planner's command), `nav_msgs/Odometry` on `odom`, `nav_msgs/OccupancyGrid`
//! on `map` (or a map_server file), `sensor_msgs/LaserScan` on `scan`. Out,
//! every period: `geometry_msgs/Twist` on `cmd_vel`, and
//! `diagnostic_msgs/DiagnosticStatus` on `lbcbf/status` (the filter's
//! status, active index, `h`, the time the filter took, the reason of a
//! stop). Who may connect and what they may put is [`security`]'s: TLS,
//! plain TCP on loopback only by default, and Zenoh access control.
//!
//! # The model behind a Twist
//!
//! The filter runs the rover model `pdot = v (cos theta, sin theta)`,
//! `vdot = a`, `thetadot = omega` with inputs `u = (a, omega)` in the box
//! `|a| <= a_m`, `|omega| <= omega_m`, sampled at the node's rate `1 / T`
//! with the configured command delay and actuator lag (the filter's
//! sampled-data guarantee and predictor). A `Twist` is a speed, so
//! ([`TwistMapping`]):
//!
//! ```text
//! a_ref = sat_a((clamp(v_nav, v_max) - v_c) / T),   omega_ref = sat_omega(omega_nav)
//! v_cmd = v_c + a T,                                omega_cmd = omega
//! ```
//!
//! where `v_c` is the speed the previous command ramps the base to (set to
//! the measured speed when the node starts filtering and when the two
//! differ by more than `resync_speed`). A base that ramps its speed to each
//! setpoint over one period moves exactly as the model under a zero-order
//! hold of `a`.
//!
//! # Faults
//!
//! Any of these makes the node publish a zero `Twist` and say why on the
//! status topic; it never publishes a command computed from stale or
//! invalid data ([`SafetyNode::tick`]): no map yet; a topic with nothing
//! received, or whose latest message is older than its timeout (odometry,
//! scans, the planner's command); a malformed payload (wrong length, NaN, an
//! unknown encapsulation, cells out of range; the topic stays faulted
//! until a valid message comes); odometry in another frame than the map's;
//! a filter error (e.g. a state outside `C` when filtering starts).
//!
//! ```
//! use lbcbf_node::{NodeConfig, SafetyNode, Topic, decode};
//! use lbcbf_node::msgs::{RosMessage, Twist};
//! let mut node = SafetyNode::new(NodeConfig::default()).unwrap();
//! node.receive(Topic::Cmd, decode(Topic::Cmd, &Twist::planar(0.2, 0.0).to_cdr()), 0.0);
//! // no map, no odometry: a stop, with the reason
//! let tick = node.tick(0.02);
//! assert_eq!(tick.twist, Twist::default());
//! assert!(node.status(&tick, 0.02).message.contains("no map"));
//! ```

#![warn(missing_docs)]

pub mod cdr;
mod config;
mod diagnostics;
mod error;
mod map_builder;
mod map_input;
pub mod msgs;
pub mod rmw_zenoh;
pub mod safe_set_view;
mod safety;
#[cfg(feature = "transport")]
mod scheduling;
pub mod security;
pub mod sequence;
pub mod tf;
#[cfg(feature = "transport")]
mod transport;
mod twist_map;
pub mod viz_msgs;

pub use config::{
    Barrier, FallbackConfig, MapConfig, NodeConfig, RmwZenohConfig, Robot, Role, ScanConfig,
    TfConfig, Topics, ZenohConfig,
};
pub use diagnostics::Diagnostics;
pub use error::NodeError;
pub use map_builder::MapBuilder;
pub use map_input::{build_map, grid_of, grid_with_frame};
pub use rmw_zenoh::KeyFormat;
pub use safety::{Message, SafetyNode, StopReason, Tick, Topic, decode, decode_for};
#[cfg(feature = "transport")]
pub use scheduling::{lock_memory, runs_fifo, set_tick_priority};
pub use security::{PlainTcp, TlsConfig};
#[cfg(feature = "transport")]
pub use transport::{RunSummary, run, zenoh_config};
pub use twist_map::TwistMapping;
