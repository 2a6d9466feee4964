//! Fixtures of the node's tests: a room map, a simulated base, messages.

#![allow(dead_code)]

use lbcbf_map::{Cell, Lidar, LidarSettings, OccupancyGrid};
use lbcbf_node::msgs::{Header, LaserScan, OccupancyGridMsg, Odometry, RosMessage, Time, Twist};
use lbcbf_node::{NodeConfig, SafetyNode, Topic, decode};
use nalgebra::Vector2;

/// A `w x h` room at 0.05 m with one-cell walls and a 0.5 m block at
/// `block` (cell indices of its lower-left corner), as a map message.
pub fn room(w: u32, h: u32, block: Option<(u32, u32)>) -> OccupancyGridMsg {
    let mut data = vec![0i8; (w * h) as usize];
    for j in 0..h {
        for i in 0..w {
            let wall = i == 0 || j == 0 || i == w - 1 || j == h - 1;
            let inblock = block
                .is_some_and(|(bi, bj)| (bi..bi + 10).contains(&i) && (bj..bj + 10).contains(&j));
            if wall || inblock {
                data[(j * w + i) as usize] = 100;
            }
        }
    }
    OccupancyGridMsg {
        header: Header {
            stamp: Time::default(),
            frame_id: "map".into(),
        },
        map_load_time: Time::default(),
        resolution: 0.05,
        width: w,
        height: h,
        origin_position: [0.0; 3],
        origin_orientation: [0.0, 0.0, 0.0, 1.0],
        data,
    }
}

/// The occupancy grid of a map message (the collision oracle).
pub fn grid(msg: &OccupancyGridMsg) -> OccupancyGrid {
    let cells = msg
        .data
        .iter()
        .map(|&v| if v >= 65 { Cell::Occupied } else { Cell::Free })
        .collect();
    OccupancyGrid::new(
        msg.width as usize,
        msg.height as usize,
        0.05,
        [0.0, 0.0],
        cells,
    )
    .unwrap()
}

/// A node with `cfg`, its map installed from `map` (built as the node does).
pub fn node_with_map(cfg: NodeConfig, map: &OccupancyGridMsg) -> SafetyNode {
    let mut node = SafetyNode::new(cfg).unwrap();
    node.receive(Topic::Map, decode(Topic::Map, &map.to_cdr()), 0.0);
    let (generation, g, frame) = node.take_map_request().unwrap();
    let built = lbcbf_node::build_map(&g, node.clf(), node.config());
    node.install_map(generation, frame, built, g);
    assert!(node.filter().is_some());
    node
}

/// The simulated base: a unicycle that ramps its speed linearly to each
/// setpoint over one period (what the node's Twist mapping assumes), after
/// a command delay of a whole number of periods.
#[derive(Debug, Clone)]
pub struct Base {
    pub p: Vector2<f64>,
    pub theta: f64,
    pub v: f64,
    pub omega: f64,
    queue: std::collections::VecDeque<Twist>,
}

impl Base {
    pub fn new(p: [f64; 2], theta: f64, delay_periods: usize) -> Self {
        Self {
            p: Vector2::new(p[0], p[1]),
            theta,
            v: 0.0,
            omega: 0.0,
            queue: std::iter::repeat_n(Twist::default(), delay_periods).collect(),
        }
    }

