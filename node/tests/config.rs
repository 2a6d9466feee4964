//! The configuration file: the shipped example parses, every field is
//! optional, and bad values are typed errors naming the field (or the
//! file and the line).

use std::path::Path;

use lbcbf_node::{NodeConfig, NodeError};

#[test]
fn the_shipped_example_parses_and_differs_from_the_defaults_where_it_says() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/turtlebot3.yaml");
    let c = NodeConfig::load(&p).unwrap();
    assert_eq!(c.delay, 0.02);
    assert_eq!(c.robot.radius, 0.12);
    assert_eq!(c.scan.offset, [-0.032, 0.0, 0.0]);
    assert_eq!(c.zenoh.connect, vec!["tcp/127.0.0.1:7447".to_string()]);
    let d = NodeConfig::default();
    assert_eq!(c.topics, d.topics);
    assert_eq!(c.barrier, d.barrier);
}

fn load(text: &str) -> Result<NodeConfig, NodeError> {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("node.yaml");
    std::fs::write(&p, text).unwrap();
    NodeConfig::load(&p)
}

#[test]
fn an_empty_file_is_the_defaults_and_a_relative_map_is_beside_it() {
    assert_eq!(load("{}").unwrap(), NodeConfig::default());
    let c = load("map: {file: maps/room.yaml}").unwrap();
    let f = c.map.file.unwrap();
    assert!(f.is_absolute() && f.ends_with("maps/room.yaml"), "{f:?}");
    // TLS files too; mutual TLS and the name check on by default
    let c = load(
        "zenoh: {listen: [tls/127.0.0.1:7448], plain_tcp: off, allowed_peers: [base-bridge],\n  \
         tls: {root_ca: pki/ca.pem, certificate: pki/node.crt, private_key: pki/node.key}}",
    )
    .unwrap();
    let t = c.zenoh.tls.unwrap();
    assert!(t.root_ca.is_absolute() && t.private_key.ends_with("pki/node.key"));
    assert!(t.mtls && t.verify_name);
    assert_eq!(c.zenoh.plain_tcp, lbcbf_node::PlainTcp::Off);
    assert!(c.zenoh.access_control);
    // a plain endpoint off loopback is refused unless asked for
    let e = load("zenoh: {connect: [tcp/10.0.0.2:7447]}").unwrap_err();
    assert!(e.to_string().contains("zenoh.connect"), "{e}");
    load("zenoh: {connect: [tcp/10.0.0.2:7447], plain_tcp: any}").unwrap();
}

#[test]
fn the_fallback_is_the_filters() {
    use lbcbf_filter::Fallback;
    assert_eq!(
        load("").unwrap().filter_settings().fallback,
        Fallback::Ascent
    );
    let c = load("barrier: {fallback: brake}").unwrap();
    assert_eq!(c.filter_settings().fallback, Fallback::Brake);
    assert_eq!(
        load("barrier: {fallback: ascent}")
            .unwrap()
            .filter_settings()
            .fallback,
        Fallback::Ascent
    );
}

#[test]
fn bad_values_are_typed_errors() {
    for (text, field) in [
        ("rate_hz: 0", "rate_hz"),
        ("rate_hz: .nan", "rate_hz"),
        ("tick_priority: 0", "tick_priority"),
        ("tick_priority: 100", "tick_priority"),
        ("delay: -1", "delay"),
        ("lag: .inf", "lag"),
        ("odom_timeout: 0", "odom_timeout"),
        ("robot: {radius: -0.1}", "robot.radius"),
        ("robot: {a_m: .inf}", "robot.a_m"),
        // the documented aliases name the field by its one name
        ("robot: {a_max: .inf}", "robot.a_m"),
        ("barrier: {epsilon: 0}", "barrier.epsilon"),
        // checked by the crates, named by the file's field
        ("robot: {omega_m: 0}", "robot.omega_m"),
        ("barrier: {b: -1}", "barrier.b"),
        ("barrier: {level: -1}", "barrier.b"),
        ("barrier: {b: 0.1, epsilon: 0.2}", "barrier.epsilon"),
        ("barrier: {gamma: .nan}", "barrier.gamma"),
        ("barrier: {mu_v: 0}", "barrier.mu_v"),
        ("barrier: {mu_theta: -1}", "barrier.mu_theta"),
        ("barrier: {delta_t: -0.01}", "barrier.delta_t"),
        ("barrier: {slew: -1}", "barrier.slew"),
        (
            "barrier: {model_error: [0, 0, -1, 0]}",
            "barrier.model_error",
        ),
        ("barrier: {spacing_cells: 0}", "barrier.spacing_cells"),
        ("map: {free_thresh: 70}", "map.free_thresh/occupied_thresh"),
        ("topics: {odom: 'a/*'}", "topics"),
        ("scan: {offset: [0, .nan, 0]}", "scan.offset"),
        ("tf: {timeout: 0}", "tf.timeout"),
        ("tf: {jump: -1}", "tf.jump"),
        ("tf: {odom_frame: ''}", "tf.odom_frame"),
        ("tf: {base_frame: /}", "tf.base_frame"),
        ("topics: {tf_static: ''}", "topics"),
    ] {
        match load(text) {
            Err(e @ NodeError::InvalidConfig { field: f, .. }) => {
                assert_eq!(f, field, "{text}");
                assert!(e.to_string().contains(field), "{e}");
            }
            other => panic!("{text}: {other:?}"),
        }
    }
    for text in [
        "rate: 50",
        "robot: {radius: big}",
        "barrier: {fallback: stop}",
        "[1, 2",
        "tf: {frame: x}",
        "topics: {stamped: 1}",
        // times are in seconds: the millisecond keys are unknown
        "delay_ms: 20",
    ] {
        match load(text) {
            Err(NodeError::ConfigFile { path, message }) => {
                assert!(path.ends_with("node.yaml") && !message.is_empty(), "{text}")
            }
            other => panic!("{text}: {other:?}"),
        }
    }
    assert!(matches!(
        NodeConfig::load(Path::new("/nonexistent/node.yaml")),
        Err(NodeError::ConfigFile { .. })
    ));
}

#[test]
fn keys_follow_the_bridge_mapping() {
    let mut c = NodeConfig::default();
    assert_eq!(c.key("/cmd_vel"), "cmd_vel");
    c.key_prefix = "/robot1/".into();
    assert_eq!(c.key("cmd_vel"), "robot1/cmd_vel");
}
