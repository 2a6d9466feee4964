//! Who may talk to the node: TLS (mutual by default) on its endpoints,
//! plain TCP only where configured, and a Zenoh access-control list that
//! lets peers put only on the node's inputs and subscribe only to its
//! outputs.
//!
//! The list is Zenoh's own (`access_control` in a session's configuration,
//! default permission `deny`): the node's session accepts `put` messages on
//! its input keys (the planner's command, odometry, the map, scans, TF) and
//! subscriptions to its output keys (the command and the status), from
//! every peer or, with `zenoh.allowed_peers`, only from peers whose TLS
//! certificate carries one of those common names; it sends puts on its
//! outputs only; with rmw_zenoh's key format, it also declares its
//! liveliness tokens and answers the ROS graph's queries of them.
//! Everything else a peer sends (a put on another key, a subscription to
//! an input, a query, a liveliness token) is dropped by Zenoh before it
//! reaches the node.

use std::net::IpAddr;
use std::path::PathBuf;

use serde::Deserialize;

use crate::config::NodeConfig;
use crate::error::NodeError;
use crate::rmw_zenoh::{KeyFormat, endpoints, input_type};
use crate::safety::Topic;

/// TLS on the node's `tls/` endpoints (Zenoh's TLS transport, rustls).
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TlsConfig {
    /// The certificate authority (PEM) that signs the peers' certificates
    /// (and the node's, for peers that check it).
    pub root_ca: PathBuf,
    /// The node's certificate (PEM), presented on its listen and connect
    /// endpoints.
    pub certificate: PathBuf,
    /// The node's private key (PEM).
    pub private_key: PathBuf,
    /// Mutual TLS: a peer connecting to the node must present a
    /// certificate signed by `root_ca`. Default `true`.
    #[serde(default = "yes")]
    pub mtls: bool,
    /// When connecting, check that the peer's certificate names the host
    /// of the endpoint. Default `true`.
    #[serde(default = "yes")]
    pub verify_name: bool,
}

fn yes() -> bool {
    true
}

/// Where plain (unencrypted, unauthenticated) TCP endpoints are allowed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PlainTcp {
    /// On loopback only (`127.0.0.0/8`, `::1`, `localhost`): a bridge or
    /// router on the robot itself. The default.
    #[default]
    Loopback,
    /// Anywhere: anyone who reaches the endpoint can connect.
    Any,
    /// Nowhere: TLS endpoints only.
    Off,
}

/// The keys of the inputs in `topics` the node subscribes to (the keys
/// peers may put on).
fn input_keys(cfg: &NodeConfig, topics: &[Topic]) -> Vec<String> {
    topics
        .iter()
        .filter(|t| cfg.subscribes(**t))
        .map(|t| cfg.topic_key(t.name(cfg), input_type(cfg, *t).0))
        .collect()
}

/// The node's output keys (it puts on them, peers may subscribe to them).
fn outputs(cfg: &NodeConfig) -> Vec<String> {
    endpoints(cfg)
        .iter()
        .filter(|e| e.publisher)
        .map(|e| cfg.topic_key(&e.topic, e.ros_type))
        .collect()
}

/// With rmw_zenoh's key format, the keys of the latched inputs in
/// `topics` and zenoh-ext's keys under them (`<key>/@adv/**`: the
/// publishers' caches, their detection tokens and heartbeats, the node's
/// own subscriber token), which their advanced subscribers query and
/// watch.
fn latched(cfg: &NodeConfig, topics: &[Topic]) -> Vec<String> {
    if cfg.key_format != KeyFormat::RmwZenoh {
        return Vec::new();
    }
    let latched: Vec<Topic> = topics
        .iter()
        .copied()
        .filter(|t| input_type(cfg, *t).1.transient_local)
        .collect();
    input_keys(cfg, &latched)
        .into_iter()
        .flat_map(|key| [format!("{key}/@adv/**"), key])
        .collect()
}

fn on_loopback(host: &str) -> bool {
    let host = host.trim_start_matches('[').trim_end_matches(']');
    host == "localhost" || host.parse::<IpAddr>().is_ok_and(|ip| ip.is_loopback())
}

/// The protocol and the host of a Zenoh endpoint (`tcp/127.0.0.1:7447`,
/// `tls/[::1]:7448#...`).
fn split_endpoint(e: &str) -> Option<(&str, &str)> {
    let (proto, rest) = e.split_once('/')?;
    let addr = rest.split(['?', '#']).next()?;
    let host = match addr.rsplit_once(':') {
        Some((h, port)) if port.parse::<u16>().is_ok() => h,
        _ => return None,
    };
    Some((proto, host))
}

