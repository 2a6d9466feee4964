//! rmw_zenoh's key format, the second way the node meets ROS 2 (beside
//! zenoh-bridge-ros2dds's plain topic names), after ros2/rmw_zenoh's
//! `docs/design.md` and its liveliness utilities:
//!
//! - a topic's key is `<domain id>/<fully qualified name, no leading
//!   slash>/<DDS type name>/<type hash>`, e.g.
//!   `0/cmd_vel/geometry_msgs::msg::dds_::Twist_/RIHS01_9c45…`;
//! - every ROS entity announces itself with a liveliness token under
//!   `@ros2_lv`: the node (`NN`) as
//!   `@ros2_lv/<domain>/<zid>/<node id>/<node id>/NN/<enclave>/<namespace>/<name>`,
//!   each publisher (`MP`) and subscription (`MS`) with its entity id,
//!   topic, type, hash and QoS behind that; a `/` inside a name is written
//!   `%`, an empty namespace or enclave `%`;
//! - a QoS is `reliability:durability:history,depth:deadline s,ns:lifespan
//!   s,ns:liveliness,lease s,ns`, each field empty at rmw_zenoh's default
//!   (reliable, volatile, keep last with depth 42, infinite durations,
//!   automatic);
//! - every sample carries an attachment, serialized with zenoh-ext: the
//!   sequence number (`i64`), the source time in ns (`i64`), the
//!   publisher's GID (16 bytes, the 128-bit XXH3 of its token): 33 bytes.

#[cfg(feature = "transport")]
use zenoh_ext::{ZDeserializer, ZSerializer};

use crate::config::NodeConfig;
use crate::msgs::{
    Clock, DiagnosticArray, DiagnosticStatus, LaserScan, OccupancyGridMsg, Odometry, RosMessage,
    TfMessage, Twist, TwistStamped,
};
use crate::safety::Topic;
use crate::viz_msgs::MarkerArray;

/// Which key expressions the node speaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum KeyFormat {
    /// zenoh-bridge-ros2dds's: the topic name behind `key_prefix`. The
    /// default.
    #[default]
    Bridge,
    /// rmw_zenoh's: domain, name, type and type hash, with liveliness
    /// tokens and attachments ([`crate::rmw_zenoh`]).
    RmwZenoh,
}

/// The RIHS01 type hash (REP-2016) of a ROS type the node uses; the same
/// on Humble, Jazzy and Kilted for these messages.
pub fn type_hash(ros_type: &str) -> Option<&'static str> {
    Some(match ros_type {
        "geometry_msgs/msg/Twist" => {
            "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a"
        }
        "geometry_msgs/msg/TwistStamped" => {
            "RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64"
        }
        "nav_msgs/msg/Odometry" => {
            "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0"
        }
        "nav_msgs/msg/OccupancyGrid" => {
            "RIHS01_8d348150c12913a31ee0ec170fbf25089e4745d17035792a1ba94d6f0bc0cfc7"
        }
        "sensor_msgs/msg/LaserScan" => {
            "RIHS01_64c191398013af96509d518dac71d5164f9382553fce5c1f8cca5be7924bd828"
        }
        "tf2_msgs/msg/TFMessage" => {
            "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"
        }
        "diagnostic_msgs/msg/DiagnosticStatus" => {
            "RIHS01_b0e3e692ea2d54a8af2f4ef1930e81556a2db55216b771f8a7d2724ed47bf0e4"
        }
        "rosgraph_msgs/msg/Clock" => {
            "RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564"
        }
        "visualization_msgs/msg/MarkerArray" => {
            "RIHS01_86cb8800b6fb05b5eff1abd7a56f62a5641d3ae9a1c29e78e67e704f1d067dcf"
        }
        "diagnostic_msgs/msg/DiagnosticArray" => {
            "RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e"
        }
        _ => return None,
    })
}

/// The DDS name of a ROS type: `geometry_msgs/msg/Twist` is
/// `geometry_msgs::msg::dds_::Twist_`.
pub fn dds_type(ros_type: &str) -> String {
    let mut parts: Vec<&str> = ros_type.split('/').collect();
    let name = parts.pop().unwrap_or_default();
    format!("{}::dds_::{name}_", parts.join("::"))
}

