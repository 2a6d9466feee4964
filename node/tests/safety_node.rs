//! The node's logic without the network: every fault stops the robot with
//! its reason, and the filtered commands keep a simulated base clear of
//! the map's walls and of a person seen only by the scanner, between
//! samples.

mod common;

use common::{Base, grid, lidar, map_odom, node_with_map, room, scan};
use lbcbf_map::Disk;
use lbcbf_node::msgs::{LaserScan, RosMessage, TfMessage, Time, TransformStamped, Twist};
use lbcbf_node::{FallbackConfig, NodeConfig, SafetyNode, StopReason, Topic, decode};
use nalgebra::Vector2;
use rand::{RngExt, SeedableRng};

const T: f64 = 0.02;

fn cfg(scan: bool) -> NodeConfig {
    let mut c = NodeConfig::default();
    c.scan.enabled = scan;
    c
}

fn feed(node: &mut SafetyNode, base: &Base, cmd: Twist, now: f64) {
    feed_in(node, base, "map", cmd, now);
}

/// Odometry in `frame` and the command `cmd`, received at `now`.
fn feed_in(node: &mut SafetyNode, base: &Base, frame: &str, cmd: Twist, now: f64) {
    node.receive(
        Topic::Odom,
        decode(Topic::Odom, &base.odometry(frame).to_cdr()),
        now,
    );
    node.receive(Topic::Cmd, decode(Topic::Cmd, &cmd.to_cdr()), now);
}

fn a_scan(base: &Base) -> LaserScan {
    let map = room(80, 60, None);
    scan(&mut lidar(), &grid(&map), base, &[])
}

#[test]
fn no_map_no_odometry_no_command_each_stop() {
    let mut node = SafetyNode::new(cfg(false)).unwrap();
    let t = node.tick(0.0);
    assert_eq!(t.stop, Some(StopReason::NoMap));
    assert_eq!(t.twist, Twist::default());
    let mut node = node_with_map(cfg(false), &room(80, 60, None));
    assert_eq!(node.tick(0.0).stop, Some(StopReason::Missing(Topic::Odom)));
    let base = Base::new([1.0, 1.5], 0.0, 0);
    node.receive(
        Topic::Odom,
        decode(Topic::Odom, &base.odometry("map").to_cdr()),
        0.0,
    );
    // no command yet: idle, not a fault
    let t = node.tick(0.01);
    assert_eq!(t.stop, None);
    assert!(t.idle && t.publish && t.twist == Twist::default());
    assert_eq!(node.status(&t, 0.01).level, 0);
    let mut node = node_with_map(cfg(true), &room(80, 60, None));
    feed(&mut node, &base, Twist::planar(0.2, 0.0), 0.0);
    assert_eq!(node.tick(0.01).stop, Some(StopReason::Missing(Topic::Scan)));
    node.receive(
        Topic::Scan,
        decode(Topic::Scan, &a_scan(&base).to_cdr()),
        0.01,
    );
    let t = node.tick(0.02);
    assert_eq!(t.stop, None, "{:?}", t.stop);
    assert!(t.twist.linear[0] > 0.0);
    let status = node.status(&t, 0.02);
    assert_eq!(status.value("state"), Some("filtering"));
    assert!(
        status
            .value("scan_points")
            .unwrap()
            .parse::<usize>()
            .unwrap()
            > 100
    );
}

/// The first tick later than `timeout` after the topic's last message
/// stops, so the stop comes at most one period past the timeout; every
/// tick before filters.
#[test]
fn a_stale_topic_stops_within_one_period_past_its_timeout() {
    for topic in [Topic::Odom, Topic::Scan] {
        let c = cfg(true);
        let timeout = match topic {
            Topic::Odom => c.odom_timeout,
            Topic::Scan => c.scan_timeout,
            _ => c.cmd_timeout,
        };
        let mut node = node_with_map(c, &room(80, 60, None));
        let base = Base::new([1.0, 1.5], 0.0, 0);
        let mut k = 0;
        let last = 0.3;
        let mut stopped_at = None;
        while k < 200 {
            let now = k as f64 * T;
            // every topic fresh until `last`, then `topic` goes quiet
            for t in [Topic::Odom, Topic::Scan, Topic::Cmd] {
                if t != topic || now <= last + 1e-12 {
                    let bytes = match t {
                        Topic::Odom => base.odometry("map").to_cdr(),
                        Topic::Scan => a_scan(&base).to_cdr(),
                        _ => Twist::planar(0.0, 0.0).to_cdr(),
                    };
                    node.receive(t, decode(t, &bytes), now);
                }
            }
            let tick = node.tick(now + 1e-4);
            if let Some(r) = tick.stop {
                assert!(
                    matches!(r, StopReason::Stale { topic: s, .. } if s == topic),
                    "{r:?}"
                );
                assert_eq!(tick.twist, Twist::default());
                stopped_at = Some(now + 1e-4);
                break;
            }
            assert!(
                now + 1e-4 - last <= timeout + 1e-9,
                "{topic:?} filtered at age {}",
                now - last
            );
            k += 1;
        }
        let s = stopped_at.expect("stopped");
        assert!(
            s - last > timeout && s - last <= timeout + T + 1e-3,
            "{topic:?}: stop {} s after",
            s - last
        );
    }
}