/// Checks every endpoint: `tcp/` or `tls/` with a host and a port; `tls/`
/// only with `zenoh.tls`; `tcp/` only where `zenoh.plain_tcp` allows it;
/// `zenoh.allowed_peers` only with mutual TLS.
pub(crate) fn validate(cfg: &NodeConfig) -> Result<(), NodeError> {
    let z = &cfg.zenoh;
    for (field, list) in [("zenoh.listen", &z.listen), ("zenoh.connect", &z.connect)] {
        for e in list {
            let bad = |expected| NodeError::InvalidConfig {
                field,
                value: e.clone(),
                expected,
            };
            let (proto, host) = split_endpoint(e)
                .ok_or_else(|| bad("an endpoint `tcp/HOST:PORT` or `tls/HOST:PORT`"))?;
            match proto {
                "tls" if z.tls.is_none() => {
                    return Err(bad("a tls/ endpoint needs zenoh.tls (certificates)"));
                }
                "tls" => {}
                "tcp" => match z.plain_tcp {
                    PlainTcp::Any => {}
                    PlainTcp::Loopback if on_loopback(host) => {}
                    PlainTcp::Loopback => {
                        return Err(bad(
                            "plain tcp/ on loopback only (zenoh.plain_tcp: loopback); \
                             tls/ or zenoh.plain_tcp: any elsewhere",
                        ));
                    }
                    PlainTcp::Off => return Err(bad("tls/ only (zenoh.plain_tcp: off)")),
                },
                _ => return Err(bad("the tcp/ or tls/ protocol")),
            }
        }
    }
    if !z.allowed_peers.is_empty() && !z.tls.as_ref().is_some_and(|t| t.mtls) {
        return Err(NodeError::InvalidConfig {
            field: "zenoh.allowed_peers",
            value: z.allowed_peers.join(","),
            expected: "certificate common names, with zenoh.tls and mtls: true",
        });
    }
    if !z.roles.is_empty() {
        let bad = |value: String, expected| NodeError::InvalidConfig {
            field: "zenoh.roles",
            value,
            expected,
        };
        if !z.tls.as_ref().is_some_and(|t| t.mtls) {
            return Err(bad(
                role_names(z),
                "roles bound to certificate common names, with zenoh.tls and mtls: true",
            ));
        }
        if !z.allowed_peers.is_empty() {
            return Err(bad(
                role_names(z),
                "roles or zenoh.allowed_peers, not both (a role's common names are its peers)",
            ));
        }
        for (k, r) in z.roles.iter().enumerate() {
            let ok_name = !r.name.is_empty()
                && r.name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
            if !ok_name || z.roles[..k].iter().any(|o| o.name == r.name) {
                return Err(bad(r.name.clone(), "unique role names of [A-Za-z0-9_-]"));
            }
            if r.cert_common_names.is_empty() || r.cert_common_names.iter().any(String::is_empty) {
                return Err(bad(
                    r.name.clone(),
                    "each role bound to non-empty certificate common names",
                ));
            }
        }
    }
    if z.allowed_peers.iter().any(|p| p.is_empty()) {
        return Err(NodeError::InvalidConfig {
            field: "zenoh.allowed_peers",
            value: z.allowed_peers.join(","),
            expected: "non-empty certificate common names",
        });
    }
    Ok(())
}

fn quoted(v: &[String]) -> String {
    let q: Vec<String> = v.iter().map(|s| format!("{s:?}")).collect();
    format!("[{}]", q.join(","))
}

/// The TLS settings of Zenoh's configuration (`transport/link/tls`), as
/// `(key, json5 value)` pairs.
pub fn tls_entries(cfg: &NodeConfig) -> Vec<(&'static str, String)> {
    let Some(t) = &cfg.zenoh.tls else {
        return Vec::new();
    };
    let path = |p: &PathBuf| format!("{:?}", p.display().to_string());
    vec![
        ("transport/link/tls/root_ca_certificate", path(&t.root_ca)),
        (
            "transport/link/tls/listen_certificate",
            path(&t.certificate),
        ),
        (
            "transport/link/tls/listen_private_key",
            path(&t.private_key),
        ),
        (
            "transport/link/tls/connect_certificate",
            path(&t.certificate),
        ),
        (
            "transport/link/tls/connect_private_key",
            path(&t.private_key),
        ),
        ("transport/link/tls/enable_mtls", t.mtls.to_string()),
        (
            "transport/link/tls/verify_name_on_connect",
            t.verify_name.to_string(),
        ),
    ]
}

fn role_names(z: &crate::config::ZenohConfig) -> String {
    let names: Vec<&str> = z.roles.iter().map(|r| r.name.as_str()).collect();
    names.join(",")
}