/// A ROS QoS profile as rmw_zenoh writes it in a token.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    /// Best effort (else reliable).
    pub best_effort: bool,
    /// Transient local (else volatile).
    pub transient_local: bool,
    /// Keep-last depth.
    pub depth: u32,
}

impl Qos {
    /// The token's QoS field: empty components where rmw_zenoh's default
    /// holds (reliable `1`, volatile `2`, keep last `1` with depth 42).
    pub fn token(&self) -> String {
        let reliability = if self.best_effort { "2" } else { "" };
        let durability = if self.transient_local { "1" } else { "" };
        let depth = if self.depth == 42 {
            String::new()
        } else {
            self.depth.to_string()
        };
        format!("{reliability}:{durability}:,{depth}:,:,:,,")
    }
}

/// One of the node's ROS entities: a subscription or a publisher.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Endpoint {
    /// A publisher (`MP`) or a subscription (`MS`).
    pub publisher: bool,
    /// The topic name as configured.
    pub topic: String,
    /// The ROS type (`package/msg/Type`).
    pub ros_type: &'static str,
    /// Its QoS (ROS 2's default for the topic).
    pub qos: Qos,
}

/// The ROS type and QoS of an input topic: ROS 2's defaults for it
/// (sensor data for scans, transient local for the map and static
/// transforms, reliable for the rest).
pub fn input_type(cfg: &NodeConfig, topic: Topic) -> (&'static str, Qos) {
    let reliable = Qos {
        best_effort: false,
        transient_local: false,
        depth: 10,
    };
    let latched = Qos {
        best_effort: false,
        transient_local: true,
        depth: 1,
    };
    match topic {
        Topic::Cmd => (command_type(cfg), reliable),
        Topic::Odom => (Odometry::TYPE, reliable),
        Topic::Map => (OccupancyGridMsg::TYPE, latched),
        Topic::Scan => (
            LaserScan::TYPE,
            Qos {
                best_effort: true,
                transient_local: false,
                depth: 5,
            },
        ),
        Topic::Tf => (
            TfMessage::TYPE,
            Qos {
                depth: 100,
                ..reliable
            },
        ),
        Topic::TfStatic => (TfMessage::TYPE, latched),
        // rclcpp's ClockQoS: best effort, keep last 1
        Topic::Clock => (
            Clock::TYPE,
            Qos {
                best_effort: true,
                transient_local: false,
                depth: 1,
            },
        ),
    }
}

/// The commands' type: `TwistStamped` with `topics.stamped`, else `Twist`.
pub fn command_type(cfg: &NodeConfig) -> &'static str {
    if cfg.topics.stamped {
        TwistStamped::TYPE
    } else {
        Twist::TYPE
    }
}

/// The node's endpoints in `cfg`: its subscriptions (those it declares)
/// in [`Topic::ALL`]'s order, then its five publishers (the command, the
/// status, the diagnostics, the safe set, the markers).
pub fn endpoints(cfg: &NodeConfig) -> Vec<Endpoint> {
    let mut out = Vec::new();
    for topic in Topic::ALL {
        if cfg.subscribes(topic) {
            let (ros_type, qos) = input_type(cfg, topic);
            out.push(Endpoint {
                publisher: false,
                topic: topic.name(cfg).to_string(),
                ros_type,
                qos,
            });
        }
    }
    for (topic, ros_type) in [
        (&cfg.topics.cmd_out, command_type(cfg)),
        (&cfg.topics.status, DiagnosticStatus::TYPE),
        (&cfg.topics.diagnostics, DiagnosticArray::TYPE),
        (&cfg.topics.safe_set, OccupancyGridMsg::TYPE),
        (&cfg.topics.markers, MarkerArray::TYPE),
    ] {
        out.push(Endpoint {
            publisher: true,
            topic: topic.clone(),
            ros_type,
            qos: input_type(cfg, Topic::Odom).1,
        });
    }
    out
}