/// The planner goes quiet (no goal): the first tick later than
/// `cmd_timeout` after its last command is idle, at level 0, with a zero
/// command; zeros are published for `stop_pub_timeout`, then none; a
/// fault of another input meanwhile is still a stop (level 2, also quiet
/// past the timeout); the next command is filtered at once.
#[test]
fn no_planner_command_is_idle_zeros_for_stop_pub_timeout_then_quiet() {
    let mut c = cfg(false);
    c.stop_pub_timeout = 0.6;
    let (cmd_timeout, quiet_after) = (c.cmd_timeout, c.stop_pub_timeout);
    let mut node = node_with_map(c, &room(80, 60, None));
    let base = Base::new([1.0, 1.5], 0.0, 0);
    let last = 0.3;
    let mut idle_at = None;
    let mut quiet_at = None;
    for k in 0..150 {
        let now = k as f64 * T;
        let odom = base.odometry("map").to_cdr();
        node.receive(Topic::Odom, decode(Topic::Odom, &odom), now);
        if now <= last + 1e-12 {
            let cmd = Twist::planar(0.2, 0.0).to_cdr();
            node.receive(Topic::Cmd, decode(Topic::Cmd, &cmd), now);
        }
        let t = node.tick(now + 1e-4);
        let status = node.status(&t, now);
        assert_eq!(t.stop, None, "{:?}", t.stop);
        if !t.idle {
            assert!(now + 1e-4 - last <= cmd_timeout + 1e-9, "filtered at {now}");
            assert_eq!(status.value("state"), Some("filtering"));
            continue;
        }
        idle_at.get_or_insert(now + 1e-4);
        assert_eq!(t.twist, Twist::default());
        assert_eq!((status.level, status.message.as_str()), (0, "idle"));
        assert_eq!(status.value("state"), Some("idle"));
        if t.publish {
            assert!(quiet_at.is_none(), "published again at {now}");
        } else {
            quiet_at.get_or_insert(now + 1e-4);
        }
        assert_eq!(
            status.value("cmd_published"),
            Some(t.publish.to_string().as_str())
        );
    }
    let idle_at = idle_at.expect("idle");
    assert!(idle_at - last > cmd_timeout && idle_at - last <= cmd_timeout + T + 1e-3);
    let quiet_at = quiet_at.expect("quiet");
    let went_idle = last + cmd_timeout;
    assert!(
        quiet_at - went_idle > quiet_after && quiet_at - went_idle <= quiet_after + T + 1e-3,
        "quiet {} s after going idle",
        quiet_at - went_idle
    );
    // idle with the odometry gone quiet too: a stop, and quiet all the same
    let now = 150.0 * T + 1.0;
    let t = node.tick(now);
    assert!(t.idle && !t.publish);
    assert!(
        matches!(
            t.stop,
            Some(StopReason::Stale {
                topic: Topic::Odom,
                ..
            })
        ),
        "{:?}",
        t.stop
    );
    assert_eq!(node.status(&t, now).level, 2);
    // a command again: filtered at the next tick
    feed(&mut node, &base, Twist::planar(0.2, 0.0), now);
    let t = node.tick(now + 0.01);
    assert_eq!(t.stop, None, "{:?}", t.stop);
    assert!(!t.idle && t.publish && t.twist.linear[0] > 0.0, "{t:?}");
    // a malformed command is a fault, not idle
    node.receive(Topic::Cmd, decode(Topic::Cmd, &[0, 1, 0, 0, 1]), now + 0.02);
    let t = node.tick(now + 0.03);
    assert!(!t.idle && t.publish);
    assert!(
        matches!(
            t.stop,
            Some(StopReason::Malformed {
                topic: Topic::Cmd,
                ..
            })
        ),
        "{:?}",
        t.stop
    );
}

