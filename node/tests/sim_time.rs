//! Simulated time (`use_sim_time`): the node's clock is `/clock`. Driven
//! over loopback by a clock running at half and at twice the wall
//! clock's speed, the node ticks once per period of that clock, stamps
//! its outputs with it and ages its inputs (stamped in simulated time) by
//! it; before the first `/clock` it stops and says so. Bounded: about 6 s.

mod common;

use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use common::{Base, free_port, room, start};
use lbcbf_node::NodeConfig;
use lbcbf_node::msgs::{Clock, DiagnosticStatus, RosMessage, Time, Twist};
use zenoh::Wait;

/// The node under `/clock` running at `speed` times the wall clock for
/// `wall` seconds: the statuses' tick times (simulated) and how many
/// commands moved the robot. Before the clock starts, every status must
/// say that the node waits for it.
fn run(speed: f64, wall: f64) -> (Vec<f64>, usize) {
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let mut cfg = NodeConfig::default();
    cfg.zenoh.listen = vec![endpoint.clone()];
    cfg.key_prefix = format!("sim{port}");
    cfg.scan.enabled = false;
    cfg.tf.enabled = false;
    cfg.use_sim_time = true;
    let (stop, node) = start(&cfg);
    let session = common::peer(&endpoint);
    let w = common::watch(&session, &cfg);
    let (srx, crx) = (&w.statuses, &w.cmds);
    let put = |topic: &str, bytes: Vec<u8>| session.put(cfg.key(topic), bytes).wait().unwrap();
    let base = Base::new([0.8, 1.5], 0.0, 0);
    let map = room(80, 60, None).to_cdr();
    // before any clock: the node stops and says why (statuses at the
    // wall clock's rate, once the peer is connected)
    let mut early = Vec::new();
    let until = Instant::now() + Duration::from_secs(10);
    while early.len() < 10 && Instant::now() < until {
        early.extend(srx.recv_timeout(Duration::from_millis(100)).ok());
    }
    assert!(
        early.len() >= 10,
        "{} statuses before the clock",
        early.len()
    );
    for s in &early {
        assert!(s.message.contains("clock"), "{speed}: {}", s.message);
    }
    let sim0 = 1000.0;
    let t0 = Instant::now();
    let mut k = 0;
    while t0.elapsed().as_secs_f64() < wall {
        let sim = sim0 + speed * t0.elapsed().as_secs_f64();
        put(
            &cfg.topics.clock,
            Clock {
                clock: Time::from_seconds(sim),
            }
            .to_cdr(),
        );
        if k % 5 == 0 {
            // every 10 ms of wall time, stamped in simulated time
            if k % 100 == 0 {
                put(&cfg.topics.map, map.clone());
            }
            let mut o = base.odometry("map");
            o.header.stamp = Time::from_seconds(sim);
            put(&cfg.topics.odom, o.to_cdr());
            put(&cfg.topics.cmd_in, Twist::planar(0.2, 0.0).to_cdr());
        }
        k += 1;
        std::thread::sleep(Duration::from_millis(2));
    }
    stop.store(true, Ordering::Relaxed);
    node.join().unwrap().unwrap();
    session.close().wait().unwrap();
    let statuses: Vec<DiagnosticStatus> = srx.try_iter().collect();
    let times = statuses
        .iter()
        .filter_map(|s| s.value("t").and_then(|t| t.parse::<f64>().ok()))
        .filter(|t| *t >= sim0)
        .collect();
    let moving = crx.try_iter().filter(|t| t.linear[0] > 0.0).count();
    (times, moving)
}

#[test]
fn the_node_ticks_on_a_clock_at_half_and_twice_the_wall_clock() {
    for speed in [0.5, 2.0] {
        let wall = 2.0;
        let (times, moving) = run(speed, wall);
        // one tick per period of simulated time (50 Hz): as many as the
        // clock ran periods, each 20 ms of it after the previous
        let span = times.last().unwrap() - times.first().unwrap();
        let expected = speed * wall * 50.0;
        assert!(
            (times.len() as f64 - expected).abs() < 0.1 * expected + 5.0,
            "{speed}: {} ticks in {span} s of simulated time, {expected} expected",
            times.len()
        );
        let steps: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
        let mean = span / steps.len() as f64;
        assert!((mean - 0.02).abs() < 0.002, "{speed}: mean step {mean}");
        assert!(steps.iter().all(|d| *d > 0.0), "{speed}: time went back");
        // inputs stamped in simulated time are fresh: the robot drives
        assert!(
            moving as f64 > 0.5 * expected,
            "{speed}: {moving} moving commands"
        );
    }
}
