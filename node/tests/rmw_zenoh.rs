//! rmw_zenoh's key format: topic keys, liveliness tokens and attachments
//! as ros2/rmw_zenoh's design writes them, then the node in that format on
//! loopback (its tokens in the graph, its commands on rmw_zenoh's keys with
//! attachments). Bounded: about 5 s.

mod common;

use std::sync::atomic::Ordering;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use common::{Base, free_port, map_odom, room, start};
use lbcbf_node::msgs::{RosMessage, Twist};
use lbcbf_node::rmw_zenoh::{attachment, dds_type, gid, liveliness_tokens, read_attachment};
use lbcbf_node::{KeyFormat, NodeConfig, zenoh_config};
use zenoh::Wait;

/// The GID the tests' publishers put in their attachments.
const PEER_GID: [u8; 16] = [7; 16];

const TWIST: &str = "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a";

fn rmw(prefix: &str, domain: u32) -> NodeConfig {
    NodeConfig {
        key_format: KeyFormat::RmwZenoh,
        key_prefix: prefix.into(),
        rmw_zenoh: lbcbf_node::RmwZenohConfig {
            domain_id: domain,
            ..Default::default()
        },
        ..Default::default()
    }
}

#[test]
fn topic_keys_are_domain_name_type_and_hash() {
    assert_eq!(
        dds_type("geometry_msgs/msg/Twist"),
        "geometry_msgs::msg::dds_::Twist_"
    );
    let cfg = rmw("", 0);
    assert_eq!(
        cfg.topic_key("cmd_vel", "geometry_msgs/msg/Twist"),
        format!("0/cmd_vel/geometry_msgs::msg::dds_::Twist_/{TWIST}")
    );
    // a namespace prefixes relative names, not absolute ones
    let cfg = rmw("robot1", 7);
    assert_eq!(
        cfg.topic_key("cmd_vel", "geometry_msgs/msg/Twist"),
        format!("7/robot1/cmd_vel/geometry_msgs::msg::dds_::Twist_/{TWIST}")
    );
    assert!(
        cfg.topic_key("/tf", "tf2_msgs/msg/TFMessage")
            .starts_with("7/tf/tf2_msgs::msg::dds_::TFMessage_/RIHS01_")
    );
    // the bridge's format is the plain name behind the prefix
    let mut bridge = cfg.clone();
    bridge.key_format = KeyFormat::Bridge;
    assert_eq!(
        bridge.topic_key("cmd_vel", "geometry_msgs/msg/Twist"),
        "robot1/cmd_vel"
    );
}

#[test]
fn liveliness_tokens_name_the_node_and_each_endpoint() {
    let mut cfg = rmw("robot1", 7);
    cfg.tf.enabled = false;
    let t = liveliness_tokens(&cfg, "aac3178e146ba6f1fc6e6a4085e77f21");
    let node = "%/%robot1/lbcbf_safety_filter";
    assert_eq!(
        t[0],
        format!("@ros2_lv/7/aac3178e146ba6f1fc6e6a4085e77f21/0/0/NN/{node}")
    );
    // subscriptions (command, odometry, scan, map), then the publishers
    // (command, status, diagnostics, safe set, markers)
    let kinds: Vec<&str> = t[1..]
        .iter()
        .map(|k| k.split('/').nth(5).unwrap())
        .collect();
    assert_eq!(
        kinds,
        ["MS", "MS", "MS", "MS", "MP", "MP", "MP", "MP", "MP"]
    );
    assert_eq!(
        t[1],
        format!(
            "@ros2_lv/7/aac3178e146ba6f1fc6e6a4085e77f21/0/1/MS/{node}/%robot1%cmd_vel_nav/\
             geometry_msgs::msg::dds_::Twist_/{TWIST}/::,10:,:,:,,"
        )
    );
    // the design's listener example: rmw_zenoh's default depth is 42, so
    // a depth of 10 is written
    assert_eq!(
        liveliness_tokens(
            &NodeConfig {
                key_format: KeyFormat::RmwZenoh,
                rmw_zenoh: lbcbf_node::RmwZenohConfig {
                    domain_id: 2,
                    node_name: "listener".into()
                },
                ..Default::default()
            },
            "aac3178e146ba6f1fc6e6a4085e77f21"
        )[0],
        "@ros2_lv/2/aac3178e146ba6f1fc6e6a4085e77f21/0/0/NN/%/%/listener"
    );
    let qos = |i: usize| t[i].rsplit('/').next().unwrap().to_string();
    assert_eq!(qos(3), "2::,5:,:,:,,"); // scans: best effort, depth 5
    assert_eq!(qos(4), ":1:,1:,:,:,,"); // the map: transient local, depth 1
    assert!(t[5].contains("/MP/") && t[5].contains("/%robot1%cmd_vel/"));
    assert!(t[6].contains("/%robot1%lbcbf%status/diagnostic_msgs::msg::dds_::DiagnosticStatus_/"));
    // `/diagnostics` is absolute: outside the namespace
    assert!(
        t[7].contains("/MP/")
            && t[7].contains("/%diagnostics/diagnostic_msgs::msg::dds_::DiagnosticArray_/")
    );
    assert!(t[8].contains("/%robot1%lbcbf%safe_set/nav_msgs::msg::dds_::OccupancyGrid_/"));
    assert!(t[9].contains("/%robot1%lbcbf%markers/visualization_msgs::msg::dds_::MarkerArray_/"));
    // every token: 13 chunks, none empty (a Zenoh key has no `//`)
    for k in &t[1..] {
        assert_eq!(k.split('/').count(), 13, "{k}");
        assert!(!k.contains("//"), "{k}");
    }
}

