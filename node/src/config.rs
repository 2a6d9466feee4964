//! The node's configuration: one YAML file (every field optional, with the
//! documented defaults below) and command-line flags on top of it.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use lbcbf_dynamics::{DynamicsError, Rover, RoverParams};
use lbcbf_filter::{
    Fallback, FilterError, FilterSettings, InvalidSetting, LinearAlpha, ModelError, Selection,
    Validate,
};
use lbcbf_grid::{ArgmaxIndex, GridError, MarginSettings};
use lbcbf_lyapunov::{LyapunovError, RoverClf, RoverClfParams};
use lbcbf_map::{MapError, MapSettings};
use lbcbf_validate::require;

use crate::error::NodeError;
use crate::rmw_zenoh::KeyFormat;
use crate::safety::Topic;
use crate::security::{PlainTcp, TlsConfig};

/// A setting out of range as [`NodeError::InvalidConfig`], named by its
/// field in the file ([`CRATE_FIELDS`]; the node's own names are fields).
fn in_file(e: InvalidSetting) -> NodeError {
    let field = CRATE_FIELDS
        .iter()
        .find(|(name, _)| *name == e.name)
        .map_or(e.name, |(_, field)| *field);
    NodeError::InvalidConfig {
        field,
        value: e.value.to_string(),
        expected: e.expected,
    }
}

/// The crates' names of the settings this file gives them, and the fields
/// they come from (the same names, in the file's sections).
const CRATE_FIELDS: &[(&str, &str)] = &[
    ("a_m", "robot.a_m"),
    ("omega_m", "robot.omega_m"),
    ("mu_v", "barrier.mu_v"),
    ("mu_theta", "barrier.mu_theta"),
    ("gamma", "barrier.gamma"),
    ("delta_t", "barrier.delta_t"),
    ("model_error", "barrier.model_error"),
    ("b", "barrier.b"),
    ("epsilon", "barrier.epsilon"),
    ("spacing_cells", "barrier.spacing_cells"),
    ("timing.slew", "barrier.slew"),
    ("timing.lookahead", "barrier.lookahead"),
    ("timing.delay", "delay"),
    ("timing.lag", "lag"),
    ("recovery_depth", "barrier.recovery_depth"),
];

/// The topics (ROS names; the Zenoh key is the name without its leading
/// slash, behind [`NodeConfig::key_prefix`]).
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Topics {
    /// The planner's command (`geometry_msgs/Twist`). Default `cmd_vel_nav`.
    pub cmd_in: String,
    /// The filtered command (`geometry_msgs/Twist`). Default `cmd_vel`.
    pub cmd_out: String,
    /// The state estimate (`nav_msgs/Odometry`). Default `odom`.
    pub odom: String,
    /// The static map (`nav_msgs/OccupancyGrid`). Default `map`.
    pub map: String,
    /// Range scans (`sensor_msgs/LaserScan`). Default `scan`.
    pub scan: String,
    /// The node's status (`diagnostic_msgs/DiagnosticStatus`). Default
    /// `lbcbf/status`.
    pub status: String,
    /// The node's diagnostics (`diagnostic_msgs/DiagnosticArray`, every
    /// `diagnostics_period`). Default `/diagnostics` (absolute: where
    /// diagnostic_aggregator reads, whatever the namespace).
    pub diagnostics: String,
    /// The safe set `C` about the robot (`nav_msgs/OccupancyGrid`, every
    /// `view.period`). Default `lbcbf/safe_set`.
    pub safe_set: String,
    /// The active CBF's level set, the braking point and the commands
    /// (`visualization_msgs/MarkerArray`, every `view.period`). Default
    /// `lbcbf/markers`.
    pub markers: String,
    /// Transforms (`tf2_msgs/TFMessage`). Default `tf`.
    pub tf: String,
    /// Static transforms (`tf2_msgs/TFMessage`). Default `tf_static`.
    pub tf_static: String,
    /// Simulated time (`rosgraph_msgs/Clock`, read with `use_sim_time`).
    /// Default `/clock`.
    pub clock: String,
    /// `cmd_in` and `cmd_out` carry `geometry_msgs/TwistStamped` (Nav2's
    /// `enable_stamped_cmd_vel`, its default from Kilted on) instead of
    /// `Twist`: the bytes do not say which. Default `false`.
    pub stamped: bool,
}

