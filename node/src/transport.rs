//! The node on Zenoh: subscribers decode and post to the tick thread, which
//! alone owns the [`SafetyNode`]; a fixed-rate loop
//! publishes its command and status; maps are built on their own thread.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, mpsc};
use std::time::{Duration, Instant};

use zenoh::Wait;

use crate::config::NodeConfig;
use crate::diagnostics::Diagnostics;
use crate::error::NodeError;
use crate::map_builder::MapBuilder;
use crate::map_input::{build_map, grid_with_frame};
use crate::msgs::{Header, RosMessage, Time, Twist, TwistStamped};
use crate::rmw_zenoh::{
    KeyFormat, attachment, endpoints, gid, input_type, liveliness_tokens, read_attachment,
};
use crate::safety::{Message, SafetyNode, Topic, decode_for};
use crate::scheduling::{lock_memory, set_normal_priority, set_tick_priority};
use crate::security::{acl, tls_entries};
use crate::sequence::{Dropped, Sequences};
use lbcbf_grid::MarginMap;
use lbcbf_map::OccupancyGrid;

fn zerr(e: impl std::fmt::Display) -> NodeError {
    NodeError::Zenoh(e.to_string())
}

/// The Zenoh configuration of `cfg`: peer mode, the listen and connect
/// endpoints, multicast scouting as configured (off by default), TLS and
/// the access-control list ([`crate::security`]).
pub fn zenoh_config(cfg: &NodeConfig) -> Result<zenoh::Config, NodeError> {
    let mut z = zenoh::Config::default();
    let json = |v: &[String]| {
        let quoted: Vec<String> = v.iter().map(|s| format!("{s:?}")).collect();
        format!("[{}]", quoted.join(","))
    };
    z.insert_json5("mode", "\"peer\"").map_err(zerr)?;
    z.insert_json5("listen/endpoints", &json(&cfg.zenoh.listen))
        .map_err(zerr)?;
    z.insert_json5("connect/endpoints", &json(&cfg.zenoh.connect))
        .map_err(zerr)?;
    for (key, on) in [
        ("scouting/multicast/enabled", cfg.zenoh.multicast_scouting),
        ("scouting/gossip/enabled", cfg.zenoh.gossip_scouting),
    ] {
        z.insert_json5(key, if on { "true" } else { "false" })
            .map_err(zerr)?;
    }
    for (key, value) in tls_entries(cfg) {
        z.insert_json5(key, &value).map_err(zerr)?;
    }
    if let Some(acl) = acl(cfg) {
        z.insert_json5("access_control", &acl).map_err(zerr)?;
    }
    Ok(z)
}

/// The command's payload: a `Twist`, or with `topics.stamped` a
/// `TwistStamped` stamped `ros_time` in the base frame.
fn command(cfg: &NodeConfig, twist: Twist, ros_time: f64) -> Vec<u8> {
    if cfg.topics.stamped {
        TwistStamped {
            header: Header {
                stamp: Time::from_seconds(ros_time),
                frame_id: cfg.tf.base_frame.clone(),
            },
            twist,
        }
        .to_cdr()
    } else {
        twist.to_cdr()
    }
}

/// One of the node's publishers: with rmw_zenoh's key format, each sample
/// carries its attachment (sequence number, source time, GID).
struct Output {
    publisher: zenoh::pubsub::Publisher<'static>,
    gid: Option<[u8; 16]>,
    sequence: i64,
}

impl Output {
    /// The `k`-th of the node's publishers (`0`: the command, `1`: the
    /// status, `2`: the diagnostics) in [`endpoints`]' order; `tokens` are the node's liveliness
    /// tokens with rmw_zenoh's key format (the node's first, then one per
    /// endpoint), empty otherwise.
    fn declare(
        session: &zenoh::Session,
        cfg: &NodeConfig,
        tokens: &[String],
        k: usize,
    ) -> Result<Self, NodeError> {
        let (index, e) = endpoints(cfg)
            .into_iter()
            .enumerate()
            .filter(|(_, e)| e.publisher)
            .nth(k)
            .ok_or_else(|| NodeError::Zenoh(format!("no publisher {k}")))?;
        let publisher = session
            .declare_publisher(cfg.topic_key(&e.topic, e.ros_type))
            .wait()
            .map_err(zerr)?;
        // the token of entity `index + 1` (the node's is first)
        let gid = tokens.get(index + 1).map(|t| gid(t));
        Ok(Self {
            publisher,
            gid,
            sequence: 0,
        })
    }

