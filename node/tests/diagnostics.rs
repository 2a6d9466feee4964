//! `/diagnostics`: one `DiagnosticArray` per window that sums up its
//! ticks: the worst level (a stop is ERROR even when the window ends
//! filtering), the window's counts, the told timing and the inputs' ages.

mod common;

use common::{Base, node_with_map, room};
use lbcbf_node::msgs::{DiagnosticArray, RosMessage, Twist};
use lbcbf_node::{Diagnostics, NodeConfig, SafetyNode, Topic, decode};

const T: f64 = 0.02;

fn cfg() -> NodeConfig {
    let mut c = NodeConfig::default();
    c.scan.enabled = false;
    c.tf.enabled = false;
    c.delay = 0.034;
    c.lag = 0.012;
    c
}

/// Runs ticks from `t0` for `seconds`, the odometry sent while `odom(t)`;
/// returns the window's array (decoded from its bytes) and the end time.
fn window(
    node: &mut SafetyNode,
    diag: &mut Diagnostics,
    base: &Base,
    t0: f64,
    seconds: f64,
    odom: impl Fn(f64) -> bool,
) -> (DiagnosticArray, f64) {
    let n = (seconds / T).round() as usize;
    let mut now = t0;
    let mut status = None;
    for k in 0..n {
        now = t0 + k as f64 * T;
        if odom(now) {
            let o = base.odometry("map").to_cdr();
            node.receive(Topic::Odom, decode(Topic::Odom, &o), now);
        }
        let c = Twist::planar(0.2, 0.0).to_cdr();
        node.receive(Topic::Cmd, decode(Topic::Cmd, &c), now);
        let tick = node.tick(now + 1e-4);
        diag.record(&tick, now + 1e-4);
        status = Some(node.status(&tick, now));
    }
    assert!(diag.due(now + 1e-4, seconds - T));
    let array = diag.take(node, &status.unwrap(), now + 1e-4, 1.7e9 + now);
    let bytes = array.to_cdr();
    (DiagnosticArray::from_cdr(&bytes).unwrap(), now + T)
}

fn value<'a>(a: &'a DiagnosticArray, key: &str) -> &'a str {
    a.status[0]
        .value(key)
        .unwrap_or_else(|| panic!("no `{key}` in {:?}", a.status[0].values))
}

#[test]
fn a_window_sums_up_its_ticks_with_the_worst_level() {
    let mut node = node_with_map(cfg(), &room(80, 60, None));
    let mut diag = Diagnostics::new();
    let base = Base::new([1.0, 1.5], 0.0, 0);
    // filtering throughout: OK, the told timing, the inputs' ages
    let (a, t) = window(&mut node, &mut diag, &base, 0.0, 1.0, |_| true);
    assert_eq!(a.status.len(), 1);
    let s = &a.status[0];
    assert_eq!(s.level, 0, "{}", s.message);
    assert_eq!(s.name, "lbcbf_safety_filter: safety filter");
    assert!((a.header.stamp.seconds() - 1.7e9).abs() < 2.0);
    assert_eq!(value(&a, "ticks"), "50");
    assert_eq!(value(&a, "stops"), "0");
    assert_eq!(value(&a, "told_delay_s"), "0.034");
    assert_eq!(value(&a, "told_lag_s"), "0.012");
    assert_eq!(value(&a, "told_rate_hz"), "50");
    assert_eq!(value(&a, "state"), "filtering");
    let age: f64 = value(&a, "age_ms_odom").parse().unwrap();
    assert!((0.0..1.0).contains(&age), "{age}");
    let h: f64 = value(&a, "min_h").parse().unwrap();
    assert!(h >= 0.0);
    // no scan subscribed, so no scan age
    assert!(a.status[0].value("age_ms_scan").is_none());
    // the odometry quiet for a while mid-window, then back: ERROR, and the
    // message says how many stops while the latest tick filters again
    let quiet = (t + 0.3, t + 0.7);
    let (a, t) = window(&mut node, &mut diag, &base, t, 1.0, |now| {
        now < quiet.0 || now > quiet.1
    });
    let s = &a.status[0];
    assert_eq!(s.level, 2, "{}", s.message);
    assert!(s.message.contains("stops in the last"), "{}", s.message);
    let stops: u64 = value(&a, "stops").parse().unwrap();
    assert!((5..=25).contains(&stops), "{stops}");
    assert_eq!(value(&a, "state"), "filtering");
    // the odometry gone: ERROR with the stop's reason, its age growing
    let (a, _) = window(&mut node, &mut diag, &base, t, 1.0, |_| false);
    let s = &a.status[0];
    assert_eq!(s.level, 2);
    assert!(
        s.message.starts_with("stop:") && s.message.contains("odom"),
        "{}",
        s.message
    );
    let age: f64 = value(&a, "age_ms_odom").parse().unwrap();
    assert!(age > 900.0, "{age}");
    // idle and stopped at once (no command, no odometry): counted as both
    let mut idle = node_with_map(cfg(), &room(80, 60, None));
    let mut diag = Diagnostics::new();
    let mut last = None;
    for k in 0..50 {
        let now = k as f64 * T;
        let tick = idle.tick(now);
        assert!(tick.idle && tick.stop.is_some());
        diag.record(&tick, now);
        last = Some(idle.status(&tick, now));
    }
    let a = diag.take(&idle, &last.unwrap(), 1.0, 1.7e9);
    assert_eq!(a.status[0].level, 2);
    assert_eq!(value(&a, "idle_ticks"), "50");
    assert_eq!(value(&a, "stops"), "50");
    assert_eq!(value(&a, "modified_fraction"), "0.000");
}
