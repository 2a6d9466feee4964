//! The node's logic, without the network: messages in, one filtered
//! command and one status out per tick. Deterministic (the caller passes
//! the time), so every fault can be tested without Zenoh.

use std::time::Instant;

use lbcbf_dynamics::Rover;
use lbcbf_filter::{FilterBuilder, FilterStatus, LinearAlpha, SwitchingFilter};
use lbcbf_grid::MarginMap;
use lbcbf_lyapunov::RoverClf;
use lbcbf_map::OccupancyGrid;
use nalgebra::{Vector2, Vector4};

use crate::config::NodeConfig;
use crate::error::NodeError;
use crate::map_input::grid_with_frame;
use crate::msgs::{
    Clock, DiagnosticStatus, LaserScan, OccupancyGridMsg, Odometry, RosMessage, TfMessage, Time,
    Twist, TwistStamped,
};
use crate::safe_set_view::{StepView, markers, safe_set_grid};
use crate::tf::{Pose2, TfBuffer, TfError};
use crate::twist_map::TwistMapping;
use crate::viz_msgs::MarkerArray;

/// The node's inputs (in a configuration, by their role: `cmd`, `odom`,
/// `scan`, `map`, `tf`, `tf_static`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Topic {
    /// The planner's command.
    Cmd,
    /// The state estimate.
    Odom,
    /// Range scans.
    Scan,
    /// The static map.
    Map,
    /// Transforms (`/tf`).
    Tf,
    /// Static transforms (`/tf_static`).
    TfStatic,
    /// Simulated time (`/clock`, with `use_sim_time`).
    Clock,
}

impl Topic {
    /// Whether the topic is latched (published once, transient local: the
    /// map and the static transforms), so that a bad message after a good
    /// one must not stop the robot for good.
    pub fn is_latched(self) -> bool {
        matches!(self, Topic::Map | Topic::TfStatic)
    }

    /// Every input topic.
    pub const ALL: [Topic; 7] = [
        Topic::Cmd,
        Topic::Odom,
        Topic::Scan,
        Topic::Map,
        Topic::Tf,
        Topic::TfStatic,
        Topic::Clock,
    ];

    /// The topic's name in the configuration.
    pub fn name(self, cfg: &NodeConfig) -> &str {
        match self {
            Topic::Cmd => &cfg.topics.cmd_in,
            Topic::Odom => &cfg.topics.odom,
            Topic::Scan => &cfg.topics.scan,
            Topic::Map => &cfg.topics.map,
            Topic::Tf => &cfg.topics.tf,
            Topic::TfStatic => &cfg.topics.tf_static,
            Topic::Clock => &cfg.topics.clock,
        }
    }

    fn slot(self) -> usize {
        self as usize
    }

    /// The topic's role, whatever its configured name (`cmd`, `odom`,
    /// `scan`, `map`, `tf`, `tf_static`).
    pub fn role(self) -> &'static str {
        match self {
            Topic::Cmd => "cmd",
            Topic::Odom => "odom",
            Topic::Scan => "scan",
            Topic::Map => "map",
            Topic::Tf => "tf",
            Topic::TfStatic => "tf_static",
            Topic::Clock => "clock",
        }
    }
}

/// A decoded input message.
#[derive(Debug, Clone, PartialEq)]
pub enum Message {
    /// A `Twist` on the command topic.
    Cmd(Twist),
    /// An `Odometry`.
    Odom(Box<Odometry>),
    /// A `LaserScan`.
    Scan(LaserScan),
    /// An `OccupancyGrid`.
    Map(OccupancyGridMsg),
    /// A `TwistStamped` on the command topic (`topics.stamped`).
    CmdStamped(TwistStamped),
    /// A `TFMessage` (on `/tf` or `/tf_static`).
    Tf(TfMessage),
    /// A `Clock` (on `/clock`).
    Clock(Clock),
}

/// Decodes a payload received on `topic`, the command as a `Twist` (never
/// panics). [`decode_for`] reads the command's type from the configuration.
pub fn decode(topic: Topic, payload: &[u8]) -> Result<Message, NodeError> {
    decode_as(topic, payload, false)
}

/// Decodes a payload received on `topic` as `cfg` says: the command is a
/// `TwistStamped` when `topics.stamped` is set; a map of more than
/// `map.max_cells` cells or a scan of more than `scan.max_beams` beams is
/// an error (never panics).
pub fn decode_for(cfg: &NodeConfig, topic: Topic, payload: &[u8]) -> Result<Message, NodeError> {
    let msg = decode_as(topic, payload, cfg.topics.stamped)?;
    // sizes the node refuses: a map or a scan larger than configured
    let too_large = |what, field, n: usize, max: usize| {
        Err(NodeError::InvalidMessage {
            what,
            field,
            message: format!("{n} exceed the configured maximum {max}"),
        })
    };
    match &msg {
        Message::Map(m) if m.data.len() > cfg.map.max_cells => too_large(
            OccupancyGridMsg::TYPE,
            "data",
            m.data.len(),
            cfg.map.max_cells,
        ),
        Message::Scan(s) if s.ranges.len() > cfg.scan.max_beams => too_large(
            LaserScan::TYPE,
            "ranges",
            s.ranges.len(),
            cfg.scan.max_beams,
        ),
        _ => Ok(msg),
    }
}