    /// Puts `bytes`, stamped `ros_time` \[s\] in the attachment.
    fn put(&mut self, bytes: Vec<u8>, ros_time: f64) -> Result<(), NodeError> {
        let put = self.publisher.put(bytes);
        match &self.gid {
            Some(g) => {
                self.sequence += 1;
                // whole nanoseconds of the wall clock
                #[allow(clippy::cast_possible_truncation)]
                let ns = (ros_time * 1e9) as i64;
                put.attachment(attachment(self.sequence, ns, g))
                    .wait()
                    .map_err(zerr)
            }
            None => put.wait().map_err(zerr),
        }
    }
}

/// The node's clock: the wall clock since the run's start, or, with
/// `use_sim_time`, the latest `/clock` (0 before the first), shared with
/// the subscribers' threads so that each input is timed on arrival.
#[derive(Debug, Clone)]
struct NodeClock {
    start: Instant,
    /// The latest `/clock` \[s\] as `f64` bits (NaN: none yet).
    sim: Option<Arc<AtomicU64>>,
}

impl NodeClock {
    fn new(start: Instant, sim_time: bool) -> Self {
        Self {
            start,
            sim: sim_time.then(|| Arc::new(AtomicU64::new(f64::NAN.to_bits()))),
        }
    }

    /// The node's time now \[s\].
    fn now(&self) -> f64 {
        match &self.sim {
            Some(c) => {
                let t = f64::from_bits(c.load(Ordering::Acquire));
                if t.is_finite() { t } else { 0.0 }
            }
            None => self.start.elapsed().as_secs_f64(),
        }
    }

    /// A `/clock` received (simulated time only).
    fn set(&self, t: f64) {
        if let Some(c) = &self.sim {
            c.store(t.to_bits(), Ordering::Release);
        }
    }
}

/// How often the tick loop looks at `/clock` under simulated time.
const SIM_POLL: Duration = Duration::from_millis(1);

/// How long a latched input's history query may take: as rmw_zenoh's
/// transient-local subscriptions, without a practical limit (the node
/// stops for want of a map meanwhile).
const HISTORY_QUERY_TIMEOUT: Duration = Duration::from_secs(24 * 3600);

/// One of the node's subscriptions, kept for the run.
enum Input {
    /// A plain subscriber: live samples only.
    Plain(zenoh::pubsub::Subscriber<()>),
    /// A latched input (the map, the static transforms) in rmw_zenoh's key
    /// format: zenoh-ext's advanced subscriber, as rmw_zenoh declares a
    /// transient-local subscription, so that the history cached by a
    /// transient-local publisher that was there first (map_server,
    /// robot_state_publisher) reaches a node started after it.
    Latched(zenoh_ext::AdvancedSubscriber<()>),
}

impl Input {
    /// Declares the subscription to `topic` with `callback`: rmw_zenoh's
    /// settings for a reliable transient-local subscription of depth `d`
    /// (history of `d` samples with late publishers detected, recovery by
    /// heartbeat, the subscriber detectable) on a latched topic in
    /// rmw_zenoh's format; a plain subscriber otherwise (the bridge keeps
    /// the history on the DDS side and replays it when the node subscribes).
    fn declare(
        session: &zenoh::Session,
        cfg: &NodeConfig,
        topic: Topic,
        callback: impl Fn(zenoh::sample::Sample) + Send + Sync + 'static,
    ) -> Result<Self, NodeError> {
        let (ros_type, qos) = input_type(cfg, topic);
        let key = cfg.topic_key(topic.name(cfg), ros_type);
        let builder = session.declare_subscriber(key);
        if cfg.key_format == KeyFormat::RmwZenoh && qos.transient_local {
            use zenoh_ext::{AdvancedSubscriberBuilderExt, HistoryConfig, RecoveryConfig};
            let depth = usize::try_from(qos.depth).unwrap_or(1);
            let sub = builder
                .history(
                    HistoryConfig::default()
                        .detect_late_publishers()
                        .max_samples(depth),
                )
                .recovery(RecoveryConfig::default().heartbeat())
                .subscriber_detection()
                .query_timeout(HISTORY_QUERY_TIMEOUT)
                .callback(callback)
                .wait()
                .map_err(zerr)?;
            Ok(Input::Latched(sub))
        } else {
            Ok(Input::Plain(
                builder.callback(callback).wait().map_err(zerr)?,
            ))
        }
    }

