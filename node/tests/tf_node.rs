//! A stock ROS 2 base: odometry in `odom`, localisation as `map -> odom` on
//! `/tf`, the scanner's mount on `/tf_static`, and Nav2's `TwistStamped`.
//! The oracle is a node fed the same robot directly in the map frame with
//! the mount in its configuration: both must command the same.

mod common;

use common::{Base, grid, lidar, node_with_map, room, scan};
use lbcbf_node::msgs::{RosMessage, TfMessage, Time, TransformStamped, Twist, TwistStamped};
use lbcbf_node::tf::{Pose2, TfError};
use lbcbf_node::{Message, NodeConfig, SafetyNode, StopReason, Topic, decode, decode_for};

const T: f64 = 0.02;
/// The scanner on a TurtleBot3 Burger: 32 mm behind the base's centre.
const MOUNT: Pose2 = Pose2 {
    x: -0.032,
    y: 0.0,
    theta: 0.0,
};

fn tf(parent: &str, child: &str, p: Pose2) -> Vec<u8> {
    TfMessage {
        transforms: vec![TransformStamped::planar(
            parent,
            child,
            Time::default(),
            [p.x, p.y],
            p.theta,
        )],
    }
    .to_cdr()
}

/// The stock tree: `base_footprint -> base_link -> base_scan` (static).
fn static_tree() -> Vec<u8> {
    TfMessage {
        transforms: vec![
            TransformStamped::planar(
                "base_footprint",
                "base_link",
                Time::default(),
                [0.0, 0.0],
                0.0,
            ),
            TransformStamped::planar(
                "base_link",
                "base_scan",
                Time::default(),
                [MOUNT.x, MOUNT.y],
                MOUNT.theta,
            ),
        ],
    }
    .to_cdr()
}

fn receive(node: &mut SafetyNode, topic: Topic, bytes: &[u8], now: f64) {
    let m = decode_for(node.config(), topic, bytes);
    assert!(m.is_ok(), "{topic:?}: {m:?}");
    node.receive(topic, m, now);
}

/// The scan from the scanner's pose (the base's pose and the mount).
fn mounted_scan(base: &Base) -> Vec<u8> {
    let map = room(80, 60, None);
    let p = Pose2 {
        x: base.p.x,
        y: base.p.y,
        theta: base.theta,
    }
    .then(&MOUNT);
    let sensor = Base::new([p.x, p.y], p.theta, 0);
    scan(&mut lidar(), &grid(&map), &sensor, &[]).to_cdr()
}

fn cfg() -> NodeConfig {
    NodeConfig::default()
}

/// The base's odometry in `odom`, where `map -> odom` is `map_odom`.
fn odom_in_odom(base: &Base, map_odom: Pose2) -> Vec<u8> {
    let p = map_odom.inverse().then(&Pose2 {
        x: base.p.x,
        y: base.p.y,
        theta: base.theta,
    });
    lbcbf_node::msgs::Odometry::planar(
        "odom",
        Time::default(),
        [p.x, p.y],
        p.theta,
        base.v,
        base.omega,
    )
    .to_cdr()
}

#[test]
fn odometry_in_odom_with_tf_commands_as_odometry_in_the_map() {
    let map = room(80, 60, None);
    let map_odom = Pose2 {
        x: 0.7,
        y: -0.4,
        theta: 0.35,
    };
    let mut oracle_cfg = cfg();
    oracle_cfg.scan.offset = [MOUNT.x, MOUNT.y, MOUNT.theta];
    oracle_cfg.tf.enabled = false;
    let mut oracle = node_with_map(oracle_cfg, &map);
    let mut stock = node_with_map(cfg(), &map);
    receive(&mut stock, Topic::TfStatic, &static_tree(), 0.0);
    let mut base = Base::new([1.0, 1.2], 0.3, 0);
    let mut modified = 0;
    for k in 0..400 {
        let now = k as f64 * T;
        let cmd = Twist::planar(0.22, 0.4 * (0.5 * now).sin()).to_cdr();
        receive(
            &mut oracle,
            Topic::Odom,
            &base.odometry("map").to_cdr(),
            now,
        );
        receive(&mut stock, Topic::Odom, &odom_in_odom(&base, map_odom), now);
        receive(&mut stock, Topic::Tf, &tf("map", "odom", map_odom), now);
        if k % 5 == 0 {
            let s = mounted_scan(&base);
            receive(&mut oracle, Topic::Scan, &s, now);
            receive(&mut stock, Topic::Scan, &s, now);
        }
        receive(&mut oracle, Topic::Cmd, &cmd, now);
        receive(&mut stock, Topic::Cmd, &cmd, now);
        let (a, b) = (oracle.tick(now + 1e-4), stock.tick(now + 1e-4));
        assert_eq!(a.stop, None, "{k}: {:?}", a.stop);
        assert_eq!(b.stop, None, "{k}: {:?}", b.stop);
        for i in 0..3 {
            assert!(
                (a.twist.linear[i] - b.twist.linear[i]).abs() < 1e-9
                    && (a.twist.angular[i] - b.twist.angular[i]).abs() < 1e-9,
                "{k}: {:?} vs {:?}",
                a.twist,
                b.twist
            );
        }
        modified += usize::from(a.twist.linear[0] < 0.22 - 1e-6);
        base.advance(b.twist, T, 4, &mut |_| {});
    }
    // the walls were near enough for the filter to act
    assert!(modified > 10, "{modified}");
    let t = stock.tick(400.0 * T);
    assert_eq!(
        stock.status(&t, 400.0 * T).value("relocalisations"),
        Some("0")
    );
}

