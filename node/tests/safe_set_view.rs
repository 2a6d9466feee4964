//! The safe set and the markers the node publishes for RViz: they decode
//! as they were written, every free cell of the grid keeps the robot disk
//! clear of the map (the containment `C` promises), and the level set
//! drawn is the active CBF's `h_j = 0`, evaluated through the CLF itself.

mod common;

use common::{Base, grid, node_with_map, room};
use lbcbf_lyapunov::Clf;
use lbcbf_node::msgs::{OccupancyGridMsg, RosMessage, Twist};
use lbcbf_node::viz_msgs::{MarkerArray, MarkerKind};
use lbcbf_node::{NodeConfig, Topic, decode};
use nalgebra::Vector4;

const T: f64 = 0.02;

#[test]
fn the_view_shows_c_and_the_active_level_set() {
    let mut cfg = NodeConfig::default();
    cfg.scan.enabled = false;
    let map = room(80, 60, Some((40, 25)));
    let mut node = node_with_map(cfg.clone(), &map);
    assert!(node.view(0.0).is_none(), "no filtered tick: no view");
    let mut base = Base::new([1.0, 1.5], 0.0, 0);
    let cmd = Twist::planar(0.15, 0.2);
    for k in 0..60 {
        let now = k as f64 * T;
        node.receive(
            Topic::Odom,
            decode(Topic::Odom, &base.odometry("map").to_cdr()),
            now,
        );
        node.receive(Topic::Cmd, decode(Topic::Cmd, &cmd.to_cdr()), now);
        let tick = node.tick(now);
        assert!(tick.stop.is_none(), "{tick:?}");
        base.advance(tick.twist, T, 1, &mut |_| {});
    }
    let (g, m) = node.view(100.0).expect("a view after filtered ticks");
    assert_eq!(OccupancyGridMsg::from_cdr(&g.to_cdr()).unwrap(), g);
    assert_eq!(MarkerArray::from_cdr(&m.to_cdr()).unwrap(), m);
    // the grid: 4 m at 0.1 m about the robot, in the map's frame
    assert_eq!(
        (g.width, g.height, g.header.frame_id.as_str()),
        (40, 40, "map")
    );
    assert!((g.resolution - 0.1).abs() < 1e-7);
    let oracle = grid(&map);
    let r = cfg.robot.radius;
    let (mut free, mut blocked) = (0, 0);
    for j in 0..40 {
        for i in 0..40 {
            let c = nalgebra::Vector2::new(
                g.origin_position[0] + (i as f64 + 0.5) * 0.1,
                g.origin_position[1] + (j as f64 + 0.5) * 0.1,
            );
            match g.data[j * 40 + i] {
                0 => {
                    free += 1;
                    let clear = oracle.clearance(&c, r + 0.1, true);
                    assert!(
                        clear > r,
                        "free cell {c:?}: the disk is {clear} m from the map"
                    );
                }
                100 => blocked += 1,
                v => panic!("cell value {v}"),
            }
        }
    }
    assert!(
        free > 100 && blocked > 100,
        "{free} free, {blocked} blocked"
    );
    // the robot's own cell is in C
    let (i, j) = (
        ((base.p.x - g.origin_position[0]) / 0.1) as usize,
        ((base.p.y - g.origin_position[1]) / 0.1) as usize,
    );
    assert_eq!(g.data[j * 40 + i], 0, "the robot's cell");
    // the markers: the level set, the braking point, two commands
    let kinds: Vec<i32> = m.markers.iter().map(|k| k.kind).collect();
    assert_eq!(
        kinds,
        [
            MarkerKind::LineStrip as i32,
            MarkerKind::Sphere as i32,
            MarkerKind::Arrow as i32,
            MarkerKind::Arrow as i32
        ]
    );
    let f = node.filter().unwrap();
    let step = *node.last_step().unwrap();
    let x = step.x;
    assert!(
        (x[0] - base.p.x).abs() < 0.05,
        "the view is the last tick's state"
    );
    let a = step.index;
    let (q, w) = (f.map().q(a), f.map().w(a));
    let level = &m.markers[0];
    assert_eq!(level.points.len(), 49);
    for p in &level.points {
        // the state at the drawn point: the robot's speed and heading there
        let y = Vector4::new(p[0], p[1], x[2], x[3]);
        let v = f.clf().value(&f.clf().embedding().translate(&y, &q));
        assert!((v - w).abs() < 1e-9, "V = {v} on the level set, W = {w}");
    }
    let z = f.clf().lifted_point(&x);
    assert_eq!(m.markers[1].position[..2], [z.x, z.y]);
    // the planner's arrow: one second of its speed
    let pl = &m.markers[2].points;
    let len = ((pl[1][0] - pl[0][0]).powi(2) + (pl[1][1] - pl[0][1]).powi(2)).sqrt();
    assert!((len - 0.15).abs() < 1e-9, "{len}");
}