    /// Undeclares the subscription.
    fn undeclare(self) -> Result<(), NodeError> {
        match self {
            Input::Plain(s) => s.undeclare().wait().map_err(zerr),
            Input::Latched(s) => s.undeclare().wait().map_err(zerr),
        }
    }
}

/// What reaches the tick thread, which alone owns the [`SafetyNode`]: no
/// lock is shared with the subscribers' or the map builder's threads, so a
/// real-time tick thread (`tick_priority`) never waits on one of them.
enum Inbox {
    /// A decoded input other than a map.
    Input(Topic, Result<Message, NodeError>, f64),
    /// A sample dropped by rmw_zenoh's sequence numbers.
    Dropped(Topic, Dropped),
    /// A map input as a grid, with its frame.
    Grid(Topic, Result<(OccupancyGrid, String), NodeError>, f64),
    /// A built `W(q)`: generation, frame, map (boxed: the other variants
    /// are small, and the channel's slots are as large as its largest),
    /// and the cells it was built from.
    Built(
        u64,
        String,
        Result<Box<MarginMap>, NodeError>,
        OccupancyGrid,
    ),
}

/// What a run did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RunSummary {
    /// Ticks run (each published a status).
    pub ticks: u64,
    /// Ticks that published a stop.
    pub stops: u64,
    /// Ticks that published no command (idle past `stop_pub_timeout`).
    pub quiet: u64,
    /// Ticks whose publishing came later than one period after its
    /// deadline (the loop overran).
    pub late: u64,
}