fn bad_payloads(topic: Topic) -> Vec<(&'static str, Vec<u8>)> {
    let good = match topic {
        Topic::Cmd => Twist::planar(0.1, 0.0).to_cdr(),
        Topic::Odom => Base::new([1.0, 1.5], 0.0, 0).odometry("map").to_cdr(),
        Topic::Scan => a_scan(&Base::new([1.0, 1.5], 0.0, 0)).to_cdr(),
        Topic::Map => room(80, 60, None).to_cdr(),
        Topic::Tf | Topic::TfStatic => map_odom().to_cdr(),
        Topic::Clock => lbcbf_node::msgs::Clock::default().to_cdr(),
    };
    let mut big_endian = good.clone();
    big_endian[1] = 0x00;
    let mut nan = good.clone();
    // the last 8 bytes of a Twist, an Odometry's covariance or a scan's
    // last range/a map's cells: make a float NaN where the node reads one
    let at = match topic {
        Topic::Cmd => good.len() - 8,
        Topic::Odom => 4 + 8 + 4 + 4 + 8 + 4, // near the position
        Topic::Scan => 24,
        Topic::Map => good.len() - 1,
        // the rotation's w
        Topic::Tf | Topic::TfStatic => good.len() - 8,
        // no float: the bytes after the stamp (trailing)
        Topic::Clock => good.len(),
    };
    for b in &mut nan[at..(at + 8).min(good.len())] {
        // 0xff..: a NaN; a map cell of 127 is outside -1..=100
        *b = if topic == Topic::Map { 0x7f } else { 0xff };
    }
    let mut long = good.clone();
    long.extend_from_slice(&[0u8; 16]);
    vec![
        ("empty", Vec::new()),
        ("header only", good[..4].to_vec()),
        ("truncated", good[..good.len() / 2].to_vec()),
        ("trailing bytes", long),
        ("big-endian encapsulation", big_endian),
        ("NaN or out of range", nan),
    ]
}

#[test]
fn a_malformed_payload_stops_until_a_valid_message_comes() {
    // (`/clock` only with simulated time: tests/sim_time.rs)
    for topic in Topic::ALL.into_iter().filter(|t| *t != Topic::Clock) {
        for (what, bytes) in bad_payloads(topic) {
            let mut node = node_with_map(cfg(true), &room(80, 60, None));
            let base = Base::new([1.0, 1.5], 0.0, 0);
            let fresh = |node: &mut SafetyNode, now: f64| {
                feed(node, &base, Twist::planar(0.1, 0.0), now);
                node.receive(
                    Topic::Scan,
                    decode(Topic::Scan, &a_scan(&base).to_cdr()),
                    now,
                );
            };
            fresh(&mut node, 0.0);
            assert_eq!(node.tick(0.01).stop, None);
            let msg = decode(topic, &bytes);
            assert!(msg.is_err(), "{topic:?} {what}: decoded");
            node.receive(topic, msg, 0.02);
            fresh(&mut node, 0.02);
            if topic != Topic::Map {
                // the fresh message above cleared it: fault again, then tick
                node.receive(topic, decode(topic, &bytes), 0.025);
            }
            let tick = node.tick(0.03);
            if topic == Topic::Map {
                // latched, and a good map came first: kept, the bad one
                // rejected and said (`a_bad_latched_input_after_a_good_one_is_rejected_and_said`)
                assert_eq!(tick.stop, None, "{what}");
                let status = node.status(&tick, 0.03);
                assert_eq!(status.value("rejected_map"), Some("1"), "{what}");
                continue;
            }
            match &tick.stop {
                Some(StopReason::Malformed { topic: t, .. }) => assert_eq!(*t, topic, "{what}"),
                other => panic!("{topic:?} {what}: {other:?}"),
            }
            assert_eq!(tick.twist, Twist::default());
            let status = node.status(&tick, 0.03);
            assert_eq!(status.level, 2);
            assert!(status.message.contains("malformed"), "{}", status.message);
            // a valid message clears the fault
            let valid = match topic {
                Topic::Cmd => Twist::planar(0.1, 0.0).to_cdr(),
                Topic::Odom => base.odometry("map").to_cdr(),
                Topic::Scan => a_scan(&base).to_cdr(),
                Topic::Map => room(80, 60, None).to_cdr(),
                Topic::Tf | Topic::TfStatic => map_odom().to_cdr(),
                Topic::Clock => lbcbf_node::msgs::Clock::default().to_cdr(),
            };
            node.receive(topic, decode(topic, &valid), 0.04);
            if let Some((g, grid, frame)) = node.take_map_request() {
                let built = lbcbf_node::build_map(&grid, node.clf(), node.config());
                node.install_map(g, frame, built, grid);
            }
            fresh(&mut node, 0.04);
            let tick = node.tick(0.05);
            assert_eq!(tick.stop, None, "{topic:?} {what}: {:?}", tick.stop);
        }
    }
}