/// The access-control list of Zenoh's configuration (`access_control`), as
/// one json5 value; `None` with `zenoh.access_control: false`. Default
/// deny. Without roles, one subject (every peer, or those of
/// `allowed_peers`) may put on every input. With `zenoh.roles`, one
/// subject per role (its certificates' common names): every role may
/// subscribe to the outputs and see the node's graph entries, and each
/// may put only on the inputs its `put` names (with their history, for
/// the latched ones in rmw_zenoh's format).
pub fn acl(cfg: &NodeConfig) -> Option<String> {
    if !cfg.zenoh.access_control {
        return None;
    }
    let rule = |id: &str, flow: &str, messages: &str, keys: &[String]| {
        format!(
            r#"{{ id: "{id}", permission: "allow", flows: ["{flow}"], messages: [{messages}], key_exprs: {} }}"#,
            quoted(keys)
        )
    };
    let all_inputs = input_keys(cfg, &Topic::ALL);
    let o = outputs(cfg);
    // what every subject may do: be told the node's subscriptions, receive
    // and subscribe to its outputs, see its graph entries and be asked for
    // the latched inputs' history
    let mut common = vec![
        rule(
            "inputs_sub",
            "egress",
            r#""declare_subscriber""#,
            &all_inputs,
        ),
        rule("outputs_out", "egress", r#""put""#, &o),
        rule("outputs_sub", "ingress", r#""declare_subscriber""#, &o),
    ];
    if cfg.key_format == KeyFormat::RmwZenoh {
        // the node's own liveliness tokens (the ROS graph) and the graph's
        // queries of them
        let g = [format!("@ros2_lv/{}/**", cfg.rmw_zenoh.domain_id)];
        common.push(rule("graph_out", "egress", r#""liveliness_token""#, &g));
        common.push(rule(
            "graph_in",
            "ingress",
            r#""liveliness_query", "declare_liveliness_subscriber""#,
            &g,
        ));
    }
    let history = latched(cfg, &Topic::ALL);
    if !history.is_empty() {
        // the latched inputs' history: the node queries the publishers'
        // caches, watches their tokens and heartbeats, and declares its
        // own token
        common.push(rule(
            "history_out",
            "egress",
            r#""query", "declare_subscriber", "declare_liveliness_subscriber", "liveliness_query", "liveliness_token""#,
            &history,
        ));
    }
    // who may put what: the inputs, and for the latched ones in rmw_zenoh's
    // format their history (the caches' queryables, replies, heartbeats
    // and tokens)
    let put_rules = |id: &str, topics: &[Topic]| -> Vec<String> {
        let mut r = Vec::new();
        let keys = input_keys(cfg, topics);
        if !keys.is_empty() {
            r.push(rule(&format!("put_{id}"), "ingress", r#""put""#, &keys));
        }
        let h = latched(cfg, topics);
        if !h.is_empty() {
            r.push(rule(
                &format!("history_in_{id}"),
                "ingress",
                r#""declare_queryable", "reply", "put", "liveliness_token""#,
                &h,
            ));
        }
        r
    };
    let id_of = |r: &String| r.split('"').nth(1).unwrap_or_default().to_string();
    let ids = |rules: &[String]| quoted(&rules.iter().map(id_of).collect::<Vec<_>>());
    let z = &cfg.zenoh;
    let mut rules = common.clone();
    let mut subjects = Vec::new();
    let mut policies = Vec::new();
    if z.roles.is_empty() {
        subjects.push(if z.allowed_peers.is_empty() {
            r#"{ id: "peers" }"#.to_string()
        } else {
            format!(
                r#"{{ id: "peers", cert_common_names: {} }}"#,
                quoted(&z.allowed_peers)
            )
        });
        let own = put_rules("peers", &Topic::ALL);
        let mut all = common.clone();
        all.extend(own.iter().cloned());
        rules.extend(own);
        policies.push(format!(
            r#"{{ rules: {}, subjects: ["peers"] }}"#,
            ids(&all)
        ));
    } else {
        let role_ids: Vec<String> = z.roles.iter().map(|r| format!("role_{}", r.name)).collect();
        for (r, id) in z.roles.iter().zip(&role_ids) {
            subjects.push(format!(
                r#"{{ id: "{id}", cert_common_names: {} }}"#,
                quoted(&r.cert_common_names)
            ));
            let own = put_rules(&r.name, &r.put);
            if !own.is_empty() {
                policies.push(format!(r#"{{ rules: {}, subjects: ["{id}"] }}"#, ids(&own)));
            }
            rules.extend(own);
        }
        policies.push(format!(
            r#"{{ rules: {}, subjects: {} }}"#,
            ids(&common),
            quoted(&role_ids)
        ));
    }
    Some(format!(
        r#"{{ enabled: true, default_permission: "deny", rules: [{}], subjects: [{}], policies: [{}] }}"#,
        rules.join(", "),
        subjects.join(", "),
        policies.join(", "),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_split_into_protocol_and_host() {
        assert_eq!(
            split_endpoint("tcp/127.0.0.1:7447"),
            Some(("tcp", "127.0.0.1"))
        );
        assert_eq!(
            split_endpoint("tls/[::1]:7448#iface=lo"),
            Some(("tls", "[::1]"))
        );
        assert_eq!(split_endpoint("tcp/127.0.0.1"), None);
        assert_eq!(split_endpoint("127.0.0.1:7447"), None);
        assert!(on_loopback("127.0.0.1") && on_loopback("[::1]") && on_loopback("localhost"));
        assert!(!on_loopback("192.168.1.10") && !on_loopback("robot.local"));
    }
}