/// Runs the node until `stop` is set (or for `seconds`, if given): opens
/// the Zenoh session, loads `map.file` if set (before the first tick),
/// subscribes, and publishes the command and the status every period.
pub fn run(
    cfg: NodeConfig,
    seconds: Option<f64>,
    stop: Arc<AtomicBool>,
) -> Result<RunSummary, NodeError> {
    let mut node = SafetyNode::new(cfg.clone())?;
    if let Some(file) = &cfg.map.file {
        let grid = lbcbf_map::OccupancyGrid::load(file)?;
        // a map given at start must be good: fail now, not at the first tick
        let map = build_map(&grid, node.clf(), &cfg)?;
        node.install_map(0, cfg.map.frame.clone(), Ok(map), grid);
        if node.filter().is_none() {
            return Err(NodeError::InvalidConfig {
                field: "map.file",
                value: file.display().to_string(),
                expected: "a map the filter accepts",
            });
        }
    }
    let session = zenoh::open(zenoh_config(&cfg)?).wait().map_err(zerr)?;
    let start = Instant::now();
    // ROS time is the wall clock (or, simulated, /clock itself): stamps
    // are compared with it
    node.set_ros_epoch(if cfg.use_sim_time {
        0.0
    } else {
        wall_epoch(start)
    });
    let clock = NodeClock::new(start, cfg.use_sim_time);
    let (inbox, mail) = mpsc::channel::<Inbox>();
    let mut subscribers = Vec::new();
    for topic in Topic::ALL {
        if !cfg.subscribes(topic) {
            continue;
        }
        let inbox = inbox.clone();
        let decoder = cfg.clone();
        let clock = clock.clone();
        // rmw_zenoh's format: each publisher's sequence numbers must rise
        let sequences =
            (cfg.key_format == KeyFormat::RmwZenoh).then(|| Mutex::new(Sequences::default()));
        let callback = move |sample: zenoh::sample::Sample| {
            if let Some(seqs) = &sequences {
                let fields = sample
                    .attachment()
                    .and_then(|a| read_attachment(&a.to_bytes()))
                    .map(|(seq, _, gid)| (seq, gid));
                match seqs.lock().map(|mut s| s.check(fields)) {
                    Ok(Ok(())) => {}
                    Ok(Err(why)) => {
                        let _ = inbox.send(Inbox::Dropped(topic, why));
                        return;
                    }
                    // a poisoned lock (a panic elsewhere): the run is ending
                    Err(_) => return,
                }
            }
            // decoded (and a map turned into a grid) here, off the tick
            let bytes = sample.payload().to_bytes();
            let msg = decode_for(&decoder, topic, &bytes);
            if let Ok(Message::Clock(c)) = &msg {
                clock.set(c.clock.seconds());
            }
            let now = clock.now();
            let item = match msg {
                Ok(Message::Map(g)) => Inbox::Grid(topic, grid_with_frame(&g, &decoder), now),
                msg => Inbox::Input(topic, msg, now),
            };
            // the tick thread gone (the run ends): nothing to tell
            let _ = inbox.send(item);
        };
        subscribers.push(Input::declare(&session, &cfg, topic, callback)?);
    }
    // rmw_zenoh: the node and its endpoints in the ROS graph while it runs
    let keys = match cfg.key_format {
        KeyFormat::RmwZenoh => liveliness_tokens(&cfg, &session.zid().to_string()),
        KeyFormat::Bridge => Vec::new(),
    };
    let mut cmd_out = Output::declare(&session, &cfg, &keys, 0)?;
    let mut status_out = Output::declare(&session, &cfg, &keys, 1)?;
    let mut diagnostics_out = Output::declare(&session, &cfg, &keys, 2)?;
    let mut safe_set_out = Output::declare(&session, &cfg, &keys, 3)?;
    let mut markers_out = Output::declare(&session, &cfg, &keys, 4)?;
    let mut tokens = Vec::new();
    for key in &keys {
        let token = session.liveliness().declare_token(key.as_str());
        tokens.push(token.wait().map_err(zerr)?);
    }
    // W(q) of a large map takes longer than a period: built aside by one
    // worker, newest request first, installed when done (the filter keeps
    // the map it has, or stops while it has none)
    let builder = {
        let cfg = cfg.clone();
        let clf = node.clf().clone();
        let inbox = inbox.clone();
        MapBuilder::spawn(
            move |(generation, grid, frame): (u64, OccupancyGrid, String)| {
                // a thread inherits the tick thread's real-time policy: the
                // build, which takes many periods, must not preempt the ticks
                if cfg.tick_priority.is_some() {
                    let _ = set_normal_priority();
                }
                let map = build_map(&grid, &clf, &cfg);
                let _ = inbox.send(Inbox::Built(generation, frame, map.map(Box::new), grid));
            },
        )
        .map_err(|e| NodeError::Thread {
            what: "map build",
            message: e.to_string(),
        })?
    };
    if cfg.lock_memory {
        lock_memory()?;
    }
    if let Some(priority) = cfg.tick_priority {
        set_tick_priority(priority)?;
    }
    let period = Duration::from_secs_f64(cfg.period());
    let mut summary = RunSummary::default();
    // the ticks; whatever ends them (the stop flag, a transport error, a
    // panic), one last stop follows: the base must not keep the last command
    let ticking = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        tick_loop(
            &cfg,
            seconds,
            &stop,
            &clock,
            period,
            &mut node,
            &mail,
            &builder,
            &mut [
                &mut cmd_out,
                &mut status_out,
                &mut diagnostics_out,
                &mut safe_set_out,
                &mut markers_out,
            ],
            &mut summary,
        )
    }));
    let why = match &ticking {
        Ok(Ok(())) if stop.load(Ordering::Relaxed) => {
            "stop requested (SIGINT, SIGTERM)".to_string()
        }
        Ok(Ok(())) => "the run's time is over".to_string(),
        Ok(Err(e)) => format!("error: {e}"),
        Err(_) => "a panic".to_string(),
    };
    let t = clock.now();
    let ros = node.ros_time(t).unwrap_or(f64::NAN);
    let last = node.exit_tick(why);
    let _ = cmd_out.put(command(&cfg, last.twist, ros), ros);
    let _ = status_out.put(node.status(&last, t).to_cdr(), ros);
    match ticking {
        Ok(result) => result?,
        Err(panic) => std::panic::resume_unwind(panic),
    }
    for s in subscribers {
        s.undeclare()?;
    }
    drop(tokens);
    session.close().wait().map_err(zerr)?;
    Ok(summary)
}

/// The wall clock (ROS time) at the node time 0 of a run that began at
/// `start` \[s\]: now on the wall clock less the time since `start`.
fn wall_epoch(start: Instant) -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(f64::NAN, |d| d.as_secs_f64())
        - start.elapsed().as_secs_f64()
}