impl Default for Topics {
    fn default() -> Self {
        Self {
            cmd_in: "cmd_vel_nav".into(),
            cmd_out: "cmd_vel".into(),
            odom: "odom".into(),
            map: "map".into(),
            scan: "scan".into(),
            status: "lbcbf/status".into(),
            diagnostics: "/diagnostics".into(),
            safe_set: "lbcbf/safe_set".into(),
            markers: "lbcbf/markers".into(),
            tf: "tf".into(),
            tf_static: "tf_static".into(),
            clock: "/clock".into(),
            stamped: false,
        }
    }
}

/// The robot: a unicycle base that takes a forward speed and a turn rate.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Robot {
    /// The robot's radius \[m\] (the map's obstacles are grown by it).
    /// Default `0.2`.
    pub radius: f64,
    /// The largest acceleration the filter commands, `a_m` \[m/s²\] (also
    /// read as `a_max`). Default `0.18` (TurtleBot-like).
    #[serde(alias = "a_max")]
    pub a_m: f64,
    /// The largest turn rate, `omega_m` \[rad/s\] (also read as
    /// `omega_max`). Default `1.4`.
    #[serde(alias = "omega_max")]
    pub omega_m: f64,
    /// The base's top speed \[m/s\]: the reference is clamped to it.
    /// Default `0.22`.
    pub v_max: f64,
}

impl Default for Robot {
    fn default() -> Self {
        Self {
            radius: 0.2,
            a_m: 0.18,
            omega_m: 1.4,
            v_max: 0.22,
        }
    }
}

/// The CLF (26) and the CBF filter.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Barrier {
    /// The CLF level `b` of `W(q) = min(b, ...)` (also read as `level`).
    /// Default `0.1`.
    #[serde(alias = "level")]
    pub b: f64,
    /// `alpha(h) = gamma h`. Default `1`.
    pub gamma: f64,
    /// The CLF's speed weight `mu_v`. Default `1`.
    pub mu_v: f64,
    /// The CLF's heading weight `mu_theta`. Default `1e-3`.
    pub mu_theta: f64,
    /// The margin `epsilon > 0` subtracted from `W(q)`. Default `1e-6`.
    pub epsilon: f64,
    /// The grid spacing of `Q` in map cells. Default `1`.
    pub spacing_cells: usize,
    /// The CBF switching interval `delta_t` \[s\]. Default `0.01`.
    pub delta_t: f64,
    /// The command's slew limit (`lbcbf_filter::TimingSettings::slew`: the
    /// command crosses `U` in at least `1 / slew` seconds; `0`: none).
    /// Default `0`.
    pub slew: f64,
    /// The braking look-ahead's horizon \[s\]
    /// (`lbcbf_filter::TimingSettings::lookahead`: an input is kept only if
    /// braking after its period keeps `h >= 0` that long on the model;
    /// `0`: none). Five told lags and a period see what a lag commits.
    /// Default `0`.
    pub lookahead: f64,
    /// A bound on the base's model error per state component `[x, y, v,
    /// theta]` (\[m/s, m/s, m/s^2, rad/s\];
    /// `lbcbf_filter::ModelError`): what the base does beyond the model
    /// with the told delay and lag, as `sim/mujoco/identify.py` measures
    /// it. Default zeros.
    pub model_error: [f64; 4],
    /// What the filter applies when no input meets the CBF condition
    /// (`lbcbf_filter::Fallback`): `ascent` (the paper's: steer back into
    /// the safe set) or `brake` (full braking without turning; the robot
    /// comes to rest and stays there until the safe set returns). `brake`
    /// goes with `scan.person_speed`. Default `ascent`.
    pub fallback: FallbackConfig,
    /// How far outside the safe set (in units of `h`) a (re)start may be
    /// and still be filtered, back into it, rather than refused
    /// (`lbcbf_filter::FilterSettings::recovery_depth`): a stop while the
    /// planner drives at an obstacle can leave the coasting base just
    /// outside `C` (`h` about `-3e-4` in the harness), where every restart
    /// would otherwise be refused for good. `0`: refused. Default `0.002`.
    pub recovery_depth: f64,
}

/// `barrier.fallback`, as the YAML file spells it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FallbackConfig {
    /// [`Fallback::Ascent`].
    #[default]
    Ascent,
    /// [`Fallback::Brake`].
    Brake,
}

