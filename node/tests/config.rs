//! The configuration file: the shipped example parses, every field is
//! optional, and bad values are typed errors naming the field (or the
//! file and the line).

use std::path::Path;

use lbcbf_node::{NodeConfig, NodeError};

#[test]
fn the_shipped_example_parses_and_differs_from_the_defaults_where_it_says() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let c = NodeConfig::load(&root.join("config/turtlebot3.yaml")).unwrap();
    assert_eq!(c.robot.radius, 0.12);
    assert_eq!(c.scan.offset, [-0.032, 0.0, 0.0]);
    assert_eq!(c.zenoh.connect, vec!["tcp/127.0.0.1:7447".to_string()]);
    // the command in after Nav2's velocity_smoother (docs/ros2.md, step 3)
    assert_eq!(c.topics.cmd_in, "cmd_vel_smoothed");
    let d = NodeConfig::default();
    assert_eq!(c.topics.cmd_out, d.topics.cmd_out);
    // the told timing and model error: identification's on the MuJoCo
    // Burger (sim/mujoco/identified.json), the bound rounded up
    let text = std::fs::read_to_string(root.join("../sim/mujoco/identified.json")).unwrap();
    let id: serde_json::Value = serde_json::from_str(&text).unwrap();
    let rover = &id["rover"];
    assert_eq!(c.delay, rover["told"]["delay"].as_f64().unwrap());
    assert_eq!(c.lag, rover["told"]["lag"].as_f64().unwrap());
    assert_eq!(c.barrier.slew, rover["slew"].as_f64().unwrap());
    for (k, b) in rover["residual"]["bound"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
    {
        let b = b.as_f64().unwrap();
        let told = c.barrier.model_error[k];
        assert!(
            b <= told && told <= b + 1e-4,
            "model_error[{k}] {told} for {b}"
        );
    }
}

/// Every file in `node/config` and every YAML block of `docs/ros2.md`
/// loads (the docs' blocks name files beside them: a missing file is the
/// only error allowed, and it must name the file).
#[test]
fn every_shipped_file_and_every_yaml_block_of_the_docs_loads() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = 0;
    for entry in std::fs::read_dir(root.join("config")).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "yaml") {
            NodeConfig::load(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            files += 1;
        }
    }
    assert!(files >= 1);
    let doc = std::fs::read_to_string(root.join("../docs/ros2.md")).unwrap();
    let mut blocks = 0;
    let mut rest = doc.as_str();
    while let Some(start) = rest.find("```yaml\n") {
        let body = &rest[start + 8..];
        let end = body.find("```").unwrap();
        blocks += 1;
        match load(&body[..end]) {
            Ok(_) => {}
            // the production block's certificates are the user's files
            Err(NodeError::ConfigFile { message, .. })
            | Err(NodeError::InvalidConfig { value: message, .. })
                if message.contains(".pem")
                    || message.contains(".crt")
                    || message.contains(".key") => {}
            Err(e) => panic!("docs/ros2.md YAML block {blocks}: {e}\n{}", &body[..end]),
        }
        rest = &body[end + 3..];
    }
    assert!(blocks >= 1, "no YAML block found in docs/ros2.md");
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
        ("topics: {diagnostics: '*'}", "topics"),
        (
            "barrier: {recovery_depth: -0.001}",
            "barrier.recovery_depth",
        ),
        ("stop_pub_timeout: -1", "stop_pub_timeout"),
        ("diagnostics_period: 0", "diagnostics_period"),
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

#[test]
fn scouting_is_off_unless_configured() {
    let scouting = |c: &NodeConfig| {
        let z = lbcbf_node::zenoh_config(c).unwrap();
        (
            z.get_json("scouting/multicast/enabled").unwrap(),
            z.get_json("scouting/gossip/enabled").unwrap(),
        )
    };
    // Zenoh's own default leaves gossip to the mode (on for a peer); the
    // node's turns both off
    let d = zenoh::Config::default();
    assert_ne!(d.get_json("scouting/gossip/enabled").unwrap(), "false");
    assert_eq!(
        scouting(&NodeConfig::default()),
        ("false".to_string(), "false".to_string())
    );
    let c = load("zenoh:\n  gossip_scouting: true\n  multicast_scouting: true\n").unwrap();
    assert_eq!(scouting(&c), ("true".to_string(), "true".to_string()));
}
