//! `lbcbf-node`: the safety filter between a planner's `cmd_vel_nav` and a
//! base's `cmd_vel`, over Zenoh (see the crate docs and `docs/ros2.md`).

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use clap::Parser;
use lbcbf_node::{NodeConfig, run};

/// Flags override the configuration file's values.
#[derive(Debug, Parser)]
#[command(name = "lbcbf-node", version, about)]
struct Args {
    /// The configuration file (YAML; every field optional).
    #[arg(long)]
    config: Option<PathBuf>,
    /// A Zenoh endpoint to listen on (repeatable), e.g. tcp/127.0.0.1:7447.
    #[arg(long)]
    listen: Vec<String>,
    /// A Zenoh endpoint to connect to (repeatable), e.g. a router's.
    #[arg(long)]
    connect: Vec<String>,
    /// Find peers by multicast scouting (off unless set here or in the file).
    #[arg(long)]
    multicast_scouting: bool,
    /// A map_server YAML to load instead of waiting for the map topic.
    #[arg(long)]
    map: Option<PathBuf>,
    /// The control rate [Hz].
    #[arg(long)]
    rate_hz: Option<f64>,
    /// The tick thread's real-time priority (SCHED_FIFO, 1 to 99).
    #[arg(long)]
    tick_priority: Option<u8>,
    /// Lock the node's memory in RAM (mlockall; needs CAP_IPC_LOCK or a
    /// memlock limit).
    #[arg(long)]
    lock_memory: bool,
    /// The command delay the filter compensates [s].
    #[arg(long)]
    delay: Option<f64>,
    /// The base's first-order lag [s].
    #[arg(long)]
    lag: Option<f64>,
    /// The command's slew limit (the command crosses the input box in at
    /// least 1 / slew seconds; 0: none).
    #[arg(long)]
    slew: Option<f64>,
    /// A bound on the base's model error per state component: x,y,v,theta
    /// [m/s, m/s, m/s^2, rad/s].
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    model_error: Option<Vec<f64>>,
    /// The robot radius [m].
    #[arg(long)]
    radius: Option<f64>,
    /// The CLF level b (also --level).
    #[arg(long, alias = "level")]
    b: Option<f64>,
    /// The class-K gain gamma.
    #[arg(long)]
    gamma: Option<f64>,
    /// Odometry timeout [s].
    #[arg(long)]
    odom_timeout: Option<f64>,
    /// Scan timeout [s].
    #[arg(long)]
    scan_timeout: Option<f64>,
    /// Planner command timeout [s]: no command for this long is idle.
    #[arg(long)]
    cmd_timeout: Option<f64>,
    /// Idle, zero commands for this long, then none [s].
    #[arg(long)]
    stop_pub_timeout: Option<f64>,
    /// Do not use (or wait for) scans.
    #[arg(long)]
    no_scan: bool,
    /// The commands in and out are geometry_msgs/TwistStamped.
    #[arg(long)]
    stamped: bool,
    /// Simulated time: the node's clock is /clock (use_sim_time).
    #[arg(long)]
    use_sim_time: bool,
    /// Do not read /tf and /tf_static.
    #[arg(long)]
    no_tf: bool,
    /// A prefix for every key (a namespace).
    #[arg(long)]
    key_prefix: Option<String>,
    /// Speak rmw_zenoh's keys (domain, name, type, hash), with liveliness
    /// tokens and attachments, instead of zenoh-bridge-ros2dds's.
    #[arg(long)]
    rmw_zenoh: bool,
    /// Stop after this many seconds (default: run until killed).
    #[arg(long)]
    seconds: Option<f64>,
}

fn config(args: &Args) -> Result<NodeConfig, lbcbf_node::NodeError> {
    let mut c = match &args.config {
        Some(p) => NodeConfig::load(p)?,
        None => NodeConfig::default(),
    };
    c.zenoh.listen.extend(args.listen.iter().cloned());
    c.zenoh.connect.extend(args.connect.iter().cloned());
    c.zenoh.multicast_scouting |= args.multicast_scouting;
    if let Some(m) = &args.map {
        c.map.file = Some(m.clone());
    }
    let set = |slot: &mut f64, v: Option<f64>| {
        if let Some(v) = v {
            *slot = v;
        }
    };
    set(&mut c.rate_hz, args.rate_hz);
    if args.tick_priority.is_some() {
        c.tick_priority = args.tick_priority;
    }
    c.lock_memory |= args.lock_memory;
    set(&mut c.delay, args.delay);
    set(&mut c.lag, args.lag);
    set(&mut c.barrier.slew, args.slew);
    if let Some(e) = &args.model_error {
        c.barrier.model_error =
            e.as_slice()
                .try_into()
                .map_err(|_| lbcbf_node::NodeError::InvalidConfig {
                    field: "barrier.model_error",
                    value: format!("{e:?}"),
                    expected: "four values x,y,v,theta",
                })?;
    }
    set(&mut c.robot.radius, args.radius);
    set(&mut c.barrier.b, args.b);
    set(&mut c.barrier.gamma, args.gamma);
    set(&mut c.odom_timeout, args.odom_timeout);
    set(&mut c.scan_timeout, args.scan_timeout);
    set(&mut c.cmd_timeout, args.cmd_timeout);
    set(&mut c.stop_pub_timeout, args.stop_pub_timeout);
    if args.no_scan {
        c.scan.enabled = false;
    }
    c.topics.stamped |= args.stamped;
    c.use_sim_time |= args.use_sim_time;
    if args.no_tf {
        c.tf.enabled = false;
    }
    if let Some(p) = &args.key_prefix {
        c.key_prefix = p.clone();
    }
    if args.rmw_zenoh {
        c.key_format = lbcbf_node::KeyFormat::RmwZenoh;
    }
    c.validate()?;
    Ok(c)
}

fn main() -> ExitCode {
    let args = Args::parse();
    // SIGINT and SIGTERM end the run after its last zero command
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        if let Err(e) = signal_hook::flag::register(signal, Arc::clone(&stop)) {
            eprintln!("lbcbf-node: cannot handle signal {signal}: {e}");
            return ExitCode::FAILURE;
        }
    }
    let result = config(&args).and_then(|c| run(c, args.seconds, stop));
    match result {
        Ok(s) => {
            eprintln!(
                "lbcbf-node: {} ticks, {} stops, {} quiet (idle), {} late",
                s.ticks, s.stops, s.quiet, s.late
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("lbcbf-node: {e}");
            ExitCode::FAILURE
        }
    }
}