#[test]
fn a_missing_or_stale_map_to_odom_stops_and_a_static_mount_never_ages() {
    let mut node = node_with_map(cfg(), &room(80, 60, None));
    receive(&mut node, Topic::TfStatic, &static_tree(), 0.0);
    let base = Base::new([1.0, 1.5], 0.0, 0);
    let id = Pose2::IDENTITY;
    let feed = |node: &mut SafetyNode, now: f64| {
        receive(node, Topic::Odom, &odom_in_odom(&base, id), now);
        receive(node, Topic::Scan, &mounted_scan(&base), now);
        receive(node, Topic::Cmd, &Twist::planar(0.1, 0.0).to_cdr(), now);
    };
    feed(&mut node, 0.0);
    match node.tick(0.01).stop {
        Some(StopReason::Transform {
            parent,
            child,
            error: TfError::Missing,
        }) => assert_eq!((parent.as_str(), child.as_str()), ("map", "odom")),
        other => panic!("{other:?}"),
    }
    let timeout = node.config().tf.timeout;
    receive(&mut node, Topic::Tf, &tf("map", "odom", id), 0.02);
    let mut stopped = None;
    for k in 1..100 {
        let now = 0.02 + k as f64 * T;
        feed(&mut node, now);
        let t = node.tick(now);
        if let Some(r) = t.stop.clone() {
            let StopReason::Transform {
                error: TfError::Stale { age },
                ..
            } = r
            else {
                panic!("{r:?}")
            };
            assert!(age > timeout && age <= timeout + T + 1e-9, "{age}");
            let msg = node.status(&t, now).message;
            assert!(msg.contains("stale"), "{msg}");
            stopped = Some(now);
            break;
        }
        // the static mount is older than the timeout too, and still good
        assert!(now - 0.02 <= timeout + 1e-9);
    }
    assert!(stopped.is_some());
    // a fresh map -> odom resumes
    let now = stopped.unwrap() + T;
    receive(&mut node, Topic::Tf, &tf("map", "odom", id), now);
    feed(&mut node, now);
    assert_eq!(node.tick(now).stop, None);
}

#[test]
fn a_jump_of_map_to_odom_is_a_relocalisation_the_filter_restarts_from() {
    let mut node = node_with_map(cfg(), &room(80, 60, None));
    receive(&mut node, Topic::TfStatic, &static_tree(), 0.0);
    let mut base = Base::new([1.0, 1.5], 0.0, 0);
    let mut map_odom = Pose2::IDENTITY;
    let mut last = None;
    for k in 0..100 {
        let now = k as f64 * T;
        if k == 50 {
            // AMCL corrects the drift: the robot is 0.2 m further on
            map_odom = Pose2 {
                x: 0.2,
                y: 0.0,
                theta: 0.0,
            };
        }
        receive(&mut node, Topic::Tf, &tf("map", "odom", map_odom), now);
        receive(
            &mut node,
            Topic::Odom,
            &odom_in_odom(&base, Pose2::IDENTITY),
            now,
        );
        receive(&mut node, Topic::Scan, &mounted_scan(&base), now);
        receive(
            &mut node,
            Topic::Cmd,
            &Twist::planar(0.1, 0.0).to_cdr(),
            now,
        );
        let t = node.tick(now + 1e-4);
        assert_eq!(t.stop, None, "{k}: {:?}", t.stop);
        let relocs = node
            .status(&t, now)
            .value("relocalisations")
            .map(str::to_string);
        assert_eq!(
            relocs.as_deref(),
            Some(if k < 50 { "0" } else { "1" }),
            "{k}"
        );
        base.advance(t.twist, T, 1, &mut |_| {});
        last = Some(t);
    }
    assert!(last.unwrap().twist.linear[0] > 0.0);
}

