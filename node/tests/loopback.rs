//! The node on Zenoh over loopback only (`tcp/127.0.0.1`, multicast
//! scouting off), against a client session in the test: a map, odometry of
//! a simulated base and a planner command in; filtered commands and
//! statuses out; a stale odometry stream and a malformed payload stop it.
//! Bounded: about 6 s.

mod common;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, mpsc};
use std::time::{Duration, Instant};

use common::{Base, free_port, room, start};
use lbcbf_node::msgs::{DiagnosticStatus, RosMessage, Twist};
use lbcbf_node::{NodeConfig, run, zenoh_config};
use zenoh::Wait;

#[test]
fn the_node_filters_and_stops_over_loopback() {
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let mut cfg = NodeConfig::default();
    cfg.zenoh.listen = vec![endpoint.clone()];
    cfg.scan.enabled = false;
    cfg.key_prefix = format!("lbcbf_test_{port}");
    let (stop, node) = start(&cfg);
    // the client: connect to the node only
    let mut client_cfg = NodeConfig::default();
    client_cfg.zenoh.connect = vec![endpoint];
    client_cfg.zenoh.access_control = false;
    let mut zc = zenoh_config(&client_cfg).unwrap();
    zc.insert_json5("connect/timeout_ms", "5000").unwrap();
    let session = zenoh::open(zc).wait().unwrap();
    let (tx, rx) = mpsc::channel::<(Instant, Twist, DiagnosticStatus)>();
    let (ctx, crx) = mpsc::channel::<Twist>();
    let _cmd_sub = session
        .declare_subscriber(cfg.key("cmd_vel"))
        .callback(move |s| {
            let _ = ctx.send(Twist::from_cdr(&s.payload().to_bytes()).unwrap());
        })
        .wait()
        .unwrap();
    let _status_sub = session
        .declare_subscriber(cfg.key("lbcbf/status"))
        .callback(move |s| {
            let st = DiagnosticStatus::from_cdr(&s.payload().to_bytes()).unwrap();
            let _ = tx.send((Instant::now(), Twist::default(), st));
        })
        .wait()
        .unwrap();
    let put = |topic: &str, bytes: Vec<u8>| session.put(cfg.key(topic), bytes).wait().unwrap();
    let mut base = Base::new([0.8, 1.5], 0.0, 0);
    let map = room(80, 60, None).to_cdr();
    let t0 = Instant::now();
    let mut filtering = 0;
    let mut moving = 0;
    let mut min_x_gap = f64::INFINITY;
    let mut last_cmd = Twist::default();
    let mut last_map = None::<Instant>;
    // 4 s of driving at 50 Hz
    while t0.elapsed() < Duration::from_secs(4) {
        if last_map.is_none_or(|t| t.elapsed() > Duration::from_millis(500)) && filtering == 0 {
            put("map", map.clone());
            last_map = Some(Instant::now());
        }
        put("odom", base.odometry("map").to_cdr());
        put("cmd_vel_nav", Twist::planar(0.5, 0.0).to_cdr());
        std::thread::sleep(Duration::from_millis(20));
        while let Ok(t) = crx.try_recv() {
            last_cmd = t;
            moving += usize::from(t.linear[0] > 0.0);
        }
        while let Ok((_, _, st)) = rx.try_recv() {
            filtering += usize::from(st.value("state") == Some("filtering"));
        }
        base.advance(last_cmd, 0.02, 4, &mut |p| {
            min_x_gap = min_x_gap.min(3.95 - 0.2 - p.x)
        });
    }
    assert!(filtering > 50, "{filtering} filtering statuses");
    assert!(moving > 50, "{moving} moving commands");
    assert!(base.p.x > 1.0, "x = {}", base.p.x);
    assert!(min_x_gap > 0.0);
    // odometry goes quiet: a stop within the timeout and a period (plus
    // the scheduler's jitter)
    let quiet = Instant::now();
    let mut stopped = None;
    while quiet.elapsed() < Duration::from_secs(2) && stopped.is_none() {
        put("cmd_vel_nav", Twist::planar(0.5, 0.0).to_cdr());
        std::thread::sleep(Duration::from_millis(10));
        while let Ok((at, _, st)) = rx.try_recv() {
            if st.message.contains("stale") && stopped.is_none() {
                assert_eq!(st.level, 2);
                stopped = Some(at - quiet);
            }
        }
    }
    let stopped = stopped.expect("a stale-odometry stop");
    eprintln!(
        "stale odometry: stop {:.1} ms after the last message",
        stopped.as_secs_f64() * 1e3
    );
    assert!(
        stopped.as_secs_f64() < cfg.odom_timeout + cfg.period() + 0.1,
        "{stopped:?}"
    );
    // a malformed odometry: a stop that says so, the node still alive
    put("odom", vec![0, 1, 0, 0, 42]);
    let mut malformed = false;
    let until = Instant::now() + Duration::from_secs(2);
    while Instant::now() < until && !malformed {
        put("odom", vec![0, 1, 0, 0, 42]);
        std::thread::sleep(Duration::from_millis(10));
        while let Ok((_, _, st)) = rx.try_recv() {
            malformed |= st.message.contains("malformed");
        }
    }
    assert!(malformed);
    while let Ok(t) = crx.try_recv() {
        last_cmd = t;
    }
    assert_eq!(last_cmd, Twist::default());
    stop.store(true, Ordering::Relaxed);
    let summary = node.join().unwrap().unwrap();
    assert!(summary.ticks > 200 && summary.stops > 0, "{summary:?}");
    session.close().wait().unwrap();
}