fn decode_as(topic: Topic, payload: &[u8], stamped: bool) -> Result<Message, NodeError> {
    Ok(match topic {
        Topic::Cmd if stamped => Message::CmdStamped(TwistStamped::from_cdr(payload)?),
        Topic::Cmd => Message::Cmd(Twist::from_cdr(payload)?),
        Topic::Odom => Message::Odom(Box::new(Odometry::from_cdr(payload)?)),
        Topic::Scan => Message::Scan(LaserScan::from_cdr(payload)?),
        Topic::Map => Message::Map(OccupancyGridMsg::from_cdr(payload)?),
        Topic::Tf | Topic::TfStatic => Message::Tf(TfMessage::from_cdr(payload)?),
        Topic::Clock => Message::Clock(Clock::from_cdr(payload)?),
    })
}

/// Why the node publishes a stop.
#[derive(Debug, Clone, PartialEq)]
pub enum StopReason {
    /// No map yet (none received, or being built).
    NoMap,
    /// Nothing received yet on a topic.
    Missing(Topic),
    /// The latest message on a topic is older than its timeout.
    Stale {
        /// The topic.
        topic: Topic,
        /// Its age \[s\].
        age: f64,
        /// The timeout \[s\].
        timeout: f64,
    },
    /// The latest payload on a topic was malformed (until a valid one comes).
    Malformed {
        /// The topic.
        topic: Topic,
        /// The decoder's error.
        error: String,
    },
    /// The odometry's frame is not the map's.
    FrameMismatch {
        /// The odometry's frame.
        odom: String,
        /// The map's frame.
        map: String,
    },
    /// A transform the node needs is missing or stale (TF).
    Transform {
        /// The parent frame.
        parent: String,
        /// The child frame.
        child: String,
        /// Missing, or stale with its age.
        error: TfError,
    },
    /// The filter could not run (e.g. the state is outside `C`).
    Filter(String),
    /// The node is ending (a signal, a transport error, a panic): its last
    /// command, a stop.
    Exit(String),
}

impl StopReason {
    /// A one-line description naming the topic.
    pub fn describe(&self, cfg: &NodeConfig) -> String {
        match self {
            StopReason::NoMap => format!("no map (waiting for `{}`)", cfg.topics.map),
            StopReason::Missing(t) => format!("nothing received on `{}`", t.name(cfg)),
            StopReason::Stale {
                topic,
                age,
                timeout,
            } => format!(
                "`{}` stale: {:.3} s old (timeout {timeout} s)",
                topic.name(cfg),
                age
            ),
            StopReason::Malformed { topic, error } => {
                format!("malformed message on `{}`: {error}", topic.name(cfg))
            }
            StopReason::FrameMismatch { odom, map } => format!(
                "odometry frame `{odom}` is neither the map frame `{map}` nor the odometry frame `{}`",
                cfg.tf.odom_frame
            ),
            StopReason::Transform {
                parent,
                child,
                error,
            } => match error {
                TfError::Missing => format!("no transform `{parent}` -> `{child}` (TF)"),
                TfError::Stale { age } => format!(
                    "transform `{parent}` -> `{child}` stale: {age:.3} s old (timeout {} s)",
                    cfg.tf.timeout
                ),
            },
            StopReason::Filter(e) => format!("filter: {e}"),
            StopReason::Exit(why) => format!("the node is ending: {why}"),
        }
    }
}

/// One tick's output.
#[derive(Debug, Clone, PartialEq)]
pub struct Tick {
    /// The command to publish (zero on a stop).
    pub twist: Twist,
    /// Why the node stops (`None`: `twist` is the filter's).
    pub stop: Option<StopReason>,
    /// The filter's status when it ran.
    pub status: Option<FilterStatus>,
    /// The active index, `h_j` and whether the step's guarantee holds.
    pub active: Option<(usize, f64, bool)>,
    /// The filter's time in this tick (scan update + step) \[µs\].
    pub filter_us: f64,
    /// The commanded speed was clamped to `v_max`.
    pub speed_clamped: bool,
    /// The age of the planner command used \[s\].
    pub cmd_age: f64,
    /// No planner command (none yet, or none for `cmd_timeout`): the node
    /// is idle, `twist` is zero (with `stop` set if another input is at
    /// fault meanwhile).
    pub idle: bool,
    /// Whether to publish `twist`: `false` once idle for longer than
    /// `stop_pub_timeout`, so that another source may drive the base.
    pub publish: bool,
}