    /// Applies `cmd` (after the delay) over one period `dt`, calling `probe`
    /// at `substeps` points inside it (RK4 on each substep).
    pub fn advance(
        &mut self,
        cmd: Twist,
        dt: f64,
        substeps: usize,
        probe: &mut dyn FnMut(&Vector2<f64>),
    ) {
        self.queue.push_back(cmd);
        let c = self.queue.pop_front().unwrap_or_default();
        let (v0, v1, w) = (self.v, c.linear[0], c.angular[2]);
        let h = dt / substeps as f64;
        let f = |s: f64, y: [f64; 3]| {
            let v = v0 + (v1 - v0) * (s / dt);
            [v * y[2].cos(), v * y[2].sin(), w]
        };
        let mut y = [self.p.x, self.p.y, self.theta];
        for k in 0..substeps {
            let s = k as f64 * h;
            let add = |y: [f64; 3], d: [f64; 3], a: f64| {
                [y[0] + a * d[0], y[1] + a * d[1], y[2] + a * d[2]]
            };
            let k1 = f(s, y);
            let k2 = f(s + h / 2.0, add(y, k1, h / 2.0));
            let k3 = f(s + h / 2.0, add(y, k2, h / 2.0));
            let k4 = f(s + h, add(y, k3, h));
            for i in 0..3 {
                y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            probe(&Vector2::new(y[0], y[1]));
        }
        self.p = Vector2::new(y[0], y[1]);
        self.theta = y[2];
        self.v = v1;
        self.omega = w;
    }

    pub fn odometry(&self, frame: &str) -> Odometry {
        Odometry::planar(
            frame,
            Time::default(),
            [self.p.x, self.p.y],
            self.theta,
            self.v,
            self.omega,
        )
    }
}

/// A 360-beam scan of `grid` and `people` from the base, as a message.
pub fn scan(
    lidar: &mut Lidar,
    grid: &OccupancyGrid,
    base: &Base,
    people: &[lbcbf_map::Disk],
) -> LaserScan {
    let mut zero = || 0.0;
    let ranges: Vec<f32> = lidar
        .scan(grid, true, &base.p, base.theta, people, &mut zero)
        .iter()
        .map(|&r| r as f32)
        .collect();
    let n = ranges.len();
    let s = *lidar.settings();
    let inc = (s.fov / n as f64) as f32;
    LaserScan {
        header: Header {
            stamp: Time::default(),
            frame_id: "base_scan".into(),
        },
        angle_min: lidar.beam_angle(0) as f32,
        angle_max: lidar.beam_angle(n - 1) as f32,
        angle_increment: inc,
        time_increment: 0.0,
        scan_time: 0.1,
        range_min: 0.05,
        range_max: s.max_range as f32,
        ranges,
        intensities: Vec::new(),
    }
}

pub fn lidar() -> Lidar {
    Lidar::new(LidarSettings {
        range_std: 0.0,
        max_range: 3.5,
        ..Default::default()
    })
    .unwrap()
}

/// The node on its own thread for at most 20 s (until `stop` is set).
pub fn start(
    cfg: &NodeConfig,
) -> (
    std::sync::Arc<std::sync::atomic::AtomicBool>,
    std::thread::JoinHandle<Result<lbcbf_node::RunSummary, lbcbf_node::NodeError>>,
) {
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let (cfg, flag) = (cfg.clone(), std::sync::Arc::clone(&stop));
    (
        stop,
        std::thread::spawn(move || lbcbf_node::run(cfg, Some(20.0), flag)),
    )
}

pub fn free_port() -> u16 {
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    l.local_addr().unwrap().port()
}

/// `map -> odom` at the origin.
pub fn map_odom() -> lbcbf_node::msgs::TfMessage {
    lbcbf_node::msgs::TfMessage {
        transforms: vec![lbcbf_node::msgs::TransformStamped::planar(
            "map",
            "odom",
            lbcbf_node::msgs::Time::default(),
            [0.0, 0.0],
            0.0,
        )],
    }
}

/// A peer session (no access control of its own) connected to the node's
/// `endpoint` on loopback, waiting up to 5 s for the connection.
pub fn peer(endpoint: &str) -> zenoh::Session {
    use zenoh::Wait;
    let mut client = NodeConfig::default();
    client.zenoh.connect = vec![endpoint.to_string()];
    client.zenoh.access_control = false;
    let mut zc = lbcbf_node::zenoh_config(&client).unwrap();
    zc.insert_json5("connect/timeout_ms", "5000").unwrap();
    zenoh::open(zc).wait().unwrap()
}

/// What a peer receives of the node's outputs in the bridge's key format:
/// its commands and its statuses, decoded.
pub struct Watch {
    pub cmds: std::sync::mpsc::Receiver<Twist>,
    pub statuses: std::sync::mpsc::Receiver<lbcbf_node::msgs::DiagnosticStatus>,
    _subs: Vec<zenoh::pubsub::Subscriber<()>>,
}

/// Subscribes `session` to the node's command and status (keys of `cfg`).
pub fn watch(session: &zenoh::Session, cfg: &NodeConfig) -> Watch {
    use lbcbf_node::msgs::DiagnosticStatus;
    use zenoh::Wait;
    let (ctx, cmds) = std::sync::mpsc::channel::<Twist>();
    let (stx, statuses) = std::sync::mpsc::channel::<DiagnosticStatus>();
    let c = session
        .declare_subscriber(cfg.key(&cfg.topics.cmd_out))
        .callback(move |s| {
            let _ = ctx.send(Twist::from_cdr(&s.payload().to_bytes()).unwrap());
        })
        .wait()
        .unwrap();
    let st = session
        .declare_subscriber(cfg.key(&cfg.topics.status))
        .callback(move |s| {
            let _ = stx.send(DiagnosticStatus::from_cdr(&s.payload().to_bytes()).unwrap());
        })
        .wait()
        .unwrap();
    Watch {
        cmds,
        statuses,
        _subs: vec![c, st],
    }
}