impl From<FallbackConfig> for Fallback {
    fn from(f: FallbackConfig) -> Self {
        match f {
            FallbackConfig::Ascent => Fallback::Ascent,
            FallbackConfig::Brake => Fallback::Brake,
        }
    }
}

impl Default for Barrier {
    fn default() -> Self {
        Self {
            b: 0.1,
            gamma: 1.0,
            mu_v: 1.0,
            mu_theta: 1e-3,
            epsilon: 1e-6,
            spacing_cells: 1,
            delta_t: 0.01,
            slew: 0.0,
            lookahead: 0.0,
            model_error: [0.0; 4],
            fallback: FallbackConfig::Ascent,
            recovery_depth: 0.002,
        }
    }
}

/// The map.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MapConfig {
    /// A map_server YAML to load at start instead of waiting for the map
    /// topic. Default none.
    pub file: Option<PathBuf>,
    /// The map's frame when loaded from a file. Default `map`.
    pub frame: String,
    /// Unknown cells are obstacles. Default `true`.
    pub unknown_is_obstacle: bool,
    /// An `OccupancyGrid` cell `>=` this (percent) is occupied. Default `65`.
    pub occupied_thresh: i8,
    /// A cell `<=` this (percent, `>= 0`) is free; between the two, unknown.
    /// Default `25`.
    pub free_thresh: i8,
    /// A map message with more cells is refused (a stop that says so): its
    /// `W(q)` would take memory and time the robot does not have. Default
    /// `4_000_000` (2,000 x 2,000 cells: 100 m x 100 m at 5 cm; Nav2's
    /// largest example map has 1.7 M).
    pub max_cells: usize,
}

impl Default for MapConfig {
    fn default() -> Self {
        Self {
            file: None,
            frame: "map".into(),
            unknown_is_obstacle: true,
            occupied_thresh: 65,
            free_thresh: 25,
            max_cells: 4_000_000,
        }
    }
}

/// The range scanner.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScanConfig {
    /// Use scans (and stop when they are stale). Default `true`.
    pub enabled: bool,
    /// The radius of each hit's disk \[m\]: the range noise plus the robot's
    /// motion between the scan and the tick. Default `0.05`.
    pub hit_radius: f64,
    /// The scanner's pose on the robot `(x, y, yaw)` \[m, m, rad\], used
    /// while TF gives no transform from the base frame to the scan's
    /// frame. Default `(0, 0, 0)`.
    pub offset: [f64; 3],
    /// A scan with more beams is refused (a stop that says so). Default
    /// `8192` (2-D scanners give 360 to about 2,000).
    pub max_beams: usize,
    /// The people's top walking speed \[m/s\] (`0`: none told). When
    /// positive, the returns the map explains (within `hit_radius` and a
    /// cell of an obstacle cell) are dropped, and every other return's
    /// disk grows by [`NodeConfig::walk_margin`]: how far a person walks
    /// while the robot stops from its current speed. A person who walks on
    /// into the robot then meets it at rest. Default `0`.
    pub person_speed: f64,
}

impl Default for ScanConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            hit_radius: 0.05,
            offset: [0.0; 3],
            max_beams: 8192,
            person_speed: 0.0,
        }
    }
}

/// Transforms (`/tf`, `/tf_static`): where the robot is in the map when
/// its odometry is in the odometry frame (a stock ROS 2 base: `odom ->
/// base_footprint` from the base, `map -> odom` from AMCL or SLAM), and
/// where the scanner is on the robot.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TfConfig {
    /// Read `/tf` and `/tf_static`. Default `true`.
    pub enabled: bool,
    /// The odometry frame: odometry in this frame is placed in the map by
    /// the transform `map -> odom`. Default `odom`.
    pub odom_frame: String,
    /// The robot's base frame: the scanner's pose is the transform from it
    /// to the scan's frame. Default `base_footprint`.
    pub base_frame: String,
    /// A dynamic transform older than this stops the robot \[s\]. Default
    /// `0.5` (AMCL publishes `map -> odom` at 10-20 Hz and whenever it
    /// updates).
    pub timeout: f64,
    /// A change of `map -> odom` between two ticks larger than this (in
    /// metres, or radians of heading) is a relocalisation: the filter
    /// restarts from the new pose, which must lie in `C` \[m | rad\].
    /// Default `0.05`.
    pub jump: f64,
    /// The most child frames kept (`/tf` and `/tf_static` together): a
    /// transform for a new frame beyond them is refused and counted in the
    /// status (`tf_refused_full`). Default `256`.
    pub max_frames: usize,
}

