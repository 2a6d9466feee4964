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
    let (ctx, crx) = mpsc::channel::<Twist>();
    let (stx, srx) = mpsc::channel::<DiagnosticStatus>();
    let _c = session
        .declare_subscriber(cfg.key(&cfg.topics.cmd_out))
        .callback(move |s| {
            let _ = ctx.send(Twist::from_cdr(&s.payload().to_bytes()).unwrap());
        })
        .wait()
        .unwrap();
    let _s = session
        .declare_subscriber(cfg.key(&cfg.topics.status))
        .callback(move |s| {
            let _ = stx.send(DiagnosticStatus::from_cdr(&s.payload().to_bytes()).unwrap());
        })
        .wait()
        .unwrap();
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
    let moving = crx.try_iter().filter(|t| t.linear[0] > 0.0).count();
    (moving, srx.try_iter().count())
}

#[test]
fn only_the_robots_certificate_commands_the_node() {
    let dir = tempfile::tempdir().unwrap();
    let ca = Ca::new(dir.path(), "robot-ca");
    let other_ca = Ca::new(dir.path(), "other-ca");
    let port = free_port();
    let endpoint = format!("tls/127.0.0.1:{port}");
    let mut cfg = NodeConfig::default();
    cfg.zenoh.listen = vec![endpoint.clone()];
    cfg.zenoh.plain_tcp = PlainTcp::Off;
    cfg.zenoh.tls = Some(ca.tls(dir.path(), "lbcbf-node"));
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
}