#[test]
fn a_stamped_command_is_read_written_and_aged_by_its_stamp() {
    let mut c = cfg();
    c.topics.stamped = true;
    c.tf.enabled = false;
    c.scan.enabled = false;
    let stamped = |t: f64, v: f64| {
        TwistStamped {
            header: lbcbf_node::msgs::Header {
                stamp: Time::from_seconds(t),
                frame_id: "base_link".into(),
            },
            twist: Twist::planar(v, 0.0),
        }
        .to_cdr()
    };
    // a plain Twist is not a TwistStamped, and the other way round
    assert!(decode_for(&c, Topic::Cmd, &Twist::planar(0.1, 0.0).to_cdr()).is_err());
    assert!(decode(Topic::Cmd, &stamped(1.0, 0.1)).is_err());
    match decode_for(&c, Topic::Cmd, &stamped(12.5, 0.1)).unwrap() {
        Message::CmdStamped(m) => {
            assert_eq!(m.twist, Twist::planar(0.1, 0.0));
            assert_eq!(m.header.stamp.seconds(), 12.5);
        }
        other => panic!("{other:?}"),
    }
    let epoch = 1.7e9;
    let base = Base::new([1.0, 1.5], 0.0, 0);
    let run = |c: &NodeConfig, stamp_lag: f64| {
        let mut node = node_with_map(c.clone(), &room(80, 60, None));
        node.set_ros_epoch(epoch);
        let now = 0.3;
        receive(&mut node, Topic::Odom, &base.odometry("map").to_cdr(), now);
        receive(
            &mut node,
            Topic::Cmd,
            &stamped(epoch + now - stamp_lag, 0.1),
            now,
        );
        node.tick(now + 1e-3)
    };
    let t = run(&c, 0.01);
    assert_eq!(t.stop, None, "{:?}", t.stop);
    assert!(t.twist.linear[0] > 0.0);
    // received just now, stamped a second ago (or ahead): stale
    for lag in [1.0, -1.0] {
        match run(&c, lag).stop {
            Some(StopReason::Stale {
                topic: Topic::Cmd,
                age,
                ..
            }) => assert!((age - lag).abs() < 0.01, "{age}"),
            other => panic!("{lag}: {other:?}"),
        }
    }
    // under simulated time the stamp is not compared with the wall clock
    let mut sim = c.clone();
    sim.check_stamps = false;
    assert_eq!(run(&sim, 1.0).stop, None);
}

/// `/tf` counts from its stamps: a `map -> odom` stamped older than
/// `tf.timeout` is stale however late it arrives; stamped now, it places
/// the odometry.
#[test]
fn a_transform_is_aged_by_its_stamp() {
    let epoch = 1.7e9;
    let base = Base::new([1.0, 1.2], 0.3, 0);
    let mut c = cfg();
    c.scan.enabled = false;
    let map_odom = Pose2 {
        x: 0.0,
        y: 0.0,
        theta: 0.0,
    };
    for (lag, stale) in [(0.01, false), (2.0, true)] {
        let mut node = node_with_map(c.clone(), &room(80, 60, None));
        node.set_ros_epoch(epoch);
        let now = 3.0;
        let stamped = TfMessage {
            transforms: vec![TransformStamped::planar(
                "map",
                "odom",
                Time::from_seconds(epoch + now - lag),
                [0.0, 0.0],
                0.0,
            )],
        };
        receive(&mut node, Topic::Tf, &stamped.to_cdr(), now);
        receive(&mut node, Topic::Odom, &odom_in_odom(&base, map_odom), now);
        receive(
            &mut node,
            Topic::Cmd,
            &Twist::planar(0.1, 0.0).to_cdr(),
            now,
        );
        let t = node.tick(now + 0.001);
        match (stale, &t.stop) {
            (false, None) => {}
            (
                true,
                Some(StopReason::Transform {
                    error: TfError::Stale { age },
                    ..
                }),
            ) => assert!((age - lag).abs() < 0.01, "{age}"),
            other => panic!("{lag}: {other:?}"),
        }
    }
}
