//! Map builds: one worker, newest wins, every finished build installed when
//! it is newer than the installed map; a flood of large valid maps keeps
//! the thread count at one worker and the memory at one build in flight.

mod common;

use std::sync::mpsc;
use std::time::{Duration, Instant};

use common::{Base, node_with_map, room};
use lbcbf_map::{Cell, OccupancyGrid};
use lbcbf_node::msgs::{RosMessage, Twist};
use lbcbf_node::{MapBuilder, NodeConfig, Topic, decode};

/// A line of `/proc/self/status` in kB (or a count), Linux only.
fn proc_status(field: &str) -> Option<u64> {
    let text = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = text.lines().find(|l| l.starts_with(field))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// A 2000 x 2000 free room with walls (4 M cells, 100 m x 100 m at 5 cm).
fn big_room() -> OccupancyGrid {
    let n = 2000;
    let mut cells = vec![Cell::Free; n * n];
    for k in 0..n {
        cells[k] = Cell::Occupied;
        cells[(n - 1) * n + k] = Cell::Occupied;
        cells[k * n] = Cell::Occupied;
        cells[k * n + n - 1] = Cell::Occupied;
    }
    OccupancyGrid::new(n, n, 0.05, [0.0, 0.0], cells).unwrap()
}

#[test]
fn a_flood_of_large_maps_builds_on_one_worker_newest_first() {
    let cfg = NodeConfig::default();
    let node = lbcbf_node::SafetyNode::new(cfg.clone()).unwrap();
    let clf = node.clf().clone();
    let (done, built) = mpsc::channel::<(u64, bool)>();
    let threads_before = proc_status("Threads:");
    let builder = MapBuilder::spawn(move |(generation, grid): (u64, OccupancyGrid)| {
        let ok = lbcbf_node::build_map(&grid, &clf, &cfg).is_ok();
        let _ = done.send((generation, ok));
    })
    .unwrap();
    let grid = big_room();
    let rss_before = proc_status("VmRSS:");
    let mut peak_threads = 0;
    let mut peak_rss = 0;
    let start = Instant::now();
    let mut generation = 0;
    // a map every 20 ms for 10 s (500 maps)
    while start.elapsed() < Duration::from_secs(10) {
        generation += 1;
        builder.submit((generation, grid.clone()));
        peak_threads = peak_threads.max(proc_status("Threads:").unwrap_or(0));
        peak_rss = peak_rss.max(proc_status("VmRSS:").unwrap_or(0));
        std::thread::sleep(Duration::from_millis(20));
    }
    let last = generation;
    let replaced = builder.replaced();
    // the last request is built: wait for it
    let mut seen = Vec::new();
    while seen.last().is_none_or(|&(g, _)| g != last) {
        seen.push(built.recv_timeout(Duration::from_secs(120)).unwrap());
    }
    builder.join();
    eprintln!(
        "{last} maps, {} built, {replaced} replaced; threads {threads_before:?} -> peak {peak_threads}; RSS {rss_before:?} kB -> peak {peak_rss} kB",
        seen.len()
    );
    assert!(seen.iter().all(|&(_, ok)| ok));
    // builds come newest first and in order
    assert!(seen.windows(2).all(|w| w[0].0 < w[1].0));
    assert!(
        seen.len() < last as usize / 2,
        "most maps were replaced, not built"
    );
    assert_eq!(replaced + seen.len() as u64, last);
    if let Some(before) = threads_before {
        // the test harness may run other tests' threads beside this one
        assert!(peak_threads <= before + 1 + 8, "{peak_threads} threads");
    }
    if let Some(before) = rss_before {
        // one build in flight (about 300 MB for 4 M cells) and one grid
        // waiting (4 MB), never one per map
        assert!(
            peak_rss <= before + 1_000_000,
            "RSS {before} -> {peak_rss} kB"
        );
    }
}

#[test]
fn a_build_older_than_the_newest_request_is_installed_if_newer_than_the_installed() {
    let map = room(80, 60, None);
    let mut cfg = NodeConfig::default();
    cfg.scan.enabled = false;
    let mut node = node_with_map(cfg, &map);
    let base = Base::new([0.8, 1.5], 0.0, 0);
    let feed = |node: &mut lbcbf_node::SafetyNode, now: f64| {
        node.receive(
            Topic::Odom,
            decode(Topic::Odom, &base.odometry("map").to_cdr()),
            now,
        );
        node.receive(
            Topic::Cmd,
            decode(Topic::Cmd, &Twist::planar(0.0, 0.0).to_cdr()),
            now,
        );
    };
    feed(&mut node, 0.0);
    assert!(node.tick(0.01).stop.is_none());
    // two maps arrive before either build finishes
    node.receive(Topic::Map, decode(Topic::Map, &map.to_cdr()), 0.02);
    let (g1, cells1, frame1) = node.take_map_request().unwrap();
    node.receive(Topic::Map, decode(Topic::Map, &map.to_cdr()), 0.03);
    let (g2, cells2, frame2) = node.take_map_request().unwrap();
    assert!(g2 > g1);
    // the older build finishes first: installed (offered to the filter)
    let built = lbcbf_node::build_map(&cells1, node.clf(), node.config());
    node.install_map(g1, frame1, built, cells1);
    feed(&mut node, 0.04);
    assert!(node.tick(0.04).stop.is_none());
    assert_eq!(node.filter().unwrap().map_swaps(), 1);
    // then the newer one
    let built = lbcbf_node::build_map(&cells2, node.clf(), node.config());
    node.install_map(g2, frame2.clone(), built, cells2.clone());
    feed(&mut node, 0.05);
    assert!(node.tick(0.05).stop.is_none());
    assert_eq!(node.filter().unwrap().map_swaps(), 2);
    // a build no newer than the installed one is dropped
    let built = lbcbf_node::build_map(&cells2, node.clf(), node.config());
    node.install_map(g1, frame2, built, cells2);
    feed(&mut node, 0.06);
    assert!(node.tick(0.06).stop.is_none());
    assert_eq!(node.filter().unwrap().map_swaps(), 2);
}