#[test]
fn attachments_are_zenoh_ext_serialized() {
    let g: [u8; 16] = std::array::from_fn(|i| i as u8);
    let a = attachment(42, 1_700_000_000_123_456_789, &g);
    // little-endian integers, the GID as a sequence of 16 (LEB128 length)
    let mut want = 42i64.to_le_bytes().to_vec();
    want.extend_from_slice(&1_700_000_000_123_456_789i64.to_le_bytes());
    want.push(16);
    want.extend_from_slice(&g);
    assert_eq!(a, want);
    assert_eq!(a.len(), 33);
    assert_eq!(
        read_attachment(&a),
        Some((42, 1_700_000_000_123_456_789, g))
    );
    assert_eq!(read_attachment(&a[..a.len() - 1]), None);
    assert_eq!(read_attachment(b"junk"), None);
    // a GID is the token's 128-bit hash: equal tokens, equal GIDs
    assert_eq!(gid("@ros2_lv/0/a"), gid("@ros2_lv/0/a"));
    assert_ne!(gid("@ros2_lv/0/a"), gid("@ros2_lv/0/b"));
}

/// The node in rmw_zenoh's format (no scan, no TF) listening on a free
/// loopback port, its namespace `<name><port>`, and a peer session
/// connected to it.
fn node_and_peer(
    name: &str,
) -> (
    NodeConfig,
    std::sync::Arc<std::sync::atomic::AtomicBool>,
    std::thread::JoinHandle<Result<lbcbf_node::RunSummary, lbcbf_node::NodeError>>,
    zenoh::Session,
) {
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let mut cfg = rmw(&format!("{name}{port}"), 0);
    cfg.zenoh.listen = vec![endpoint.clone()];
    cfg.scan.enabled = false;
    cfg.tf.enabled = false;
    let (stop, node) = start(&cfg);
    let session = common::peer(&endpoint);
    (cfg, stop, node, session)
}

#[test]
fn the_node_in_rmw_zenohs_format_is_in_the_graph_and_filters() {
    let (cfg, stop, node, session) = node_and_peer("rmw");
    let (tx, rx) = mpsc::channel::<(Twist, Option<(i64, i64, [u8; 16])>)>();
    let _sub = session
        .declare_subscriber(cfg.topic_key("cmd_vel", Twist::TYPE))
        .callback(move |s| {
            let a = s.attachment().and_then(|a| read_attachment(&a.to_bytes()));
            let _ = tx.send((Twist::from_cdr(&s.payload().to_bytes()).unwrap(), a));
        })
        .wait()
        .unwrap();
    let seq = std::cell::Cell::new(0);
    let put = |topic: &str, ros_type: &str, bytes: Vec<u8>| {
        seq.set(seq.get() + 1);
        session
            .put(cfg.topic_key(topic, ros_type), bytes)
            .attachment(attachment(seq.get(), 0, &PEER_GID))
            .wait()
            .unwrap()
    };
    let base = Base::new([0.8, 1.5], 0.0, 0);
    let map = room(80, 60, None).to_cdr();
    let t0 = Instant::now();
    let mut k = 0;
    while t0.elapsed() < Duration::from_secs(3) {
        if k % 25 == 0 {
            put("map", "nav_msgs/msg/OccupancyGrid", map.clone());
        }
        put(
            "odom",
            "nav_msgs/msg/Odometry",
            base.odometry("map").to_cdr(),
        );
        put("cmd_vel_nav", Twist::TYPE, Twist::planar(0.2, 0.0).to_cdr());
        std::thread::sleep(Duration::from_millis(20));
        k += 1;
    }
    // the graph: the node's token and its endpoints', under its session
    let replies = session
        .liveliness()
        .get("@ros2_lv/0/**")
        .timeout(Duration::from_secs(2))
        .wait()
        .unwrap();
    let mut tokens = Vec::new();
    while let Ok(r) = replies.recv_timeout(Duration::from_secs(2)) {
        match r {
            Some(r) => tokens.extend(r.result().ok().map(|s| s.key_expr().to_string())),
            None => break,
        }
    }
    let node_token = tokens
        .iter()
        .find(|t| t.contains("/NN/"))
        .unwrap_or_else(|| panic!("no node token in {tokens:?}"));
    let zid = node_token.split('/').nth(2).unwrap().to_string();
    let want = liveliness_tokens(&cfg, &zid);
    tokens.sort();
    let mut sorted = want.clone();
    sorted.sort();
    assert_eq!(tokens, sorted);
    // the commands: moving ones, each with an attachment of rising sequence
    // numbers and the publisher's GID
    let cmds: Vec<_> = rx.try_iter().collect();
    assert!(cmds.iter().filter(|(t, _)| t.linear[0] > 0.0).count() > 20);
    let gid_cmd = gid(want
        .iter()
        .find(|t| t.contains("/MP/") && t.contains("%cmd_vel/"))
        .unwrap());
    let mut last = 0;
    for (_, a) in &cmds {
        let (seq, ts, g) = a.expect("an attachment on every sample");
        assert!(seq > last, "{seq} after {last}");
        assert!(ts > 1_600_000_000_000_000_000, "{ts}");
        assert_eq!(g, gid_cmd);
        last = seq;
    }
    stop.store(true, Ordering::Relaxed);
    node.join().unwrap().unwrap();
    session.close().wait().unwrap();
}

