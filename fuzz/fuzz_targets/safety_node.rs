//! The node's logic as a state machine on hostile event sequences: a room
//! map installed, then odometry, commands, scans and raw payloads on any
//! topic at fuzzed times, ticks in between, maps rebuilt when asked for.
//! No panic; every tick's command is finite and within the robot's
//! limits, and zero when the node stops; the status and the view are
//! made on every tick.
#![no_main]

use lbcbf_node::msgs::{OccupancyGridMsg, Odometry, RosMessage, Time, Twist};
use lbcbf_node::{NodeConfig, SafetyNode, Topic, decode};
use libfuzzer_sys::fuzz_target;

/// A 3 m x 2 m room at 0.05 m with one-cell walls.
fn room() -> OccupancyGridMsg {
    let (w, h) = (60u32, 40u32);
    let data = (0..w * h)
        .map(|k| {
            let (i, j) = (k % w, k / w);
            if i == 0 || j == 0 || i == w - 1 || j == h - 1 {
                100
            } else {
                0
            }
        })
        .collect();
    OccupancyGridMsg {
        header: lbcbf_node::msgs::Header {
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

/// The next `f64` in `[-1, 1]` (two bytes), or `None` at the end.
fn unit(data: &mut &[u8]) -> Option<f64> {
    let (&a, rest) = data.split_first()?;
    let (&b, rest) = rest.split_first()?;
    *data = rest;
    Some(f64::from(u16::from_le_bytes([a, b])) / 32767.5 - 1.0)
}

fn install_requested(node: &mut SafetyNode) {
    if let Some((generation, grid, frame)) = node.take_map_request() {
        let built = lbcbf_node::build_map(&grid, node.clf(), node.config());
        node.install_map(generation, frame, built, grid);
    }
}

fuzz_target!(|data: &[u8]| {
    let mut cfg = NodeConfig::default();
    cfg.check_stamps = false;
    let (v_max, omega_max) = (cfg.robot.v_max, cfg.robot.omega_m);
    let Ok(mut node) = SafetyNode::new(cfg) else {
        return;
    };
    node.receive(Topic::Map, decode(Topic::Map, &room().to_cdr()), 0.0);
    install_requested(&mut node);
    let mut data = data;
    let mut now = 0.0;
    while let Some((&kind, rest)) = data.split_first() {
        data = rest;
        match kind % 6 {
            0 => {
                // odometry in the room (or just outside it), any speed
                let (Some(x), Some(y), Some(th), Some(v)) = (
                    unit(&mut data),
                    unit(&mut data),
                    unit(&mut data),
                    unit(&mut data),
                ) else {
                    break;
                };
                let odom = Odometry::planar(
                    "map",
                    Time::default(),
                    [1.5 + 1.6 * x, 1.0 + 1.1 * y],
                    std::f64::consts::PI * th,
                    0.3 * v,
                    0.0,
                );
                node.receive(Topic::Odom, decode(Topic::Odom, &odom.to_cdr()), now);
            }
            1 => {
                let (Some(v), Some(w)) = (unit(&mut data), unit(&mut data)) else {
                    break;
                };
                let cmd = Twist::planar(0.5 * v, 3.0 * w);
                node.receive(Topic::Cmd, decode(Topic::Cmd, &cmd.to_cdr()), now);
            }
            2 => {
                // raw bytes on any topic
                let Some((&n, rest)) = data.split_first() else {
                    break;
                };
                let Some((&t, rest)) = rest.split_first() else {
                    break;
                };
                let len = usize::from(n).min(rest.len());
                let (payload, rest) = rest.split_at(len);
                data = rest;
                let topic = Topic::ALL[usize::from(t) % Topic::ALL.len()];
                node.receive(topic, decode(topic, payload), now);
            }
            3 => install_requested(&mut node),
            _ => {
                // time passes (up to 0.5 s), and the node ticks
                let Some(dt) = unit(&mut data) else {
                    break;
                };
                now += 0.25 * (dt + 1.0);
                let tick = node.tick(now);
                let (v, w) = (tick.twist.linear[0], tick.twist.angular[2]);
                assert!(v.is_finite() && w.is_finite(), "{tick:?}");
                assert!(
                    v.abs() <= v_max + 1e-9 && w.abs() <= omega_max + 1e-9,
                    "{tick:?}"
                );
                if tick.stop.is_some() {
                    assert_eq!((v, w), (0.0, 0.0), "a stop commands zero: {tick:?}");
                }
                let _ = node.status(&tick, now);
                let _ = node.view(now);
            }
        }
    }
});