#[test]
fn odometry_in_another_frame_stops() {
    let base = Base::new([1.0, 1.5], 0.0, 0);
    let mut no_tf = cfg(false);
    no_tf.tf.enabled = false;
    // a frame that is neither the map's nor the odometry frame, and the
    // odometry frame without TF
    for (c, frame) in [(cfg(false), "wheels"), (no_tf, "odom")] {
        let mut node = node_with_map(c, &room(80, 60, None));
        feed_in(&mut node, &base, frame, Twist::planar(0.1, 0.0), 0.0);
        let t = node.tick(0.01);
        assert!(
            matches!(t.stop, Some(StopReason::FrameMismatch { .. })),
            "{frame}: {:?}",
            t.stop
        );
    }
    let mut c = cfg(false);
    c.check_frames = false;
    let mut node = node_with_map(c, &room(80, 60, None));
    feed_in(&mut node, &base, "wheels", Twist::planar(0.1, 0.0), 0.0);
    assert_eq!(node.tick(0.01).stop, None);
}

#[test]
fn a_start_outside_the_safe_set_stops() {
    let mut node = node_with_map(cfg(false), &room(80, 60, None));
    // inside the wall's inflation
    let base = Base::new([0.1, 1.5], 0.0, 0);
    feed(&mut node, &base, Twist::planar(0.1, 0.0), 0.0);
    let t = node.tick(0.01);
    assert!(
        matches!(t.stop, Some(StopReason::Filter(_))),
        "{:?}",
        t.stop
    );
}

/// A stop at the edge of `C` can leave the coasting base just outside it.
/// Within `barrier.recovery_depth` the restart is filtered, not refused:
/// the base (at rest, facing the wall, the planner asking for rest) is
/// brought back into `C` and the node filters on; with the depth 0 it
/// stops for good, as a start outside `C` does.
#[test]
fn a_restart_just_outside_c_is_brought_back_in() {
    let map = room(80, 60, None);
    let h_at = |node: &SafetyNode, x: f64| {
        let f = node.filter().unwrap();
        f.h_max(&nalgebra::Vector4::new(x, 1.5, 0.0, std::f64::consts::PI))
            .unwrap()
            .h
    };
    // facing the left wall (x = 0): bisect for h = -depth / 2
    let probe = node_with_map(cfg(false), &map);
    let depth = probe.config().barrier.recovery_depth;
    assert!(depth > 0.0);
    let (mut inside, mut out) = (1.0, 0.05);
    assert!(h_at(&probe, inside) > 0.0 && h_at(&probe, out) < -depth);
    for _ in 0..60 {
        let mid = 0.5 * (inside + out);
        if h_at(&probe, mid) > -0.5 * depth {
            inside = mid
        } else {
            out = mid
        }
    }
    let start = out;
    for (depth, recovers) in [(depth, true), (0.0, false)] {
        let mut c = cfg(false);
        c.barrier.recovery_depth = depth;
        let mut node = node_with_map(c, &map);
        let mut base = Base::new([start, 1.5], std::f64::consts::PI, 0);
        let mut back = None;
        for k in 0..250 {
            let now = k as f64 * T;
            feed(&mut node, &base, Twist::planar(0.0, 0.0), now);
            let t = node.tick(now + 1e-4);
            if !recovers {
                assert!(
                    matches!(&t.stop, Some(StopReason::Filter(e)) if e.contains("outside")),
                    "{:?}",
                    t.stop
                );
                continue;
            }
            assert_eq!(t.stop, None, "{:?} at {now}", t.stop);
            base.advance(t.twist, T, 4, &mut |_| {});
            if h_at(&node, base.p.x) >= 0.0 {
                back.get_or_insert(now);
            }
        }
        if recovers {
            let back = back.expect("never back in C");
            assert!(back < 3.0, "back in C after {back} s");
            // moved away from the wall, and at rest again
            assert!(
                base.p.x > start && base.v.abs() < 0.02,
                "{:?} v {}",
                base.p,
                base.v
            );
        }
    }
}

struct Run {
    min_clearance: f64,
    stops: usize,
    final_x: f64,
}