/// map_server and robot_state_publisher under rmw_zenoh publish `/map` and
/// `/tf_static` once, transient local (zenoh-ext's advanced publisher with
/// a cache of depth 1, detectable, with sporadic heartbeats), before the
/// node starts; they never publish again. The node, started after them,
/// must receive both and drive: its odometry is in `odom`, placed only by
/// the static `map -> odom`, so without `/tf_static` it stops.
#[test]
fn a_map_and_tf_static_published_once_before_the_node_starts_drive_it() {
    use lbcbf_node::msgs::{DiagnosticStatus, OccupancyGridMsg, TfMessage};
    use zenoh_ext::{AdvancedPublisherBuilderExt, CacheConfig, MissDetectionConfig};
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let mut cfg = rmw(&format!("latched{port}"), 0);
    cfg.zenoh.listen = vec![];
    cfg.zenoh.connect = vec![endpoint.clone()];
    cfg.scan.enabled = false;
    // (the node's access control on, as shipped: the history's keys pass)
    assert!(cfg.zenoh.access_control);
    // the ROS graph's side: listening first
    let mut peer = NodeConfig::default();
    peer.zenoh.listen = vec![endpoint];
    peer.zenoh.access_control = false;
    let session = zenoh::open(zenoh_config(&peer).unwrap()).wait().unwrap();
    let latched = |topic: &str, ros_type: &str, bytes: Vec<u8>| {
        let p = session
            .declare_publisher(cfg.topic_key(topic, ros_type))
            .cache(CacheConfig::default().max_samples(1))
            .sample_miss_detection(
                MissDetectionConfig::default().sporadic_heartbeat(Duration::from_millis(500)),
            )
            .publisher_detection()
            .wait()
            .unwrap();
        p.put(bytes)
            .attachment(attachment(1, 0, &PEER_GID))
            .wait()
            .unwrap();
        p
    };
    let _map = latched("map", OccupancyGridMsg::TYPE, room(80, 60, None).to_cdr());
    let _tf_static = latched("tf_static", TfMessage::TYPE, map_odom().to_cdr());
    std::thread::sleep(Duration::from_millis(300));
    let (tx, rx) = mpsc::channel::<Twist>();
    let _sub = session
        .declare_subscriber(cfg.topic_key("cmd_vel", Twist::TYPE))
        .callback(move |s| {
            let _ = tx.send(Twist::from_cdr(&s.payload().to_bytes()).unwrap());
        })
        .wait()
        .unwrap();
    let (status_tx, status_rx) = mpsc::channel::<String>();
    let _status = session
        .declare_subscriber(cfg.topic_key("lbcbf/status", DiagnosticStatus::TYPE))
        .callback(move |s| {
            if let Ok(d) = DiagnosticStatus::from_cdr(&s.payload().to_bytes()) {
                let _ = status_tx.send(d.message);
            }
        })
        .wait()
        .unwrap();
    // the node starts now, after the latched inputs were published
    let (stop, node) = start(&cfg);
    let base = Base::new([0.8, 1.5], 0.0, 0);
    let t0 = Instant::now();
    let seq = std::cell::Cell::new(0);
    while t0.elapsed() < Duration::from_secs(4) {
        let put = |topic: &str, ros_type: &str, bytes: Vec<u8>| {
            seq.set(seq.get() + 1);
            session
                .put(cfg.topic_key(topic, ros_type), bytes)
                .attachment(attachment(seq.get(), 0, &PEER_GID))
                .wait()
                .unwrap()
        };
        put(
            "odom",
            "nav_msgs/msg/Odometry",
            base.odometry("odom").to_cdr(),
        );
        put("cmd_vel_nav", Twist::TYPE, Twist::planar(0.2, 0.0).to_cdr());
        std::thread::sleep(Duration::from_millis(20));
    }
    stop.store(true, Ordering::Relaxed);
    node.join().unwrap().unwrap();
    let cmds: Vec<_> = rx.try_iter().collect();
    let moving = cmds.iter().filter(|t| t.linear[0] > 0.0).count();
    assert!(
        moving > 20,
        "{moving} moving commands of {}: the latched inputs did not reach the node (last status: {:?})",
        cmds.len(),
        {
            let mut m: Vec<String> = status_rx.try_iter().collect();
            m.dedup();
            m
        }
    );
    session.close().wait().unwrap();
}