impl Default for TfConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            odom_frame: "odom".into(),
            base_frame: "base_footprint".into(),
            timeout: 0.5,
            jump: 0.05,
            max_frames: crate::tf::TfBuffer::DEFAULT_MAX_FRAMES,
        }
    }
}

/// Zenoh: endpoints, TLS and who may talk to the node ([`crate::security`]).
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ZenohConfig {
    /// Endpoints to listen on (e.g. `tcp/127.0.0.1:7447`). Default none.
    pub listen: Vec<String>,
    /// Endpoints to connect to (a zenoh router, rmw_zenoh's `rmw_zenohd`,
    /// or zenoh-bridge-ros2dds). Default none.
    pub connect: Vec<String>,
    /// Multicast scouting (finding peers on the LAN). Default `false`: only
    /// the endpoints above.
    pub multicast_scouting: bool,
    /// Gossip scouting (learning peers from the peers connected). Default
    /// `false`: a peer the node reaches cannot point it at others.
    pub gossip_scouting: bool,
    /// TLS certificates for `tls/` endpoints (mutual TLS by default).
    /// Default none: no `tls/` endpoint.
    pub tls: Option<TlsConfig>,
    /// Where plain `tcp/` endpoints are allowed: `loopback` (default),
    /// `any` or `off`.
    pub plain_tcp: PlainTcp,
    /// Zenoh access control on the node's session: peers may put only on
    /// its inputs and subscribe only to its outputs. Default `true`.
    pub access_control: bool,
    /// With mutual TLS: only peers whose certificate has one of these
    /// common names may talk to the node. Default empty: every peer that
    /// reaches an endpoint (and, with mutual TLS, holds a certificate
    /// signed by the CA).
    pub allowed_peers: Vec<String>,
    /// With mutual TLS: who may put what (instead of `allowed_peers`).
    /// Each role is bound to certificate common names and names the inputs
    /// its peers may put on; every role may subscribe to the outputs; a
    /// peer of no role is refused. Default none.
    pub roles: Vec<Role>,
}

/// A role of `zenoh.roles`: e.g. `{name: planner, cert_common_names:
/// [nav2-host], put: [cmd]}`.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Role {
    /// The role's name (`[A-Za-z0-9_-]`, unique).
    pub name: String,
    /// The common names of its peers' certificates.
    pub cert_common_names: Vec<String>,
    /// The inputs it may put on: `cmd`, `odom`, `scan`, `map`, `tf`,
    /// `tf_static` (none: a viewer, which receives the outputs only).
    #[serde(default)]
    pub put: Vec<Topic>,
}

impl Default for ZenohConfig {
    fn default() -> Self {
        Self {
            listen: Vec::new(),
            connect: Vec::new(),
            multicast_scouting: false,
            gossip_scouting: false,
            tls: None,
            plain_tcp: PlainTcp::Loopback,
            access_control: true,
            allowed_peers: Vec::new(),
            roles: Vec::new(),
        }
    }
}

/// rmw_zenoh's naming of the node (with `key_format: rmw_zenoh`).
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RmwZenohConfig {
    /// The ROS domain id (`ROS_DOMAIN_ID`). Default `0`.
    pub domain_id: u32,
    /// The node's name in the ROS graph (letters, digits, `_`; not
    /// starting with a digit). Default `lbcbf_safety_filter`.
    pub node_name: String,
}

impl Default for RmwZenohConfig {
    fn default() -> Self {
        Self {
            domain_id: 0,
            node_name: "lbcbf_safety_filter".into(),
        }
    }
}