/// The planner drives straight at the wall at top speed for `seconds`; the
/// base follows the node's commands after `delay_periods`. The clearance of
/// the robot disk to the map's cells and the people is checked at 20 points
/// in every period.
fn straight_at_the_wall(scan_on: bool, people: &[Disk], delay_periods: usize, seconds: f64) -> Run {
    let map = room(80, 60, Some((55, 5)));
    let g = grid(&map);
    let mut c = cfg(scan_on);
    c.delay = delay_periods as f64 * T;
    let radius = c.robot.radius;
    let (a_max, w_max, v_max) = (c.robot.a_m, c.robot.omega_m, c.robot.v_max);
    let mut node = node_with_map(c, &map);
    let mut base = Base::new([0.8, 1.5], 0.0, delay_periods);
    let mut lid = lidar();
    let mut min_clearance = f64::INFINITY;
    let mut stops = 0;
    let mut last_v = 0.0;
    let steps = (seconds / T) as usize;
    for k in 0..steps {
        let now = k as f64 * T;
        feed(&mut node, &base, Twist::planar(0.5, 0.05), now);
        if scan_on && k % 5 == 0 {
            let s = scan(&mut lid, &g, &base, people);
            node.receive(Topic::Scan, decode(Topic::Scan, &s.to_cdr()), now);
        }
        let tick = node.tick(now);
        stops += usize::from(tick.stop.is_some());
        let (v, w) = (tick.twist.linear[0], tick.twist.angular[2]);
        assert!(
            v.abs() <= v_max + 1e-12 && w.abs() <= w_max + 1e-12,
            "command ({v}, {w})"
        );
        if tick.stop.is_none() {
            assert!(
                (v - last_v).abs() <= a_max * T + 1e-9,
                "speed step {} in one period",
                v - last_v
            );
        }
        last_v = v;
        let mut probe = |p: &Vector2<f64>| {
            let mut c = g.clearance(p, 1.0, true);
            for d in people {
                c = c.min((p - d.centre).norm() - d.radius);
            }
            min_clearance = min_clearance.min(c - radius);
        };
        base.advance(tick.twist, T, 20, &mut probe);
    }
    eprintln!(
        "scan {scan_on}, delay {delay_periods}: min clearance {min_clearance:.4} m, final x {:.3} m, stops {stops}",
        base.p.x
    );
    Run {
        min_clearance,
        stops,
        final_x: base.p.x,
    }
}

#[test]
fn an_aggressive_planner_never_reaches_the_wall() {
    for delay in [0, 2] {
        let r = straight_at_the_wall(false, &[], delay, 25.0);
        assert!(
            r.min_clearance > 0.0,
            "delay {delay}: clearance {}",
            r.min_clearance
        );
        assert_eq!(r.stops, 0, "delay {delay}");
        // it did drive: up to the far wall (x = 3.95 m less the radius)
        assert!(r.final_x > 1.5, "delay {delay}: x = {}", r.final_x);
    }
}

#[test]
fn a_person_seen_only_by_the_scanner_is_not_hit() {
    let person = [Disk {
        centre: Vector2::new(2.0, 1.55),
        radius: 0.2,
    }];
    let r = straight_at_the_wall(true, &person, 2, 20.0);
    assert!(r.min_clearance > 0.0, "clearance {}", r.min_clearance);
    assert_eq!(r.stops, 0);
    // the same run without scans drives into the person: the check can fail
    let blind = straight_at_the_wall(false, &person, 2, 20.0);
    assert!(
        blind.min_clearance < 0.0,
        "blind clearance {}",
        blind.min_clearance
    );
}

/// Ticks that come early or late by up to 30 % of the period (a loaded
/// machine) with a 40 ms delay: the predictor's buffer never fills, the
/// node never stops, and the robot stays clear.
#[test]
fn jittered_ticks_with_a_delay_never_stop_the_node() {
    let map = room(80, 60, None);
    let g = grid(&map);
    let mut c = cfg(false);
    c.delay = 0.04;
    let radius = c.robot.radius;
    let mut node = node_with_map(c, &map);
    let mut base = Base::new([0.8, 1.5], 0.0, 2);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut uniform = move || -> f64 { rng.random() };
    let mut min_clearance = f64::INFINITY;
    let mut prev = 0.0;
    for k in 0..1000 {
        let now = (k as f64 + 0.6 * (uniform() - 0.5)) * T;
        let now = now.max(prev);
        feed(&mut node, &base, Twist::planar(0.5, 0.0), now);
        let tick = node.tick(now);
        assert_eq!(tick.stop, None, "tick {k} at {now}");
        let dt = if k == 0 { T } else { now - prev };
        prev = now;
        base.advance(tick.twist, dt.max(1e-6), 10, &mut |p| {
            min_clearance = min_clearance.min(g.clearance(p, 1.0, true) - radius)
        });
    }
    assert!(min_clearance > 0.0, "clearance {min_clearance}");
}

