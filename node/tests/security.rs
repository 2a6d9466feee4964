//! Only its robot can command the node: mutual TLS on loopback with
//! certificates generated here (a CA, the node's, the robot's bridge, a
//! second peer the CA signed, a peer of another CA), and Zenoh's access
//! control on the node's session. Bounded: about 15 s.

mod common;

use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use common::{Base, free_port, room, start};
use lbcbf_node::msgs::{DiagnosticStatus, RosMessage, Twist};
use lbcbf_node::{NodeConfig, NodeError, PlainTcp, TlsConfig, zenoh_config};
use rcgen::{BasicConstraints, CertificateParams, DnType, IsCa, Issuer, KeyPair};
use zenoh::Wait;

/// A certificate authority that signs certificates into `dir`.
struct Ca {
    issuer: Issuer<'static, KeyPair>,
    pem: PathBuf,
}

impl Ca {
    fn new(dir: &Path, name: &str) -> Self {
        let key = KeyPair::generate().unwrap();
        let mut params = CertificateParams::new(Vec::<String>::new()).unwrap();
        params.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
        params.distinguished_name.push(DnType::CommonName, name);
        let cert = params.self_signed(&key).unwrap();
        let pem = dir.join(format!("{name}.pem"));
        std::fs::write(&pem, cert.pem()).unwrap();
        Self {
            issuer: Issuer::new(params, key),
            pem,
        }
    }

    /// A certificate for `common_name`, valid for `localhost` and
    /// `127.0.0.1`, with its key: the TLS settings of its holder.
    fn tls(&self, dir: &Path, common_name: &str) -> TlsConfig {
        let key = KeyPair::generate().unwrap();
        let mut params =
            CertificateParams::new(vec!["localhost".to_string(), "127.0.0.1".to_string()]).unwrap();
        params
            .distinguished_name
            .push(DnType::CommonName, common_name);
        let cert = params.signed_by(&key, &self.issuer).unwrap();
        let (c, k) = (
            dir.join(format!("{common_name}.crt")),
            dir.join(format!("{common_name}.key")),
        );
        std::fs::write(&c, cert.pem()).unwrap();
        std::fs::write(&k, key.serialize_pem()).unwrap();
        TlsConfig {
            root_ca: self.pem.clone(),
            certificate: c,
            private_key: k,
            mtls: true,
            verify_name: true,
        }
    }
}

/// A peer session connecting to `endpoint` with `tls` (its own
/// certificate, or, with `no_cert`, only the CA to check the node's).
fn peer(endpoint: &str, tls: TlsConfig, no_cert: bool) -> zenoh::Session {
    let mut cfg = NodeConfig::default();
    cfg.zenoh.connect = vec![endpoint.to_string()];
    cfg.zenoh.access_control = false;
    if !no_cert {
        cfg.zenoh.tls = Some(tls.clone());
    }
    let mut z = zenoh_config(&cfg).unwrap();
    if no_cert {
        let ca = format!("{:?}", tls.root_ca.display().to_string());
        z.insert_json5("transport/link/tls/root_ca_certificate", &ca)
            .unwrap();
    }
    z.insert_json5("connect/timeout_ms", "2000").unwrap();
    z.insert_json5("connect/exit_on_failure", "false").unwrap();
    zenoh::open(z).wait().unwrap()
}

