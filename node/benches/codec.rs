//! The node's hand-written CDR decoder against the crate `cdr-encoding`
//! (RustDDS's serde codec) on the node's three large inputs: odometry at
//! 50 Hz, a 360-beam scan at 10-20 Hz, a 384 x 384 map (turtlebot3_world's
//! size). Decoding only: both get the same bytes, each builds its own
//! struct. `cargo bench --manifest-path node/Cargo.toml --bench codec`, then
//! `cargo xtask bench-report --dir node/target/criterion`.

#[path = "../tests/common/serde_msgs.rs"]
mod serde_msgs;

use criterion::{Criterion, criterion_group, criterion_main};
use lbcbf_node::msgs::{Header, LaserScan, OccupancyGridMsg, Odometry, RosMessage, Time};
use std::hint::black_box;

fn inputs() -> (Vec<u8>, Vec<u8>, Vec<u8>) {
    let odom = Odometry::planar(
        "odom",
        Time { sec: 1, nanosec: 2 },
        [1.0, 2.0],
        0.3,
        0.2,
        0.1,
    );
    let scan = LaserScan {
        header: Header {
            stamp: Time { sec: 1, nanosec: 2 },
            frame_id: "base_scan".into(),
        },
        angle_min: 0.0,
        angle_max: 6.27,
        angle_increment: 0.0175,
        time_increment: 0.0,
        scan_time: 0.2,
        range_min: 0.12,
        range_max: 3.5,
        ranges: (0..360).map(|i| 1.0 + (i as f32) * 0.01).collect(),
        intensities: vec![100.0; 360],
    };
    let map = OccupancyGridMsg {
        header: Header {
            stamp: Time::default(),
            frame_id: "map".into(),
        },
        map_load_time: Time::default(),
        resolution: 0.05,
        width: 384,
        height: 384,
        origin_position: [-10.0, -10.0, 0.0],
        origin_orientation: [0.0, 0.0, 0.0, 1.0],
        data: (0..384 * 384).map(|i| [-1i8, 0, 100][i % 3]).collect(),
    };
    (odom.to_cdr(), scan.to_cdr(), map.to_cdr())
}

fn codec(c: &mut Criterion) {
    let (odom, scan, map) = inputs();
    let mut g = c.benchmark_group("codec_odometry");
    g.bench_function("node", |b| {
        b.iter(|| Odometry::from_cdr(black_box(&odom)).unwrap())
    });
    g.bench_function("cdr_encoding", |b| {
        b.iter(|| serde_msgs::decode::<serde_msgs::Odometry>(black_box(&odom)).unwrap())
    });
    g.finish();
    let mut g = c.benchmark_group("codec_scan_360");
    g.bench_function("node", |b| {
        b.iter(|| LaserScan::from_cdr(black_box(&scan)).unwrap())
    });
    g.bench_function("cdr_encoding", |b| {
        b.iter(|| serde_msgs::decode::<serde_msgs::LaserScan>(black_box(&scan)).unwrap())
    });
    g.finish();
    let mut g = c.benchmark_group("codec_map_384x384");
    g.bench_function("node", |b| {
        b.iter(|| OccupancyGridMsg::from_cdr(black_box(&map)).unwrap())
    });
    g.bench_function("cdr_encoding", |b| {
        b.iter(|| serde_msgs::decode::<serde_msgs::OccupancyGrid>(black_box(&map)).unwrap())
    });
    g.finish();
}

criterion_group!(benches, codec);
criterion_main!(benches);