#[test]
fn maps_and_scans_larger_than_configured_are_refused_and_said() {
    let mut c = cfg(true);
    c.map.max_cells = 80 * 60;
    c.scan.max_beams = 360;
    let map = room(80, 60, None);
    assert!(lbcbf_node::decode_for(&c, Topic::Map, &map.to_cdr()).is_ok());
    let big = room(81, 60, None);
    let e = lbcbf_node::decode_for(&c, Topic::Map, &big.to_cdr()).unwrap_err();
    assert!(
        e.to_string()
            .contains("4860 exceed the configured maximum 4800"),
        "{e}"
    );
    let base = Base::new([0.8, 1.5], 0.0, 0);
    let s = a_scan(&base);
    assert_eq!(s.ranges.len(), 360);
    assert!(lbcbf_node::decode_for(&c, Topic::Scan, &s.to_cdr()).is_ok());
    c.scan.max_beams = 359;
    let e = lbcbf_node::decode_for(&c, Topic::Scan, &s.to_cdr()).unwrap_err();
    assert!(e.to_string().contains("field `ranges`"), "{e}");
    // a refused map is a stop that names it, as any malformed payload
    let mut node = SafetyNode::new(c.clone()).unwrap();
    node.receive(
        Topic::Map,
        lbcbf_node::decode_for(&c, Topic::Map, &big.to_cdr()),
        0.0,
    );
    let tick = node.tick(T);
    assert!(
        matches!(
            tick.stop,
            Some(StopReason::Malformed {
                topic: Topic::Map,
                ..
            })
        ),
        "{:?}",
        tick.stop
    );
    // and zero values are refused by the configuration
    let mut bad = NodeConfig::default();
    bad.map.max_cells = 0;
    assert!(
        bad.validate()
            .unwrap_err()
            .to_string()
            .contains("map.max_cells")
    );
}

/// The robot's speed towards the person at their first contact (`None`:
/// no contact) when a person walks at `speed` straight at a robot whose
/// planner drives at the person at top speed; the filter told the
/// people's speed `person_speed` (0: not told) and its `fallback`. Scans
/// at 10 Hz.
fn a_walker_head_on(speed: f64, person_speed: f64, fallback: FallbackConfig) -> Option<f64> {
    let map = room(80, 60, None);
    let g = grid(&map);
    let mut c = cfg(true);
    c.scan.person_speed = person_speed;
    c.barrier.fallback = fallback;
    let radius = c.robot.radius;
    let mut node = node_with_map(c, &map);
    let mut base = Base::new([0.8, 1.5], 0.0, 0);
    let mut lid = lidar();
    let walker = |t: f64| Disk {
        centre: Vector2::new((3.6 - speed * t).max(0.3), 1.5),
        radius: 0.2,
    };
    for k in 0..(12.0 / T) as usize {
        let now = k as f64 * T;
        feed(&mut node, &base, Twist::planar(0.5, 0.0), now);
        if k % 5 == 0 {
            let s = scan(&mut lid, &g, &base, &[walker(now)]);
            node.receive(Topic::Scan, decode(Topic::Scan, &s.to_cdr()), now);
        }
        let tick = node.tick(now);
        let mut touched = false;
        base.advance(tick.twist, T, 10, &mut |p| {
            let d = walker(now + T);
            touched |= (p - d.centre).norm() - d.radius - radius <= 0.0;
        });
        if touched {
            return Some(base.v);
        }
    }
    None
}

#[test]
fn told_the_peoples_speed_the_robot_is_at_rest_when_a_walker_reaches_it() {
    // told: the returns that are not the map's are grown by how far the
    // person walks while the robot stops, so it stops first
    let told = a_walker_head_on(0.4, 0.4, FallbackConfig::Ascent);
    assert!(
        told.is_none_or(|v| v <= 0.02),
        "moving at {told:?} m/s towards the walker"
    );
    // and at a brisk walk with the braking fallback
    let brisk = a_walker_head_on(1.4, 1.4, FallbackConfig::Brake);
    assert!(
        brisk.is_none_or(|v| v <= 0.02),
        "moving at {brisk:?} m/s towards the 1.4 m/s walker"
    );
    // untold: the robot still drives at the walker when they meet (the
    // check can fail)
    for (speed, fallback) in [(0.4, FallbackConfig::Ascent), (1.4, FallbackConfig::Brake)] {
        let untold = a_walker_head_on(speed, 0.0, fallback);
        assert!(
            untold.is_some_and(|v| v > 0.02),
            "untold, {speed} m/s: {untold:?} at contact"
        );
    }
}

#[test]
fn told_the_peoples_speed_the_scan_keeps_only_what_the_map_does_not_explain() {
    let map = room(80, 60, None);
    let g = grid(&map);
    let base = Base::new([0.8, 1.5], 0.0, 0);
    let person = [Disk {
        centre: Vector2::new(2.5, 1.5),
        radius: 0.2,
    }];
    let s = scan(&mut lidar(), &g, &base, &person);
    let points = |speed: f64| {
        let mut c = cfg(true);
        c.scan.person_speed = speed;
        let mut node = node_with_map(c, &map);
        feed(&mut node, &base, Twist::planar(0.0, 0.0), 0.0);
        node.receive(Topic::Scan, decode(Topic::Scan, &s.to_cdr()), 0.0);
        let t = node.tick(0.01);
        let status = node.status(&t, 0.01);
        status
            .value("scan_points")
            .unwrap()
            .parse::<usize>()
            .unwrap()
    };
    // the walls all round return most beams; told, only the person's are
    // kept: a few dozen of 360
    let (all, kept) = (points(0.0), points(0.4));
    assert!(all > 200, "{all} returns");
    assert!(0 < kept && kept < 60, "{kept} of {all}");
    let c = NodeConfig {
        scan: lbcbf_node::ScanConfig {
            person_speed: 0.4,
            ..Default::default()
        },
        ..NodeConfig::default()
    };
    // 0.4 m/s x (0.22 m/s / 0.18 m/s^2 + one 20 ms period + a 0.1 s scan)
    assert!((c.walk_margin(0.22, 0.1) - 0.4 * (0.22 / 0.18 + 0.02 + 0.1)).abs() < 1e-12);
    // at rest, the latency's share only
    assert!((c.walk_margin(0.0, 0.1) - 0.4 * 0.12).abs() < 1e-12);
}