#[derive(Debug, Clone, Default)]
struct Slot {
    /// When the latest valid message came.
    at: Option<f64>,
    /// The latest payload's error, until a valid one comes.
    fault: Option<String>,
    /// On a latched topic (`map`, `tf_static`: published once), a bad
    /// message after a good one: its error and how many came. The last
    /// good one is kept.
    rejected: Option<(String, u64)>,
}

impl Slot {
    /// A bad message: on a latched topic that had a good one, rejected
    /// (the good one is kept); otherwise the topic is faulted.
    fn bad(&mut self, topic: Topic, error: String) {
        if topic.is_latched() && self.at.is_some() {
            self.reject(error);
        } else {
            self.fault = Some(error);
        }
    }

    /// Counts a rejected message and keeps its error (the latest).
    fn reject(&mut self, error: String) {
        let count = self.rejected.as_ref().map_or(0, |r| r.1) + 1;
        self.rejected = Some((error, count));
    }
}

type Filter = SwitchingFilter<Rover, RoverClf, 4, 2, LinearAlpha>;

/// The node's state: the latest input on each topic, the filter once a map
/// is there, the commanded speed.
#[derive(Debug)]
pub struct SafetyNode {
    cfg: NodeConfig,
    mapping: TwistMapping,
    model: Rover,
    clf: RoverClf,
    filter: Option<Filter>,
    map_frame: String,
    slots: [Slot; 7],
    cmd: Twist,
    /// The stamp of the latest `TwistStamped` (ROS time \[s\]; `None` for
    /// a `Twist` or a zero stamp).
    cmd_stamp: Option<f64>,
    /// ROS time at node time 0 \[s\] (`None`: unknown; stamps are not aged).
    ros_epoch: Option<f64>,
    tf: TfBuffer,
    /// `map -> odom` at the previous tick that used it.
    map_odom: Option<Pose2>,
    /// Ticks at which `map -> odom` jumped (relocalisations).
    relocalisations: u64,
    /// Samples dropped per topic by rmw_zenoh's sequence numbers
    /// ([`crate::sequence`]): replayed, unattached.
    dropped: [[u64; 2]; 7],
    /// The latest `/clock` \[s\] (with `use_sim_time`).
    sim_time: Option<f64>,
    odom: Option<Box<Odometry>>,
    scan: Option<LaserScan>,
    scan_new: bool,
    map_request: Option<(u64, OccupancyGrid, String)>,
    map_generation: u64,
    /// The generation of the installed map (none yet).
    installed_generation: Option<u64>,
    /// The installed map's cells, kept when `scan.person_speed` is told:
    /// the returns they explain are not people.
    cells: Option<OccupancyGrid>,
    hits: Vec<Vector2<f64>>,
    /// The speed the previous command ramps the base to.
    v_c: f64,
    /// The previous tick published a filtered command.
    running: bool,
    t0: Option<f64>,
    /// The time of the node's first tick (idle from there until a command).
    first_tick: Option<f64>,
    /// What the last filtered tick saw and sent (the view).
    last_step: Option<StepView>,
}