/// The whole configuration, with documented defaults; [`NodeConfig::validate`]
/// checks every range.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NodeConfig {
    /// Topics.
    pub topics: Topics,
    /// A prefix for every key (a namespace, as zenoh-bridge-ros2dds's
    /// `--namespace`; with rmw_zenoh, the node's ROS namespace), without
    /// slashes at either end. Default empty.
    pub key_prefix: String,
    /// The key format: `bridge` (zenoh-bridge-ros2dds's topic names, the
    /// default) or `rmw_zenoh` (ROS 2's Zenoh middleware: domain, name,
    /// type and hash, liveliness tokens, attachments).
    pub key_format: KeyFormat,
    /// rmw_zenoh's domain id and node name.
    pub rmw_zenoh: RmwZenohConfig,
    /// The control rate \[Hz\], in `[1, 1000]`. Default `50`.
    pub rate_hz: f64,
    /// The command delay the filter compensates \[s\], `>= 0` (every time in
    /// this file is in seconds). Default `0`.
    pub delay: f64,
    /// The base's first-order lag time constant \[s\], `>= 0`. Default `0`.
    pub lag: f64,
    /// Odometry older than this stops the robot \[s\]. Default `0.2`.
    pub odom_timeout: f64,
    /// Scans older than this stop the robot \[s\]. Default `0.5`.
    pub scan_timeout: f64,
    /// A planner command older than this (or none yet) is no command: the
    /// node is idle \[s\]. Default `0.5`.
    pub cmd_timeout: f64,
    /// Idle, the node publishes zero commands for this long, then nothing
    /// until the planner commands again (as Nav2's Collision Monitor's
    /// parameter of this name), so that teleop, docking or a `twist_mux`
    /// behind it own the base meanwhile \[s\], `>= 0`. Default `2`.
    pub stop_pub_timeout: f64,
    /// How often the node publishes `/diagnostics` \[s\], `> 0`: the worst
    /// level of the ticks since the last one, and the filter's key values.
    /// Default `1` (diagnostic_updater's period).
    pub diagnostics_period: f64,
    /// Inputs are aged by their own stamps: odometry, scans and `/tf`
    /// count from their header's stamp on the node's wall clock (ROS time),
    /// so that queued or replayed old data is stale however late it
    /// arrives, and a stamp ahead of the clock by more than
    /// `stamp_tolerance` is refused; a `TwistStamped` command whose stamp
    /// differs from the clock by more than `cmd_timeout` stops the robot.
    /// An unset stamp (zero) is aged by arrival. Default `true`; set `false`
    /// under simulated time (`use_sim_time`) or when the publishers' clocks
    /// are not synchronised with the node's.
    pub check_stamps: bool,
    /// How far ahead of the node's clock a stamp may be \[s\], `>= 0`
    /// (clocks synchronised across computers differ by a few ms). Default
    /// `0.05`.
    pub stamp_tolerance: f64,
    /// Simulated time, as ROS 2's `use_sim_time`: the node's clock is
    /// `/clock` (`topics.clock`, `rosgraph_msgs/Clock`, as Gazebo and
    /// Isaac publish it). It ticks every `1 / rate_hz` of that clock,
    /// ages its inputs and compares their stamps by it, and stamps its
    /// outputs with it; before the first `/clock` it stops (at the wall
    /// clock's rate). Default `false`: the wall clock.
    pub use_sim_time: bool,
    /// Odometry whose frame is neither the map's nor, with TF, the
    /// odometry frame stops the robot. Default `true`.
    pub check_frames: bool,
    /// Re-anchor the commanded speed on the measured one when they differ
    /// by more than this \[m/s\]. Default `0.05`.
    pub resync_speed: f64,
    /// The real-time priority (`SCHED_FIFO`, 1 to 99) of the thread that
    /// runs the ticks, as ROS 2's real-time executors run theirs (Linux;
    /// needs `CAP_SYS_NICE` or an `rtprio` limit). Absent, the default:
    /// normal scheduling. Refused by the operating system, the node does
    /// not start.
    pub tick_priority: Option<u8>,
    /// Lock the node's memory in RAM (`mlockall`: the pages it has, and
    /// every page it touches later, as it is touched), so that no page the
    /// ticks use is reclaimed by the kernel and faulted back in during a
    /// tick, as ROS 2's real-time guidance does. Linux; needs
    /// `CAP_IPC_LOCK` or a memlock limit above the node's memory (tens of
    /// MiB). Refused, the node does not start. Default `false`.
    pub lock_memory: bool,
    /// The robot.
    pub robot: Robot,
    /// The CLF and the filter.
    pub barrier: Barrier,
    /// The map.
    pub map: MapConfig,
    /// The scanner.
    pub scan: ScanConfig,
    /// Transforms.
    pub tf: TfConfig,
    /// The safe set and markers for RViz and Foxglove.
    pub view: crate::safe_set_view::ViewConfig,
    /// Zenoh.
    pub zenoh: ZenohConfig,
}