/// A map swap keeps the scan: a second map installed between two scans
/// replaces the filter's margin map at the next tick, and that tick's map
/// still holds the last scan's hits (a person only the scanner sees).
#[test]
fn a_map_swap_between_scans_keeps_the_scan_layer() {
    let map = room(80, 60, None);
    let g = grid(&map);
    let base = Base::new([0.8, 1.5], 0.0, 0);
    let person = [Disk {
        centre: Vector2::new(2.0, 1.5),
        radius: 0.2,
    }];
    let mut node = node_with_map(cfg(true), &map);
    feed(&mut node, &base, Twist::planar(0.0, 0.0), 0.0);
    let s = scan(&mut lidar(), &g, &base, &person);
    node.receive(Topic::Scan, decode(Topic::Scan, &s.to_cdr()), 0.0);
    assert!(node.tick(0.01).stop.is_none());
    let scanned = node.filter().unwrap().map().scan_points();
    assert!(scanned > 0);
    // the same map again (a map_server restart): built off the loop and
    // installed, no new scan
    node.receive(Topic::Map, decode(Topic::Map, &map.to_cdr()), 0.02);
    let (generation, cells, frame) = node.take_map_request().unwrap();
    let built = lbcbf_node::build_map(&cells, node.clf(), node.config());
    node.install_map(generation, frame, built, cells);
    feed(&mut node, &base, Twist::planar(0.0, 0.0), 0.03);
    let t = node.tick(0.03);
    assert!(t.stop.is_none(), "{:?}", t.stop);
    let f = node.filter().unwrap();
    assert_eq!(f.map_swaps(), 1, "the robot at rest is in the new C");
    assert_eq!(
        f.map().scan_points(),
        scanned,
        "the swapped-in map holds the scan"
    );
}

/// The latched topics (published once): a bad `/tf_static` or map after a
/// good one keeps the good one and says so in the status; a bad first one
/// stops with its reason.
#[test]
fn a_bad_latched_input_after_a_good_one_is_rejected_and_said() {
    let base = Base::new([1.0, 1.5], 0.0, 0);
    let scanner = TfMessage {
        transforms: vec![TransformStamped::planar(
            "base_footprint",
            "base_scan",
            Time::default(),
            [-0.032, 0.0],
            0.0,
        )],
    };
    let bad = bad_payloads(Topic::TfStatic);
    // a bad first one: stop, with its reason
    let mut node = node_with_map(cfg(false), &room(80, 60, None));
    feed(&mut node, &base, Twist::planar(0.1, 0.0), 0.0);
    node.receive(Topic::TfStatic, decode(Topic::TfStatic, &bad[0].1), 0.0);
    let tick = node.tick(0.01);
    assert!(
        matches!(
            &tick.stop,
            Some(StopReason::Malformed {
                topic: Topic::TfStatic,
                ..
            })
        ),
        "{:?}",
        tick.stop
    );
    // a good one, then every bad one: kept, counted, said
    let mut node = node_with_map(cfg(false), &room(80, 60, None));
    node.receive(
        Topic::TfStatic,
        decode(Topic::TfStatic, &scanner.to_cdr()),
        0.0,
    );
    for (k, (what, bytes)) in bad.iter().enumerate() {
        let now = 0.02 * (k + 1) as f64;
        node.receive(Topic::TfStatic, decode(Topic::TfStatic, bytes), now);
        feed(&mut node, &base, Twist::planar(0.1, 0.0), now);
        let tick = node.tick(now);
        assert_eq!(tick.stop, None, "{what}");
        let status = node.status(&tick, now);
        let count = (k + 1).to_string();
        assert_eq!(status.value("rejected_tf_static"), Some(count.as_str()));
        assert!(
            status
                .value("rejected_tf_static_reason")
                .is_some_and(|r| !r.is_empty())
        );
    }
    // a map the filter cannot take after a good one: the good one stays
    let mut node = node_with_map(cfg(false), &room(80, 60, None));
    let mut walled = room(80, 60, None);
    walled.data.iter_mut().for_each(|v| *v = 100);
    node.receive(Topic::Map, decode(Topic::Map, &walled.to_cdr()), 0.02);
    let (g, grid, frame) = node.take_map_request().unwrap();
    let built = lbcbf_node::build_map(&grid, node.clf(), node.config());
    assert!(built.is_err(), "a map without free space cannot be built");
    node.install_map(g, frame, built, grid);
    feed(&mut node, &base, Twist::planar(0.1, 0.0), 0.03);
    let tick = node.tick(0.03);
    assert_eq!(tick.stop, None);
    assert_eq!(node.status(&tick, 0.03).value("rejected_map"), Some("1"));
}