/// A name with `/` written `%` (so `/` alone is `%`), an empty one `%`
/// (rmw_zenoh's mangling).
fn mangle(name: &str) -> String {
    if name.is_empty() {
        "%".to_string()
    } else {
        name.replace('/', "%")
    }
}

/// The node's namespace (`/` + `key_prefix`, or `/`).
fn namespace(cfg: &NodeConfig) -> String {
    format!("/{}", cfg.key_prefix.trim_matches('/'))
}

/// The fully qualified name of a topic: absolute names as they are,
/// relative ones inside the node's namespace.
pub fn qualified(cfg: &NodeConfig, topic: &str) -> String {
    if topic.starts_with('/') {
        format!("/{}", topic.trim_matches('/'))
    } else {
        let ns = namespace(cfg);
        let ns = ns.trim_end_matches('/');
        format!("{ns}/{}", topic.trim_matches('/'))
    }
}

/// The Zenoh key of a topic of type `ros_type` in rmw_zenoh's format.
pub fn topic_key(cfg: &NodeConfig, topic: &str, ros_type: &str) -> String {
    format!(
        "{}/{}/{}/{}",
        cfg.rmw_zenoh.domain_id,
        qualified(cfg, topic).trim_start_matches('/'),
        dds_type(ros_type),
        type_hash(ros_type).unwrap_or("TypeHashNotSupported"),
    )
}

/// The liveliness tokens that make the node and its endpoints visible to
/// the ROS graph (`ros2 node list`, `ros2 topic info`), for the session
/// `zid`: the node's first, then each endpoint's (entity ids from 1).
pub fn liveliness_tokens(cfg: &NodeConfig, zid: &str) -> Vec<String> {
    let d = cfg.rmw_zenoh.domain_id;
    let node = format!(
        "{}/{}/{}",
        mangle("/"),
        mangle(&namespace(cfg)),
        mangle(&cfg.rmw_zenoh.node_name)
    );
    let mut tokens = vec![format!("@ros2_lv/{d}/{zid}/0/0/NN/{node}")];
    for (i, e) in endpoints(cfg).iter().enumerate() {
        tokens.push(format!(
            "@ros2_lv/{d}/{zid}/0/{}/{}/{node}/{}/{}/{}/{}",
            i + 1,
            if e.publisher { "MP" } else { "MS" },
            mangle(&qualified(cfg, &e.topic)),
            dds_type(e.ros_type),
            type_hash(e.ros_type).unwrap_or("TypeHashNotSupported"),
            e.qos.token(),
        ));
    }
    tokens
}

/// A publisher's GID: the 128-bit XXH3 of its liveliness token, low word
/// first, each little-endian.
pub fn gid(token: &str) -> [u8; 16] {
    let h = twox_hash::xxh3::hash128(token.as_bytes());
    let mut g = [0u8; 16];
    g[..8].copy_from_slice(&(h as u64).to_le_bytes());
    g[8..].copy_from_slice(&((h >> 64) as u64).to_le_bytes());
    g
}

#[cfg(feature = "transport")]
/// A sample's attachment: its sequence number, its source time \[ns\] and
/// its publisher's GID, serialized with zenoh-ext (33 bytes).
pub fn attachment(sequence_number: i64, source_timestamp: i64, gid: &[u8; 16]) -> Vec<u8> {
    let mut s = ZSerializer::new();
    s.serialize(sequence_number);
    s.serialize(source_timestamp);
    s.serialize(gid);
    s.finish().to_bytes().into_owned()
}

#[cfg(feature = "transport")]
/// The attachment's fields, or `None` if the bytes are not one.
pub fn read_attachment(bytes: &[u8]) -> Option<(i64, i64, [u8; 16])> {
    let z = zenoh::bytes::ZBytes::from(bytes.to_vec());
    let mut d = ZDeserializer::new(&z);
    let seq = d.deserialize::<i64>().ok()?;
    let ts = d.deserialize::<i64>().ok()?;
    let g = d.deserialize::<[u8; 16]>().ok()?;
    d.done().then_some((seq, ts, g))
}