impl Default for NodeConfig {
    fn default() -> Self {
        Self {
            topics: Topics::default(),
            key_prefix: String::new(),
            key_format: KeyFormat::Bridge,
            rmw_zenoh: RmwZenohConfig::default(),
            rate_hz: 50.0,
            delay: 0.0,
            lag: 0.0,
            odom_timeout: 0.2,
            scan_timeout: 0.5,
            cmd_timeout: 0.5,
            stop_pub_timeout: 2.0,
            diagnostics_period: 1.0,
            check_stamps: true,
            stamp_tolerance: 0.05,
            use_sim_time: false,
            check_frames: true,
            resync_speed: 0.05,
            tick_priority: None,
            lock_memory: false,
            robot: Robot::default(),
            barrier: Barrier::default(),
            map: MapConfig::default(),
            scan: ScanConfig::default(),
            tf: TfConfig::default(),
            view: Default::default(),
            zenoh: ZenohConfig::default(),
        }
    }
}

impl NodeConfig {
    /// Reads the YAML file `path` (missing fields take their defaults) and
    /// validates it. A relative `map.file` or TLS file is resolved against
    /// the file's folder.
    pub fn load(path: &Path) -> Result<Self, NodeError> {
        let file_error = |message: String| NodeError::ConfigFile {
            path: path.to_path_buf(),
            message,
        };
        let text = std::fs::read_to_string(path).map_err(|e| file_error(e.to_string()))?;
        let mut cfg: Self = serde_saphyr::from_str(&text).map_err(|e| file_error(e.to_string()))?;
        let folder = path.parent().unwrap_or(Path::new(""));
        let resolve = |f: &mut PathBuf| {
            if f.is_relative() {
                *f = folder.join(&*f);
            }
        };
        if let Some(f) = &mut cfg.map.file {
            resolve(f);
        }
        if let Some(t) = &mut cfg.zenoh.tls {
            for f in [&mut t.root_ca, &mut t.certificate, &mut t.private_key] {
                resolve(f);
            }
        }
        cfg.validate()?;
        Ok(cfg)
    }

    /// The filter's timing: the rate, the told delay and lag, the slew,
    /// the braking look-ahead.
    pub fn timing(&self) -> lbcbf_filter::TimingSettings {
        lbcbf_filter::TimingSettings {
            slew: self.barrier.slew,
            lookahead: self.barrier.lookahead,
            ..lbcbf_filter::TimingSettings::sampled(self.rate_hz, self.delay, self.lag)
        }
    }

    /// The filter's model-error bound (`barrier.model_error`).
    pub fn model_error(&self) -> Result<ModelError<4>, NodeError> {
        Ok(ModelError::new(&self.barrier.model_error)?)
    }

    /// The control period `T = 1 / rate_hz` \[s\].
    pub fn period(&self) -> f64 {
        1.0 / self.rate_hz
    }

    /// How far a person walking at `scan.person_speed` gets while the robot
    /// stops from `speed` \[m/s\] at `robot.a_m`, after the command's
    /// latency (`delay` and one period) and the scan's age `scan_age` \[s\]
    /// \[m\]; `0` when no speed is told. A scan return the map does not
    /// explain is grown by this, so that the robot stays where it can stop
    /// before the person reaches it. It grows with the robot's speed: a
    /// robot at rest keeps only the latency's share.
    pub fn walk_margin(&self, speed: f64, scan_age: f64) -> f64 {
        self.scan.person_speed
            * (speed.abs() / self.robot.a_m + self.delay + self.period() + scan_age.max(0.0))
    }

    /// The Zenoh key of a topic: the name without leading or trailing
    /// slashes, behind the prefix (zenoh-bridge-ros2dds's mapping).
    pub fn key(&self, topic: &str) -> String {
        let t = topic.trim_matches('/');
        let p = self.key_prefix.trim_matches('/');
        if p.is_empty() {
            t.to_string()
        } else {
            format!("{p}/{t}")
        }
    }