/// With rmw_zenoh's format each publisher's sequence numbers must rise: a
/// replayed sample (an old number, or the last one again) and one without
/// an attachment are dropped and counted, so replayed odometry does not
/// keep the node filtering: it stops once its odometry is stale.
#[test]
fn replayed_and_unattached_samples_are_dropped_and_counted() {
    use lbcbf_node::msgs::DiagnosticStatus;
    let (cfg, stop, node, session) = node_and_peer("replay");
    let (tx, rx) = mpsc::channel::<(Instant, DiagnosticStatus)>();
    let _sub = session
        .declare_subscriber(cfg.topic_key("lbcbf/status", DiagnosticStatus::TYPE))
        .callback(move |s| {
            if let Ok(d) = DiagnosticStatus::from_cdr(&s.payload().to_bytes()) {
                let _ = tx.send((Instant::now(), d));
            }
        })
        .wait()
        .unwrap();
    let put = |topic: &str, ros_type: &str, bytes: Vec<u8>, seq: Option<i64>| {
        let p = session.put(cfg.topic_key(topic, ros_type), bytes);
        match seq {
            Some(n) => p.attachment(attachment(n, 0, &PEER_GID)).wait().unwrap(),
            None => p.wait().unwrap(),
        }
    };
    let base = Base::new([0.8, 1.5], 0.0, 0);
    let map = room(80, 60, None).to_cdr();
    let odom = base.odometry("map").to_cdr();
    let t0 = Instant::now();
    let mut n = 0;
    // fresh odometry for 2 s, then only replays of it (and unattached
    // copies) for 1.5 s; the planner's command stays fresh throughout
    let mut replays_from = None;
    while t0.elapsed() < Duration::from_secs_f64(3.5) {
        n += 1;
        if n % 25 == 1 {
            put("map", "nav_msgs/msg/OccupancyGrid", map.clone(), Some(n));
        }
        let fresh = t0.elapsed() < Duration::from_secs(2);
        if fresh {
            put("odom", "nav_msgs/msg/Odometry", odom.clone(), Some(n));
        } else {
            replays_from.get_or_insert(Instant::now());
            put("odom", "nav_msgs/msg/Odometry", odom.clone(), Some(n % 50));
            put("odom", "nav_msgs/msg/Odometry", odom.clone(), None);
        }
        put(
            "cmd_vel_nav",
            Twist::TYPE,
            Twist::planar(0.1, 0.0).to_cdr(),
            Some(n),
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    stop.store(true, Ordering::Relaxed);
    node.join().unwrap().unwrap();
    let statuses: Vec<_> = rx.try_iter().collect();
    let replays_from = replays_from.unwrap();
    let before: Vec<_> = statuses.iter().filter(|(t, _)| *t < replays_from).collect();
    assert!(
        before
            .iter()
            .any(|(_, s)| s.value("state") == Some("filtering")),
        "never filtered"
    );
    // 0.5 s into the replays: stopped for stale odometry, every tick
    let late: Vec<_> = statuses
        .iter()
        .filter(|(t, s)| {
            *t > replays_from + Duration::from_millis(500) && !s.message.contains("ending")
        })
        .collect();
    assert!(late.len() > 20, "{}", late.len());
    for (_, s) in &late {
        assert!(
            s.message.contains("odom") && s.message.contains("stale"),
            "{}",
            s.message
        );
    }
    let last = &late.last().unwrap().1;
    let count = |k: &str| {
        last.value(k)
            .and_then(|v| v.parse::<u64>().ok())
            .unwrap_or(0)
    };
    assert!(count("replayed_odom") > 20, "{:?}", last.values);
    assert!(count("unattached_odom") > 20, "{:?}", last.values);
    session.close().wait().unwrap();
}