/// Whether `session` has a peer after at most `wait`.
fn connected(session: &zenoh::Session, wait: Duration) -> bool {
    let until = Instant::now() + wait;
    loop {
        if session.info().peers_zid().wait().next().is_some() {
            return true;
        }
        if Instant::now() > until {
            return false;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// What a peer that drives the node for `seconds` sees: the commands with
/// a forward speed and the statuses it received.
fn drive(cfg: &NodeConfig, session: &zenoh::Session, seconds: f64) -> (usize, usize) {
    let w = common::watch(session, cfg);
    let put = |topic: &str, bytes: Vec<u8>| session.put(cfg.key(topic), bytes).wait().unwrap();
    let base = Base::new([0.8, 1.5], 0.0, 0);
    let map = room(80, 60, None).to_cdr();
    let t0 = Instant::now();
    let mut k = 0;
    while t0.elapsed().as_secs_f64() < seconds {
        if k % 25 == 0 {
            put(&cfg.topics.map, map.clone());
        }
        put(&cfg.topics.odom, base.odometry("map").to_cdr());
        put(&cfg.topics.cmd_in, Twist::planar(0.2, 0.0).to_cdr());
        std::thread::sleep(Duration::from_millis(20));
        k += 1;
    }
    let moving = w.cmds.try_iter().filter(|t| t.linear[0] > 0.0).count();
    (moving, w.statuses.try_iter().count())
}

/// A node listening on `tls/127.0.0.1:<free port>` only, with the
/// certificate `ca` signs for `lbcbf-node`: its port, endpoint and
/// configuration.
fn tls_node(ca: &Ca, dir: &Path) -> (u16, String, NodeConfig) {
    let port = free_port();
    let endpoint = format!("tls/127.0.0.1:{port}");
    let mut cfg = NodeConfig::default();
    cfg.zenoh.listen = vec![endpoint.clone()];
    cfg.zenoh.plain_tcp = PlainTcp::Off;
    cfg.zenoh.tls = Some(ca.tls(dir, "lbcbf-node"));
    (port, endpoint, cfg)
}

#[test]
fn only_the_robots_certificate_commands_the_node() {
    let dir = tempfile::tempdir().unwrap();
    let ca = Ca::new(dir.path(), "robot-ca");
    let other_ca = Ca::new(dir.path(), "other-ca");
    let (port, endpoint, mut cfg) = tls_node(&ca, dir.path());
    cfg.zenoh.allowed_peers = vec!["base-bridge".to_string()];
    cfg.scan.enabled = false;
    cfg.tf.enabled = false;
    cfg.key_prefix = format!("lbcbf_tls_{port}");
    cfg.validate().unwrap();
    let (stop, node) = start(&cfg);

    // no client certificate, or one of another CA: no connection at all
    let bare = peer(&endpoint, ca.tls(dir.path(), "anyone"), true);
    let foreign = peer(&endpoint, other_ca.tls(dir.path(), "base-bridge"), false);
    // the CA signed it, but the node allows only `base-bridge`
    let viewer = peer(&endpoint, ca.tls(dir.path(), "viewer"), false);
    assert!(
        connected(&viewer, Duration::from_secs(5)),
        "viewer connects"
    );
    assert!(!connected(&bare, Duration::from_secs(1)), "no client cert");
    assert!(!connected(&foreign, Duration::from_secs(1)), "another CA");
    let (moving, statuses) = drive(&cfg, &viewer, 1.5);
    assert_eq!(
        (moving, statuses),
        (0, 0),
        "the viewer moves nothing, sees nothing"
    );

    // the robot's bridge: its commands pass the filter
    let bridge = peer(&endpoint, ca.tls(dir.path(), "base-bridge"), false);
    assert!(connected(&bridge, Duration::from_secs(5)));
    let (moving, statuses) = drive(&cfg, &bridge, 2.0);
    assert!(statuses > 20, "{statuses} statuses");
    assert!(moving > 10, "{moving} commands with a forward speed");
    for s in [bare, foreign, viewer, bridge] {
        s.close().wait().unwrap();
    }
    stop.store(true, Ordering::Relaxed);
    node.join().unwrap().unwrap();
}

#[test]
fn the_access_list_admits_only_the_nodes_inputs() {
    // two sessions on plain loopback TCP: one with the node's configuration
    // (and its access list), one peer that puts on every key
    let port = free_port();
    let mut cfg = NodeConfig::default();
    cfg.zenoh.listen = vec![format!("tcp/127.0.0.1:{port}")];
    cfg.key_prefix = format!("lbcbf_acl_{port}");
    let node_side = zenoh::open(zenoh_config(&cfg).unwrap()).wait().unwrap();
    let mut peer_cfg = NodeConfig::default();
    peer_cfg.zenoh.connect = cfg.zenoh.listen.clone();
    peer_cfg.zenoh.access_control = false;
    let peer = zenoh::open(zenoh_config(&peer_cfg).unwrap())
        .wait()
        .unwrap();
    assert!(connected(&peer, Duration::from_secs(5)));
    let (tx, rx) = mpsc::channel::<String>();
    let keys = [
        cfg.key(&cfg.topics.cmd_in),  // an input: admitted
        cfg.key(&cfg.topics.odom),    // an input: admitted
        cfg.key("secret/override"),   // not the node's: refused
        cfg.key(&cfg.topics.cmd_out), // its output: peers may not put on it
    ];
    let subs: Vec<_> = keys
        .iter()
        .map(|k| {
            let tx = tx.clone();
            node_side
                .declare_subscriber(k.clone())
                .callback(move |s| {
                    let _ = tx.send(s.key_expr().to_string());
                })
                .wait()
                .unwrap()
        })
        .collect();
    std::thread::sleep(Duration::from_millis(500));
    for _ in 0..10 {
        for k in &keys {
            peer.put(k.clone(), vec![0u8; 8]).wait().unwrap();
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(300));
    let got: Vec<String> = rx.try_iter().collect();
    let count = |k: &str| got.iter().filter(|g| *g == k).count();
    assert!(count(&keys[0]) >= 5 && count(&keys[1]) >= 5, "{got:?}");
    assert_eq!((count(&keys[2]), count(&keys[3])), (0, 0), "{got:?}");
    drop(subs);
    peer.close().wait().unwrap();
    node_side.close().wait().unwrap();
}

#[test]
fn endpoints_are_checked_against_the_tls_settings() {
    let invalid = |cfg: &NodeConfig, field: &str| match cfg.validate() {
        Err(NodeError::InvalidConfig { field: f, .. }) => assert_eq!(f, field),
        other => panic!("{other:?}"),
    };
    let mut cfg = NodeConfig::default();
    cfg.zenoh.connect = vec!["tcp/192.168.1.20:7447".into()];
    invalid(&cfg, "zenoh.connect"); // plain TCP off loopback
    cfg.zenoh.plain_tcp = PlainTcp::Any;
    cfg.validate().unwrap();
    cfg.zenoh.plain_tcp = PlainTcp::Off;
    cfg.zenoh.connect = vec!["tcp/127.0.0.1:7447".into()];
    invalid(&cfg, "zenoh.connect");
    cfg.zenoh.connect = vec!["tls/127.0.0.1:7448".into()];
    invalid(&cfg, "zenoh.connect"); // tls/ without certificates
    cfg.zenoh.listen = vec!["udp/127.0.0.1:7449".into()];
    invalid(&cfg, "zenoh.listen");
    let mut cfg = NodeConfig::default();
    cfg.zenoh.allowed_peers = vec!["base-bridge".into()];
    invalid(&cfg, "zenoh.allowed_peers"); // common names need mutual TLS
    // roles: mutual TLS, not beside allowed_peers, unique names, each
    // bound to common names
    let role = |name: &str, cns: &[&str]| lbcbf_node::Role {
        name: name.into(),
        cert_common_names: cns.iter().map(|c| c.to_string()).collect(),
        put: vec![lbcbf_node::Topic::Cmd],
    };
    let mut cfg = NodeConfig::default();
    cfg.zenoh.roles = vec![role("planner", &["nav2"])];
    invalid(&cfg, "zenoh.roles"); // no TLS
    let dir = tempfile::tempdir().unwrap();
    let ca = Ca::new(dir.path(), "ca");
    cfg.zenoh.tls = Some(ca.tls(dir.path(), "node"));
    cfg.validate().unwrap();
    for roles in [
        vec![role("planner", &["nav2"]), role("planner", &["other"])],
        vec![role("", &["nav2"])],
        vec![role("a b", &["nav2"])],
        vec![role("planner", &[])],
        vec![role("planner", &[""])],
    ] {
        let mut c = cfg.clone();
        c.zenoh.roles = roles;
        invalid(&c, "zenoh.roles");
    }
    let mut c = cfg.clone();
    c.zenoh.allowed_peers = vec!["nav2".into()];
    invalid(&c, "zenoh.roles");
}

/// `zenoh.roles`: each role puts only on its inputs. The planner's map and
/// odometry are refused (the node waits for a map, the robot does not
/// move); with the map server's map and the localization's odometry the
/// planner's commands drive; the localization's and the viewer's commands
/// are refused (the node is idle); the viewer receives the outputs.
#[test]
fn each_role_puts_only_on_its_inputs() {
    use lbcbf_node::{Role, Topic};
    let dir = tempfile::tempdir().unwrap();
    let ca = Ca::new(dir.path(), "robot-ca");
    let (port, endpoint, mut cfg) = tls_node(&ca, dir.path());
    let role = |name: &str, put: &[Topic]| Role {
        name: name.into(),
        cert_common_names: vec![format!("{name}-host")],
        put: put.to_vec(),
    };
    cfg.zenoh.roles = vec![
        role("planner", &[Topic::Cmd]),
        role("localization", &[Topic::Odom, Topic::Tf]),
        role("map_server", &[Topic::Map, Topic::TfStatic]),
        role("viewer", &[]),
    ];
    cfg.scan.enabled = false;
    cfg.tf.enabled = false;
    cfg.key_prefix = format!("lbcbf_roles_{port}");
    cfg.validate().unwrap();
    let (stop, node) = start(&cfg);
    let session = |name: &str| {
        let s = peer(
            &endpoint,
            ca.tls(dir.path(), &format!("{name}-host")),
            false,
        );
        assert!(connected(&s, Duration::from_secs(5)), "{name} connects");
        s
    };
    let (planner, localization, map_server, viewer) = (
        session("planner"),
        session("localization"),
        session("map_server"),
        session("viewer"),
    );
    // the viewer watches the outputs
    let (ctx, crx) = mpsc::channel::<(Instant, Twist)>();
    let (stx, srx) = mpsc::channel::<(Instant, DiagnosticStatus)>();
    let _c = viewer
        .declare_subscriber(cfg.key(&cfg.topics.cmd_out))
        .callback(move |s| {
            let _ = ctx.send((
                Instant::now(),
                Twist::from_cdr(&s.payload().to_bytes()).unwrap(),
            ));
        })
        .wait()
        .unwrap();
    let _s = viewer
        .declare_subscriber(cfg.key(&cfg.topics.status))
        .callback(move |s| {
            let st = DiagnosticStatus::from_cdr(&s.payload().to_bytes()).unwrap();
            let _ = stx.send((Instant::now(), st));
        })
        .wait()
        .unwrap();
    let base = Base::new([0.8, 1.5], 0.0, 0);
    let map = room(80, 60, None).to_cdr();
    let bytes = |t: Topic| match t {
        Topic::Map => map.clone(),
        Topic::Odom => base.odometry("map").to_cdr(),
        _ => Twist::planar(0.2, 0.0).to_cdr(),
    };
    // each session puts the inputs listed for it, every 20 ms, for `seconds`
    let act = |who: &[(&zenoh::Session, &[Topic])], seconds: f64| {
        let t0 = Instant::now();
        while t0.elapsed().as_secs_f64() < seconds {
            for (s, topics) in who {
                for t in *topics {
                    s.put(cfg.key(t.name(&cfg)), bytes(*t)).wait().unwrap();
                }
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        t0
    };
    let everything = [Topic::Map, Topic::Odom, Topic::Cmd];
    // the planner alone, putting everything: only its command passes
    let p1 = act(&[(&planner, &everything)], 1.5);
    // the roles each with their own: the robot drives
    let p2 = act(
        &[
            (&map_server, &[Topic::Map]),
            (&localization, &[Topic::Odom]),
            (&planner, &[Topic::Cmd]),
        ],
        2.0,
    );
    // the localization and the viewer command, the planner is silent
    let p3 = act(
        &[
            (&map_server, &[Topic::Map]),
            (&localization, &[Topic::Odom, Topic::Cmd]),
            (&viewer, &[Topic::Cmd]),
        ],
        1.5,
    );
    let end = Instant::now();
    std::thread::sleep(Duration::from_millis(100));
    let cmds: Vec<_> = crx.try_iter().collect();
    let statuses: Vec<_> = srx.try_iter().collect();
    let in_phase = |a: Instant, b: Instant| {
        let moving = cmds
            .iter()
            .filter(|(t, c)| *t >= a && *t < b && c.linear[0] > 0.0)
            .count();
        let msgs: Vec<&str> = statuses
            .iter()
            .filter(|(t, _)| *t >= a && *t < b)
            .map(|(_, s)| s.message.as_str())
            .collect();
        (moving, msgs)
    };
    let (moving, msgs) = in_phase(p1, p2);
    assert_eq!(moving, 0, "the planner's map and odometry moved the robot");
    assert!(
        msgs.len() > 20 && msgs.iter().all(|m| m.contains("no map")),
        "{msgs:?}"
    );
    let (moving, msgs) = in_phase(p2, p3);
    assert!(moving > 20, "{moving}: the roles' own inputs did not drive");
    assert!(
        msgs.iter().any(|m| *m == "nominal" || *m == "modified"),
        "{msgs:?}"
    );
    // from one command timeout into the third phase: idle, nothing moves
    let (moving, msgs) = in_phase(p3 + Duration::from_millis(700), end);
    assert_eq!(
        moving, 0,
        "the localization's or the viewer's command moved the robot"
    );
    assert!(
        msgs.len() > 20 && msgs.iter().all(|m| *m == "idle"),
        "{msgs:?}"
    );
    for s in [planner, localization, map_server, viewer] {
        s.close().wait().unwrap();
    }
    stop.store(true, Ordering::Relaxed);
    node.join().unwrap().unwrap();
}