    /// The Zenoh key of `topic`, of type `ros_type`, in the configured
    /// key format.
    pub fn topic_key(&self, topic: &str, ros_type: &str) -> String {
        match self.key_format {
            KeyFormat::Bridge => self.key(topic),
            KeyFormat::RmwZenoh => crate::rmw_zenoh::topic_key(self, topic, ros_type),
        }
    }

    /// Whether the node subscribes to `topic` (no scan without the scan
    /// layer, no map topic with a map file, no TF without TF).
    pub fn subscribes(&self, topic: Topic) -> bool {
        match topic {
            Topic::Scan => self.scan.enabled,
            Topic::Map => self.map.file.is_none(),
            Topic::Tf | Topic::TfStatic => self.tf.enabled,
            Topic::Clock => self.use_sim_time,
            Topic::Cmd | Topic::Odom => true,
        }
    }

    /// The rover model's parameters (`robot.a_m`, `robot.omega_m`).
    pub fn rover_params(&self) -> RoverParams {
        RoverParams {
            a_m: self.robot.a_m,
            omega_m: self.robot.omega_m,
        }
    }

    /// The CLF's parameters (`robot.a_m`, `barrier.mu_v`,
    /// `barrier.mu_theta`).
    pub fn clf_params(&self) -> RoverClfParams {
        RoverClfParams {
            a_m: self.robot.a_m,
            mu_v: self.barrier.mu_v,
            mu_theta: self.barrier.mu_theta,
            ..Default::default()
        }
    }

    /// The filter's settings: `barrier.gamma`, `barrier.delta_t`, the
    /// timing, `barrier.fallback`.
    pub fn filter_settings(&self) -> FilterSettings<LinearAlpha> {
        FilterSettings {
            alpha: LinearAlpha {
                gamma: self.barrier.gamma,
            },
            delta_t: self.barrier.delta_t,
            selection: Selection::MaxH,
            timing: self.timing(),
            fallback: self.barrier.fallback.into(),
            recovery_depth: self.barrier.recovery_depth,
            ..Default::default()
        }
    }

    /// How the map becomes grid points (`map.unknown_is_obstacle`,
    /// `barrier.spacing_cells`).
    pub fn map_settings(&self) -> MapSettings {
        MapSettings {
            unknown_is_obstacle: self.map.unknown_is_obstacle,
            spacing_cells: self.barrier.spacing_cells,
        }
    }

    /// The margin map's settings: the level `b` (`barrier.b`) and
    /// `barrier.epsilon`, the branch-and-bound argmax index (which the scan
    /// layer updates).
    pub fn margin_settings(&self) -> MarginSettings {
        MarginSettings {
            b: self.barrier.b,
            epsilon: self.barrier.epsilon,
            argmax_index: ArgmaxIndex::BranchAndBound,
            ..Default::default()
        }
    }

    /// Runs each crate's own validation on what this configuration gives
    /// it; a rejected value is [`NodeError::InvalidConfig`] under the
    /// field's name in this file, with the crate's range.
    fn crate_settings(&self) -> Result<(), NodeError> {
        Rover::new(self.rover_params()).map_err(|e| match e {
            DynamicsError::InvalidSetting(s) => in_file(s),
            e => e.into(),
        })?;
        RoverClf::new(self.clf_params()).map_err(|e| match e {
            LyapunovError::InvalidSetting(s) => in_file(s),
            e => e.into(),
        })?;
        let filter = |e| match e {
            FilterError::InvalidSetting(s) => in_file(s),
            e => NodeError::from(e),
        };
        self.filter_settings().validate().map_err(filter)?;
        ModelError::<4>::new(&self.barrier.model_error).map_err(filter)?;
        self.margin_settings().validate().map_err(|e| match e {
            GridError::InvalidSetting(s) => in_file(s),
            e => MapError::from(e).into(),
        })?;
        self.map_settings().validate().map_err(|e| match e {
            MapError::InvalidSetting(s) => in_file(s),
            e => e.into(),
        })?;
        Ok(())
    }