/// The ticks of [`run`] until `stop` is set or `seconds` have passed.
#[allow(clippy::too_many_arguments)]
fn tick_loop(
    cfg: &NodeConfig,
    seconds: Option<f64>,
    stop: &AtomicBool,
    clock: &NodeClock,
    period: Duration,
    node: &mut SafetyNode,
    mail: &mpsc::Receiver<Inbox>,
    builder: &MapBuilder<(u64, OccupancyGrid, String)>,
    outputs: &mut [&mut Output; 5],
    summary: &mut RunSummary,
) -> Result<(), NodeError> {
    let start = clock.start;
    let mut deadline = Instant::now();
    let mut periodic = Periodic {
        diagnostics: Diagnostics::new(),
        view_due: 0.0,
    };
    // simulated time: the next tick's time on /clock, and the last tick's
    let (p, mut next_sim, mut last_t) = (period.as_secs_f64(), None::<f64>, f64::NEG_INFINITY);
    while !stop.load(Ordering::Relaxed) && seconds.is_none_or(|s| start.elapsed().as_secs_f64() < s)
    {
        let t = if cfg.use_sim_time {
            // every period of /clock (at whatever speed it runs), polled
            // every millisecond; before the first /clock, at the wall
            // clock's rate (a stop: no clock)
            std::thread::sleep(SIM_POLL);
            drain(node, mail);
            let Some(now) = node.sim_time() else {
                if Instant::now() < deadline {
                    continue;
                }
                deadline += period;
                tick_once(cfg, node, 0.0, builder, &mut periodic, outputs, summary)?;
                continue;
            };
            if now < last_t {
                // the simulation was reset: its time starts again
                node.time_reset();
                next_sim = None;
            }
            let n = next_sim.unwrap_or(now);
            if now < n {
                continue;
            }
            next_sim = Some(n + p * ((now - n) / p).floor() + p);
            now
        } else {
            deadline += period;
            let now = Instant::now();
            if deadline > now {
                std::thread::sleep(deadline - now);
            } else if now - deadline > period {
                summary.late += 1;
                deadline = now; // do not burst to catch up
            }
            // ROS time is the wall clock, read again every tick: a step of
            // the wall clock (NTP) moves the publishers' stamps and the
            // node's clock together
            node.set_ros_epoch(wall_epoch(start));
            drain(node, mail);
            start.elapsed().as_secs_f64()
        };
        last_t = t;
        tick_once(cfg, node, t, builder, &mut periodic, outputs, summary)?;
    }
    Ok(())
}

/// What arrived since the last tick, in order of arrival, handed to the
/// node.
fn drain(node: &mut SafetyNode, mail: &mpsc::Receiver<Inbox>) {
    while let Ok(item) = mail.try_recv() {
        match item {
            Inbox::Input(topic, msg, at) => node.receive(topic, msg, at),
            Inbox::Dropped(topic, why) => node.count_dropped(topic, why),
            Inbox::Grid(topic, grid, at) => node.receive_grid(topic, grid, at),
            Inbox::Built(generation, frame, map, cells) => {
                node.install_map(generation, frame, map.map(|m| *m), cells)
            }
        }
    }
}

/// What the ticks publish now and then: the diagnostics' window and the
/// view's next time.
struct Periodic {
    diagnostics: Diagnostics,
    view_due: f64,
}

/// One tick at the node's time `t`: the command (unless quiet), the
/// status, the diagnostics and the view when due, a map build when one
/// was asked for.
fn tick_once(
    cfg: &NodeConfig,
    node: &mut SafetyNode,
    t: f64,
    builder: &MapBuilder<(u64, OccupancyGrid, String)>,
    Periodic {
        diagnostics,
        view_due,
    }: &mut Periodic,
    [
        cmd_out,
        status_out,
        diagnostics_out,
        safe_set_out,
        markers_out,
    ]: &mut [&mut Output; 5],
    summary: &mut RunSummary,
) -> Result<(), NodeError> {
    let ros = node.ros_time(t).unwrap_or(f64::NAN);
    let tick = node.tick(t);
    let status = node.status(&tick, t);
    let request = node.take_map_request();
    if tick.publish {
        cmd_out.put(command(cfg, tick.twist, ros), ros)?;
    }
    status_out.put(status.to_cdr(), ros)?;
    diagnostics.record(&tick, t);
    if diagnostics.due(t, cfg.diagnostics_period) {
        let array = diagnostics.take(node, &status, t, ros);
        diagnostics_out.put(array.to_cdr(), ros)?;
    }
    if cfg.view.period > 0.0 && t >= *view_due {
        if let Some((grid, markers)) = node.view(ros) {
            safe_set_out.put(grid.to_cdr(), ros)?;
            markers_out.put(markers.to_cdr(), ros)?;
        }
        *view_due = t + cfg.view.period;
    }
    summary.ticks += 1;
    summary.stops += u64::from(tick.stop.is_some());
    summary.quiet += u64::from(!tick.publish);
    if let Some(request) = request {
        builder.submit(request);
    }
    Ok(())
}