/// `map.file` (the `--map` flag): the node loads a map_server map at start
/// and does not wait for the map topic; it then stops for the first input
/// it lacks (odometry).
#[test]
fn a_map_file_replaces_the_map_topic() {
    let dir = tempfile::tempdir().unwrap();
    // a 40 x 30 PGM (P5), free inside, walls at the edge
    let (w, h) = (40usize, 30usize);
    let mut pgm = format!("P5\n{w} {h}\n255\n").into_bytes();
    for y in 0..h {
        for x in 0..w {
            let wall = x == 0 || y == 0 || x == w - 1 || y == h - 1;
            pgm.push(if wall { 0 } else { 254 });
        }
    }
    std::fs::write(dir.path().join("room.pgm"), pgm).unwrap();
    let yaml = dir.path().join("room.yaml");
    std::fs::write(
        &yaml,
        "image: room.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
    )
    .unwrap();
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let mut cfg = NodeConfig::default();
    cfg.zenoh.listen = vec![endpoint.clone()];
    cfg.key_prefix = format!("lbcbf_map_{port}");
    cfg.map.file = Some(yaml);
    let (stop, node) = start(&cfg);
    let mut client_cfg = NodeConfig::default();
    client_cfg.zenoh.connect = vec![endpoint];
    client_cfg.zenoh.access_control = false;
    let session = zenoh::open(zenoh_config(&client_cfg).unwrap())
        .wait()
        .unwrap();
    let (tx, rx) = mpsc::channel::<DiagnosticStatus>();
    let _sub = session
        .declare_subscriber(cfg.key("lbcbf/status"))
        .callback(move |s| {
            let _ = tx.send(DiagnosticStatus::from_cdr(&s.payload().to_bytes()).unwrap());
        })
        .wait()
        .unwrap();
    let st = rx.recv_timeout(Duration::from_secs(10)).expect("a status");
    assert!(
        st.message.contains("nothing received on `odom`"),
        "{}",
        st.message
    );
    stop.store(true, Ordering::Relaxed);
    node.join().unwrap().unwrap();
    // a missing map file fails at start, with the path
    let mut bad = cfg.clone();
    bad.map.file = Some(dir.path().join("missing.yaml"));
    bad.zenoh.listen.clear();
    let e = run(bad, Some(1.0), Arc::new(AtomicBool::new(false))).unwrap_err();
    assert!(e.to_string().contains("missing.yaml"), "{e}");
    session.close().wait().unwrap();
}