/// Odometry, scans and `/tf` count from their header's stamp on the
/// node's clock (as Nav2's Collision Monitor's `source_timeout`): a
/// message stamped long ago is stale however late it arrives, one stamped
/// ahead of the clock beyond `stamp_tolerance` is refused, an unset stamp
/// is aged by arrival, and a step of the wall clock (publishers and node
/// moving together) stops nothing.
#[test]
fn inputs_are_aged_by_their_own_stamps() {
    let epoch = 1.7e9;
    let base = Base::new([1.0, 1.5], 0.0, 0);
    let odom = |stamp: f64| {
        let mut o = base.odometry("map");
        o.header.stamp = Time::from_seconds(stamp);
        o.to_cdr()
    };
    let run = |c: &NodeConfig, odom_bytes: &[u8], scan_stamp: Option<f64>| {
        let mut node = node_with_map(c.clone(), &room(80, 60, None));
        node.set_ros_epoch(epoch);
        let now = 5.0;
        node.receive(Topic::Odom, decode(Topic::Odom, odom_bytes), now);
        let cmd = Twist::planar(0.2, 0.0).to_cdr();
        node.receive(Topic::Cmd, decode(Topic::Cmd, &cmd), now);
        if let Some(st) = scan_stamp {
            let mut s = a_scan(&base);
            s.header.stamp = Time::from_seconds(st);
            node.receive(Topic::Scan, decode(Topic::Scan, &s.to_cdr()), now);
        }
        node.tick(now + 0.001)
    };
    let c = cfg(false);
    let now_ros = epoch + 5.0;
    // stamped now, or unset: filtered
    assert_eq!(run(&c, &odom(now_ros - 0.01), None).stop, None);
    assert_eq!(run(&c, &odom(0.0), None).stop, None);
    // stamped 10 s ago, arriving now: stale by its stamp
    match run(&c, &odom(now_ros - 10.0), None).stop {
        Some(StopReason::Stale {
            topic: Topic::Odom,
            age,
            ..
        }) => assert!((age - 10.0).abs() < 0.01, "{age}"),
        other => panic!("{other:?}"),
    }
    // stamped 1 s ahead: refused, said
    match run(&c, &odom(now_ros + 1.0), None).stop {
        Some(StopReason::Malformed {
            topic: Topic::Odom,
            error,
        }) => assert!(error.contains("ahead"), "{error}"),
        other => panic!("{other:?}"),
    }
    // ahead within the tolerance: taken
    assert_eq!(
        run(&c, &odom(now_ros + 0.5 * c.stamp_tolerance), None).stop,
        None
    );
    // a scan stamped a second ago (older than scan_timeout): stale
    let cs = cfg(true);
    let t = run(&cs, &odom(now_ros), Some(now_ros - 1.0));
    assert!(
        matches!(
            t.stop,
            Some(StopReason::Stale {
                topic: Topic::Scan,
                ..
            })
        ),
        "{:?}",
        t.stop
    );
    assert_eq!(run(&cs, &odom(now_ros), Some(now_ros - 0.01)).stop, None);
    // without stamp checks (simulated time): arrival counts
    let mut sim = c.clone();
    sim.check_stamps = false;
    assert_eq!(run(&sim, &odom(now_ros - 10.0), None).stop, None);
    // a wall-clock step of an hour: the node's clock and the stamps move
    // together, so nothing is stale for longer than the step's tick
    let mut node = node_with_map(c.clone(), &room(80, 60, None));
    let mut stops = 0;
    for k in 0..100 {
        let now = k as f64 * T;
        let e = if k < 50 { epoch } else { epoch + 3600.0 };
        node.set_ros_epoch(e);
        node.receive(Topic::Odom, decode(Topic::Odom, &odom(e + now)), now);
        let cmd = Twist::planar(0.1, 0.0).to_cdr();
        node.receive(Topic::Cmd, decode(Topic::Cmd, &cmd), now);
        stops += usize::from(node.tick(now + 0.001).stop.is_some());
    }
    assert_eq!(stops, 0);
}