    /// Checks every field against its documented range (the node's own
    /// with the validation kit, the rest by the crates that use them).
    pub fn validate(&self) -> Result<(), NodeError> {
        let check =
            |ok, field, value, expected| require(ok, field, value, expected).map_err(in_file);
        let pos = |v: f64| v > 0.0 && v.is_finite();
        let nonneg = |v: f64| v >= 0.0 && v.is_finite();
        // the node's own fields: its rate, its
        // timeouts, the Twist mapping's speed bound, TF
        check(
            (1.0..=1000.0).contains(&self.rate_hz),
            "rate_hz",
            self.rate_hz,
            "1 <= rate_hz <= 1000",
        )?;
        if let Some(p) = self.tick_priority {
            check(
                (1..=99).contains(&p),
                "tick_priority",
                f64::from(p),
                "1 <= tick_priority <= 99 (SCHED_FIFO)",
            )?;
        }
        for (field, v) in [
            ("odom_timeout", self.odom_timeout),
            ("scan_timeout", self.scan_timeout),
            ("cmd_timeout", self.cmd_timeout),
            ("diagnostics_period", self.diagnostics_period),
            ("resync_speed", self.resync_speed),
            ("robot.v_max", self.robot.v_max),
            ("tf.timeout", self.tf.timeout),
            ("tf.jump", self.tf.jump),
        ] {
            check(pos(v), field, v, "> 0 and finite")?;
        }
        check(
            nonneg(self.stamp_tolerance),
            "stamp_tolerance",
            self.stamp_tolerance,
            ">= 0 and finite",
        )?;
        check(
            nonneg(self.stop_pub_timeout),
            "stop_pub_timeout",
            self.stop_pub_timeout,
            ">= 0 and finite",
        )?;
        // the robot disk and the scan's hit radius reach the crates only
        // with a map and a scan: checked here so that a bad file fails at
        // start, not at the first map
        check(
            nonneg(self.robot.radius),
            "robot.radius",
            self.robot.radius,
            ">= 0 and finite",
        )?;
        check(
            nonneg(self.scan.hit_radius),
            "scan.hit_radius",
            self.scan.hit_radius,
            ">= 0 and finite",
        )?;
        check(
            nonneg(self.scan.person_speed),
            "scan.person_speed",
            self.scan.person_speed,
            ">= 0 and finite",
        )?;
        check(
            self.scan.offset.iter().all(|v| v.is_finite()),
            "scan.offset",
            f64::NAN,
            "finite",
        )?;
        // everything the crates own, checked by the crates, each error named
        // by its field in this file
        self.crate_settings()?;
        let (o, f) = (self.map.occupied_thresh, self.map.free_thresh);
        check(
            (0..=100).contains(&f) && f < o && o <= 100,
            "map.free_thresh/occupied_thresh",
            f64::from(f),
            "0 <= free_thresh < occupied_thresh <= 100",
        )?;
        for t in [
            &self.topics.cmd_in,
            &self.topics.cmd_out,
            &self.topics.odom,
            &self.topics.map,
            &self.topics.scan,
            &self.topics.status,
            &self.topics.diagnostics,
            &self.topics.safe_set,
            &self.topics.markers,
            &self.topics.tf,
            &self.topics.tf_static,
            &self.topics.clock,
        ] {
            let k = t.trim_matches('/');
            if k.is_empty() || k.contains(['*', '$', '?', '#']) {
                return Err(NodeError::InvalidConfig {
                    field: "topics",
                    value: t.clone(),
                    expected: "a ROS topic name (no wildcards)",
                });
            }
        }
        for (field, v) in [
            ("map.max_cells", self.map.max_cells),
            ("scan.max_beams", self.scan.max_beams),
            ("tf.max_frames", self.tf.max_frames),
        ] {
            check(v >= 1, field, v as f64, ">= 1")?;
        }
        self.view.validate()?;
        crate::security::validate(self)?;
        let name = &self.rmw_zenoh.node_name;
        if name.is_empty()
            || name.starts_with(|c: char| c.is_ascii_digit())
            || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        {
            return Err(NodeError::InvalidConfig {
                field: "rmw_zenoh.node_name",
                value: name.clone(),
                expected: "a ROS node name (letters, digits, _; not starting with a digit)",
            });
        }
        for (field, f) in [
            ("tf.odom_frame", &self.tf.odom_frame),
            ("tf.base_frame", &self.tf.base_frame),
        ] {
            if f.trim_start_matches('/').is_empty() {
                return Err(NodeError::InvalidConfig {
                    field,
                    value: f.clone(),
                    expected: "a frame name",
                });
            }
        }
        Ok(())
    }
}