impl SafetyNode {
    /// A node for the validated configuration `cfg` (no map yet).
    pub fn new(cfg: NodeConfig) -> Result<Self, NodeError> {
        cfg.validate()?;
        let model = Rover::new(cfg.rover_params())?;
        let clf = RoverClf::new(cfg.clf_params())?;
        let mapping = TwistMapping {
            period: cfg.period(),
            a_m: cfg.robot.a_m,
            omega_m: cfg.robot.omega_m,
            v_max: cfg.robot.v_max,
        };
        Ok(Self {
            map_frame: cfg.map.frame.clone(),
            tf: TfBuffer::with_max_frames(cfg.tf.max_frames),
            cfg,
            mapping,
            model,
            clf,
            filter: None,
            slots: Default::default(),
            cmd: Twist::default(),
            cmd_stamp: None,
            ros_epoch: None,
            map_odom: None,
            relocalisations: 0,
            dropped: [[0; 2]; 7],
            sim_time: None,
            odom: None,
            scan: None,
            scan_new: false,
            map_request: None,
            map_generation: 0,
            installed_generation: None,
            cells: None,
            hits: Vec::with_capacity(4096),
            v_c: 0.0,
            running: false,
            t0: None,
            first_tick: None,
            last_step: None,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &NodeConfig {
        &self.cfg
    }

    /// The node's CLF (the one `W(q)` must be built for).
    pub fn clf(&self) -> &RoverClf {
        &self.clf
    }

    /// Sets ROS time at node time 0 \[s\] (the wall clock, as ROS 2
    /// stamps): a `TwistStamped` command's stamp then counts for its age.
    pub fn set_ros_epoch(&mut self, epoch: f64) {
        self.ros_epoch = epoch.is_finite().then_some(epoch);
    }

    /// ROS time at node time `now` \[s\], if the epoch is known.
    pub fn ros_time(&self, now: f64) -> Option<f64> {
        self.ros_epoch.map(|e| e + now)
    }

    /// Counts a sample dropped on `topic` by rmw_zenoh's sequence numbers
    /// (said in the status: `replayed_<role>`, `unattached_<role>`).
    pub fn count_dropped(&mut self, topic: Topic, why: crate::sequence::Dropped) {
        let k = usize::from(why != crate::sequence::Dropped::Replayed);
        self.dropped[topic.slot()][k] += 1;
    }

    /// The time since the latest valid message on `topic` at `now` \[s\]
    /// (`None`: none yet).
    pub fn input_age(&self, topic: Topic, now: f64) -> Option<f64> {
        self.slots[topic.slot()].at.map(|at| now - at)
    }

    /// The node's clock went back (a simulation reset): every input must
    /// come again, as the dynamic transforms (the static ones stay: they
    /// are published once), and the filter restarts as at a start.
    pub fn time_reset(&mut self) {
        for s in &mut self.slots {
            s.at = None;
        }
        self.tf.clear_dynamic();
        self.cmd_stamp = None;
        self.map_odom = None;
        self.running = false;
        self.t0 = None;
        self.first_tick = None;
    }

    /// The latest `/clock` \[s\] (with `use_sim_time`: the node's time).
    pub fn sim_time(&self) -> Option<f64> {
        self.sim_time
    }

    /// The filter, once a map is installed.
    pub fn filter(&self) -> Option<&Filter> {
        self.filter.as_ref()
    }

    /// Takes a decoded message (or the error of a malformed payload)
    /// received on `topic` at time `now` \[s\]. A malformed payload faults
    /// the topic until a valid message comes on it; a map message becomes a
    /// build request ([`SafetyNode::take_map_request`]).
    pub fn receive(&mut self, topic: Topic, msg: Result<Message, NodeError>, now: f64) {
        match msg {
            Ok(Message::Map(g)) => {
                let grid = grid_with_frame(&g, &self.cfg);
                self.receive_grid(topic, grid, now);
            }
            msg => self.receive_decoded(topic, msg.map(Some), now),
        }
    }

    /// [`SafetyNode::receive`] for a map already turned into a grid (with
    /// its frame) by [`grid_with_frame`], e.g. on the thread that received it: the
    /// conversion of a large map stays off the tick.
    pub fn receive_grid(
        &mut self,
        topic: Topic,
        grid: Result<(OccupancyGrid, String), NodeError>,
        now: f64,
    ) {
        let msg = grid.map(|(grid, frame)| {
            self.map_generation += 1;
            self.map_request = Some((self.map_generation, grid, frame));
            None
        });
        self.receive_decoded(topic, msg, now);
    }

    /// The node time a message stamped `stamp`, received at `now`, counts
    /// from: its stamp on the node's clock (ROS time) when stamps are
    /// checked, the epoch is known and the stamp is set (`> 0`), never
    /// later than `now`; else `now`. A stamp ahead of the node's clock by
    /// more than `stamp_tolerance` is refused (a clock that disagrees, or
    /// a forged message).
    fn stamp_time(&self, stamp: &Time, now: f64) -> Result<f64, String> {
        let st = stamp.seconds();
        let Some(ros_now) = self.ros_time(now) else {
            return Ok(now);
        };
        if !self.cfg.check_stamps || !(st > 0.0) {
            return Ok(now);
        }
        let ahead = st - ros_now;
        if ahead > self.cfg.stamp_tolerance {
            return Err(format!(
                "stamped {ahead:.3} s ahead of the node's clock (tolerance {} s)",
                self.cfg.stamp_tolerance
            ));
        }
        Ok((now + ahead).min(now))
    }

    /// When a decoded message counts from (see [`SafetyNode::stamp_time`]):
    /// odometry and scans by their header's stamp, a dynamic TF message by
    /// its oldest transform's; the rest (commands, aged by arrival here and
    /// by their stamp in [`SafetyNode::check`], maps, static transforms)
    /// by arrival.
    fn taken_at(&self, topic: Topic, m: &Option<Message>, now: f64) -> Result<f64, String> {
        match m {
            Some(Message::Odom(o)) => self.stamp_time(&o.header.stamp, now),
            Some(Message::Scan(s)) => self.stamp_time(&s.header.stamp, now),
            Some(Message::Tf(t)) if topic == Topic::Tf => {
                let mut at = now;
                for tr in &t.transforms {
                    at = at.min(self.stamp_time(&tr.header.stamp, now)?);
                }
                Ok(at)
            }
            _ => Ok(now),
        }
    }

    fn receive_decoded(&mut self, topic: Topic, msg: Result<Option<Message>, NodeError>, now: f64) {
        let msg = msg.map_err(|e| e.to_string()).and_then(|m| {
            let at = self.taken_at(topic, &m, now)?;
            Ok((m, at))
        });
        let slot = &mut self.slots[topic.slot()];
        match msg {
            Err(e) => slot.bad(topic, e),
            Ok((m, at)) => {
                slot.fault = None;
                slot.at = Some(at);
                match m {
                    Some(Message::Cmd(t)) => {
                        self.cmd = t;
                        self.cmd_stamp = None;
                    }
                    Some(Message::CmdStamped(t)) => {
                        self.cmd = t.twist;
                        let st = t.header.stamp.seconds();
                        self.cmd_stamp = (st > 0.0).then_some(st);
                    }
                    Some(Message::Tf(m)) => self.tf.insert(&m, topic == Topic::TfStatic, at),
                    Some(Message::Odom(o)) => self.odom = Some(o),
                    Some(Message::Scan(s)) => {
                        // room for every beam's hit, here (off the tick)
                        self.hits
                            .reserve(s.ranges.len().saturating_sub(self.hits.len()));
                        self.scan = Some(s);
                        self.scan_new = true;
                    }
                    Some(Message::Clock(c)) => self.sim_time = Some(c.clock.seconds()),
                    Some(Message::Map(_)) | None => {}
                }
            }
        }
    }

    /// The latest map to build, as `(generation, grid, frame)`: build it off
    /// the control loop ([`crate::map_input::build_map`]) and hand the
    /// result to [`SafetyNode::install_map`].
    pub fn take_map_request(&mut self) -> Option<(u64, OccupancyGrid, String)> {
        self.map_request.take()
    }

    /// Installs `W(q)` built for the map of `generation` in `frame` from
    /// `cells` (a generation no newer than the installed map's is dropped;
    /// one older than the newest requested is installed, so that maps
    /// arriving faster than a build finishes still replace each other). The first map creates the filter; a later one is offered
    /// to it and swapped in only at a step whose state lies in the new
    /// map's `C` (`SwitchingFilter::offer_map`). A failed build (or a
    /// filter that rejects the map) faults the map topic: the node stops.
    /// The cells are kept when `scan.person_speed` is told (they tell the
    /// scan's returns on the map from the rest).
    pub fn install_map(
        &mut self,
        generation: u64,
        frame: String,
        map: Result<MarginMap, NodeError>,
        cells: OccupancyGrid,
    ) {
        if self.installed_generation.is_some_and(|g| generation <= g) {
            return;
        }
        let installed = map.and_then(|map| -> Result<(), NodeError> {
            match self.filter.as_mut() {
                Some(f) => f.offer_map(map)?,
                None => {
                    let f = FilterBuilder::new(self.model.clone(), self.clf.clone())
                        .settings(self.cfg.filter_settings())
                        .model_error(&self.cfg.barrier.model_error)
                        .build_on_map(map)?;
                    self.filter = Some(f);
                }
            }
            Ok(())
        });
        let slot = &mut self.slots[Topic::Map.slot()];
        match installed {
            Ok(()) => {
                self.installed_generation = Some(generation);
                self.map_frame = frame;
                slot.fault = None;
                self.cells = (self.cfg.scan.person_speed > 0.0).then_some(cells);
            }
            // a map the filter cannot take: rejected while the filter has
            // an installed map to keep, else the node stops until a good
            // map comes
            Err(e) if self.installed_generation.is_some() => {
                slot.reject(e.to_string());
            }
            Err(e) => slot.fault = Some(e.to_string()),
        }
    }

    /// Since when the node has had no planner command at `now`, if it has
    /// none: nothing received since the first tick, or the latest older
    /// than `cmd_timeout` (since it became so). A malformed command is a
    /// fault, not idle.
    fn idle_since(&self, now: f64, first_tick: f64) -> Option<f64> {
        let slot = &self.slots[Topic::Cmd.slot()];
        if slot.fault.is_some() {
            return None;
        }
        match slot.at {
            None => Some(first_tick),
            Some(at) if now - at > self.cfg.cmd_timeout => Some(at + self.cfg.cmd_timeout),
            Some(_) => None,
        }
    }

    /// The first reason to stop at `now`, if any (checked in this order:
    /// map, odometry, frames, scan, command).
    fn check(&self, now: f64) -> Option<StopReason> {
        self.check_inputs(now).or_else(|| self.check_command(now))
    }

    /// The fault of `topic` at `now`: its latest payload malformed, nothing
    /// received, or the latest older than `timeout`.
    fn fresh(&self, topic: Topic, timeout: f64, now: f64) -> Option<StopReason> {
        let s = &self.slots[topic.slot()];
        if let Some(e) = &s.fault {
            return Some(StopReason::Malformed {
                topic,
                error: e.clone(),
            });
        }
        match s.at {
            None => Some(StopReason::Missing(topic)),
            Some(at) if now - at > timeout => Some(StopReason::Stale {
                topic,
                age: now - at,
                timeout,
            }),
            Some(_) => None,
        }
    }

    /// The first fault of the inputs other than the command at `now`.
    fn check_inputs(&self, now: f64) -> Option<StopReason> {
        let slot = |t: Topic| &self.slots[t.slot()];
        // under simulated time, nothing before the first /clock
        if self.cfg.use_sim_time && self.sim_time.is_none() {
            return Some(StopReason::Missing(Topic::Clock));
        }
        if let Some(e) = &slot(Topic::Map).fault {
            return Some(StopReason::Malformed {
                topic: Topic::Map,
                error: e.clone(),
            });
        }
        if self.filter.is_none() {
            return Some(StopReason::NoMap);
        }
        if let Some(r) = self.fresh(Topic::Odom, self.cfg.odom_timeout, now) {
            return Some(r);
        }
        if self.cfg.scan.enabled
            && let Some(r) = self.fresh(Topic::Scan, self.cfg.scan_timeout, now)
        {
            return Some(r);
        }
        if self.cfg.tf.enabled {
            for t in [Topic::Tf, Topic::TfStatic] {
                if let Some(e) = &slot(t).fault {
                    return Some(StopReason::Malformed {
                        topic: t,
                        error: e.clone(),
                    });
                }
            }
        }
        None
    }

    /// The command's fault at `now`: malformed, missing or older than
    /// `cmd_timeout`, or stamped too far from the node's clock.
    fn check_command(&self, now: f64) -> Option<StopReason> {
        if let Some(r) = self.fresh(Topic::Cmd, self.cfg.cmd_timeout, now) {
            return Some(r);
        }
        // a stamped command also ages by its stamp (either way: a stamp
        // from the future is a clock that disagrees)
        if self.cfg.check_stamps
            && let (Some(st), Some(ros_now)) = (self.cmd_stamp, self.ros_time(now))
        {
            let age = ros_now - st;
            if age.abs() > self.cfg.cmd_timeout {
                return Some(StopReason::Stale {
                    topic: Topic::Cmd,
                    age,
                    timeout: self.cfg.cmd_timeout,
                });
            }
        }
        None
    }

    /// The robot's pose in the map frame: the odometry's own pose when it
    /// is in the map frame; with TF, odometry in the odometry frame placed
    /// by `map -> odom`. Also reports whether `map -> odom` jumped since the
    /// previous tick (a relocalisation).
    fn pose_in_map(&mut self, o: &Odometry, now: f64) -> Result<(Pose2, bool), StopReason> {
        let own = Pose2 {
            x: o.position[0],
            y: o.position[1],
            theta: o.yaw(),
        };
        let frame = o.header.frame_id.trim_start_matches('/');
        let map = self.map_frame.trim_start_matches('/');
        if frame == map {
            return Ok((own, false));
        }
        let tf = &self.cfg.tf;
        if tf.enabled && frame == tf.odom_frame.trim_start_matches('/') {
            let t = self
                .tf
                .lookup(map, frame, now, tf.timeout)
                .map_err(|error| StopReason::Transform {
                    parent: map.to_string(),
                    child: frame.to_string(),
                    error,
                })?;
            let jumped = self.map_odom.is_some_and(|prev| {
                let d = prev.inverse().then(&t);
                d.x.hypot(d.y) > tf.jump || d.theta.abs() > tf.jump
            });
            self.map_odom = Some(t);
            return Ok((t.then(&own), jumped));
        }
        if self.cfg.check_frames {
            return Err(StopReason::FrameMismatch {
                odom: o.header.frame_id.clone(),
                map: self.map_frame.clone(),
            });
        }
        Ok((own, false))
    }

    /// The scanner's pose on the robot: from TF (base frame to the scan's
    /// frame) when it is known, else `scan.offset`.
    fn scan_offset(&self, scan_frame: &str, now: f64) -> Pose2 {
        let [x, y, theta] = self.cfg.scan.offset;
        let tf = &self.cfg.tf;
        if tf.enabled
            && let Ok(p) = self.tf.lookup(&tf.base_frame, scan_frame, now, tf.timeout)
        {
            return p;
        }
        Pose2 { x, y, theta }
    }

    /// The last tick of a run that ends for `why` (a zero command and a
    /// stop, whatever the inputs).
    pub fn exit_tick(&mut self, why: String) -> Tick {
        self.stop(StopReason::Exit(why))
    }

    fn stop(&mut self, reason: StopReason) -> Tick {
        self.running = false;
        Tick {
            twist: Twist::default(),
            stop: Some(reason),
            status: None,
            active: None,
            filter_us: 0.0,
            speed_clamped: false,
            cmd_age: f64::NAN,
            idle: false,
            publish: true,
        }
    }

    /// The scan's hits in the map frame, from the robot's pose in the map.
    fn scan_hits(&mut self, robot: Pose2, now: f64) {
        self.hits.clear();
        let Some(s) = &self.scan else { return };
        let sensor = robot.then(&self.scan_offset(&s.header.frame_id, now));
        let origin = Vector2::new(sensor.x, sensor.y);
        for (k, &r) in s.ranges.iter().enumerate() {
            if !(r >= s.range_min && r <= s.range_max) {
                continue; // no return (REP 117: inf, NaN or out of range)
            }
            let a = sensor.theta + f64::from(s.angle_min) + k as f64 * f64::from(s.angle_increment);
            // capacity reserved when the scan came: no allocation here
            self.hits
                .push(origin + Vector2::new(a.cos(), a.sin()) * f64::from(r));
        }
    }

    /// One control tick at `now` \[s\] (non-decreasing): the filtered
    /// command, or a stop with its reason. Never fails: every problem is a
    /// stop.
    pub fn tick(&mut self, now: f64) -> Tick {
        let first_tick = *self.first_tick.get_or_insert(now);
        if let Some(since) = self.idle_since(now, first_tick) {
            // no planner command: zeros for `stop_pub_timeout`, then quiet;
            // a fault of another input meanwhile is still said
            let mut tick = match self.check_inputs(now) {
                Some(r) => self.stop(r),
                None => Tick {
                    stop: None,
                    ..self.stop(StopReason::Missing(Topic::Cmd))
                },
            };
            tick.idle = true;
            tick.publish = now - since <= self.cfg.stop_pub_timeout;
            return tick;
        }
        if let Some(r) = self.check(now) {
            return self.stop(r);
        }
        let Some(o) = self.odom.take() else {
            return self.stop(StopReason::Missing(Topic::Odom));
        };
        let pose = self.pose_in_map(&o, now);
        let v = o.twist.linear[0];
        self.odom = Some(o);
        let (robot, jumped) = match pose {
            Ok(p) => p,
            Err(r) => return self.stop(r),
        };
        if jumped && self.running {
            // relocalised: the pose moved under the filter, whose hold and
            // prediction assumed a continuous state; restart it as at a
            // start (the new pose must lie in C, else the step stops)
            self.relocalisations += 1;
            self.running = false;
        }
        let (p, theta) = (Vector2::new(robot.x, robot.y), robot.theta);
        let cmd_age = self.slots[Topic::Cmd.slot()]
            .at
            .map_or(f64::NAN, |at| now - at);
        let clock = Instant::now();
        if !self.running || (self.v_c - v).abs() > self.cfg.resync_speed {
            // (re)start from the measurement: the commands published so
            // far (stops, or a base that did not follow) are not the model's
            self.v_c = v;
        }
        if !self.running {
            if let Some(f) = self.filter.as_mut() {
                f.reset();
            }
            self.t0 = None;
        }
        if self.scan_new && self.cfg.scan.enabled {
            self.scan_hits(robot, now);
            self.scan_new = false;
            let mut rho = self.cfg.scan.hit_radius;
            if let Some(cells) = &self.cells {
                // told the people's speed: the returns on the map's cells
                // are in W(q) already; the others may be people, grown by
                // how far one walks while the robot stops
                let reach = rho + cells.resolution();
                let unknown = self.cfg.map.unknown_is_obstacle;
                self.hits
                    .retain(|h| cells.clearance(h, reach, unknown) > reach);
                // the scan's age: a scanner's period, as its message says,
                // within [0, 1] s (a NaN taken as the bound)
                let age = self.scan.as_ref().map_or(0.0, |s| {
                    let a = f64::from(s.scan_time);
                    if a.is_nan() { 1.0 } else { a.clamp(0.0, 1.0) }
                });
                rho += self.cfg.walk_margin(v, age);
            }
            if let Some(f) = self.filter.as_mut()
                && let Err(e) = f.map_mut().set_scan(&self.hits, rho)
            {
                return self.stop(StopReason::Filter(e.to_string()));
            }
        }
        let u_ref = self.mapping.reference(&self.cmd, self.v_c);
        let x = Vector4::new(p.x, p.y, v, theta);
        // the filter's clock starts at the first tick of a run
        let t = now - *self.t0.get_or_insert(now);
        let Some(f) = self.filter.as_mut() else {
            return self.stop(StopReason::NoMap);
        };
        let out = match f.step(t, &x, &nalgebra::Vector2::new(u_ref[0], u_ref[1])) {
            Ok(out) => out,
            Err(e) => return self.stop(StopReason::Filter(e.to_string())),
        };
        let (twist, speed_clamped) = self.mapping.command(self.v_c, [out.u[0], out.u[1]]);
        self.v_c = twist.linear[0];
        self.running = true;
        self.last_step = Some(StepView {
            x,
            cmd: self.cmd,
            sent: twist,
            status: out.status,
            index: out.index,
        });
        Tick {
            twist,
            stop: None,
            status: Some(out.status),
            active: Some((out.index, out.h_active, out.guaranteed)),
            filter_us: clock.elapsed().as_secs_f64() * 1e6,
            speed_clamped,
            cmd_age,
            idle: false,
            publish: true,
        }
    }

    /// What the last filtered tick saw and sent (none before one).
    pub fn last_step(&self) -> Option<&StepView> {
        self.last_step.as_ref()
    }

    /// The safe set about the robot and the markers of the last filtered
    /// tick ([`crate::safe_set_view`]), stamped `stamp` \[s, ROS time\];
    /// `None` before a filtered tick.
    pub fn view(&self, stamp: f64) -> Option<(OccupancyGridMsg, MarkerArray)> {
        let (f, step) = (self.filter.as_ref()?, self.last_step.as_ref()?);
        let stamp = Time::from_seconds(stamp.max(0.0));
        let frame = &self.map_frame;
        Some((
            safe_set_grid(f, step, &self.cfg.view, frame, stamp),
            markers(f, step, frame, stamp),
        ))
    }

    /// The status message of a tick (`level` 0 nominal, 1 modified or
    /// fallback, 2 stop; the reason in `message`).
    pub fn status(&self, tick: &Tick, stamp_s: f64) -> DiagnosticStatus {
        let (level, message) = match (&tick.stop, tick.status) {
            (Some(r), _) => (2, format!("stop: {}", r.describe(&self.cfg))),
            (None, _) if tick.idle => (0, "idle".to_string()),
            (None, Some(FilterStatus::Nominal)) => (0, "nominal".to_string()),
            (None, Some(FilterStatus::Modified)) => (1, "modified".to_string()),
            (None, Some(FilterStatus::Fallback)) => (1, "fallback".to_string()),
            (None, None) => (1, "unknown".to_string()),
        };
        let mut values = vec![
            ("t".to_string(), format!("{stamp_s:.6}")),
            (
                "state".to_string(),
                if tick.stop.is_some() {
                    "stopped"
                } else if tick.idle {
                    "idle"
                } else {
                    "filtering"
                }
                .to_string(),
            ),
            ("cmd_published".to_string(), tick.publish.to_string()),
            ("v_cmd".to_string(), tick.twist.linear[0].to_string()),
            ("omega_cmd".to_string(), tick.twist.angular[2].to_string()),
            ("filter_us".to_string(), format!("{:.1}", tick.filter_us)),
            (
                "cmd_age_ms".to_string(),
                format!("{:.3}", tick.cmd_age * 1e3),
            ),
            ("speed_clamped".to_string(), tick.speed_clamped.to_string()),
        ];
        if let Some((j, h, g)) = tick.active {
            values.push(("active".to_string(), j.to_string()));
            values.push(("h".to_string(), h.to_string()));
            values.push(("guaranteed".to_string(), g.to_string()));
        }
        if let Some(f) = &self.filter {
            values.push(("map_swaps".to_string(), f.map_swaps().to_string()));
        }
        values.push(("scan_points".to_string(), self.hits.len().to_string()));
        // the latched topics, named by their role whatever their names
        for (topic, key) in [
            (Topic::Map, "rejected_map"),
            (Topic::TfStatic, "rejected_tf_static"),
        ] {
            if let Some((error, count)) = &self.slots[topic.slot()].rejected {
                values.push((key.to_string(), count.to_string()));
                values.push((format!("{key}_reason"), error.clone()));
            }
        }
        let refused = self.tf.refused();
        values.push(("tf_refused_full".to_string(), refused.full.to_string()));
        values.push((
            "tf_refused_wrong_topic".to_string(),
            refused.wrong_topic.to_string(),
        ));
        values.push((
            "relocalisations".to_string(),
            self.relocalisations.to_string(),
        ));
        for topic in Topic::ALL {
            for (k, what) in ["replayed", "unattached"].iter().enumerate() {
                let n = self.dropped[topic.slot()][k];
                if n > 0 {
                    values.push((format!("{what}_{}", topic.role()), n.to_string()));
                }
            }
        }
        DiagnosticStatus {
            level,
            name: "lbcbf".to_string(),
            message,
            hardware_id: "lbcbf-node".to_string(),
            values,
        }
    }
}
