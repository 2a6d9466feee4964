//! The CDR codec: known bytes, round trips, and no panic on any payload.

mod common;

use common::{Base, grid, lidar, room, scan};
use lbcbf_node::msgs::{
    DiagnosticArray, DiagnosticStatus, Header, LaserScan, OccupancyGridMsg, Odometry, RosMessage,
    TfMessage, Time, TransformStamped, Twist, TwistStamped,
};
use lbcbf_node::{NodeConfig, Topic, decode, decode_for};
use proptest::prelude::*;

/// A Twist is the header and six little-endian doubles (every double is
/// 8-aligned counted after the header, so there is no padding).
#[test]
fn twist_bytes_are_the_header_and_six_doubles() {
    let t = Twist {
        linear: [1.0, -2.0, 0.5],
        angular: [0.0, 0.25, -3.0],
    };
    let mut expected = vec![0x00, 0x01, 0x00, 0x00];
    for v in [1.0f64, -2.0, 0.5, 0.0, 0.25, -3.0] {
        expected.extend_from_slice(&v.to_le_bytes());
    }
    assert_eq!(t.to_cdr(), expected);
    assert_eq!(Twist::from_cdr(&expected).unwrap(), t);
}

/// A string's length counts its NUL, and the double after it is aligned:
/// `Odometry` starts `sec, nanosec, len("map") + 1 = 4, "map\0"`, then the
/// child frame `len 10, "base_link\0"`, two bytes of padding, and the
/// position at body offset 32.
#[test]
fn odometry_layout_has_the_alignment_of_ros2() {
    let o = Odometry::planar("map", Default::default(), [1.5, -0.5], 0.0, 0.1, 0.0);
    let b = o.to_cdr();
    let body = &b[4..];
    assert_eq!(&body[8..12], &4u32.to_le_bytes());
    assert_eq!(&body[12..16], b"map\0");
    assert_eq!(&body[16..20], &10u32.to_le_bytes());
    assert_eq!(&body[20..30], b"base_link\0");
    assert_eq!(&body[30..32], &[0, 0]);
    assert_eq!(&body[32..40], &1.5f64.to_le_bytes());
    // 3 + 4 + 36 + 6 + 36 doubles after the position's start
    assert_eq!(body.len(), 32 + 8 * (3 + 4 + 36 + 6 + 36));
    assert_eq!(Odometry::from_cdr(&b).unwrap(), o);
}

/// A `TwistStamped`: stamp, `len("base_link") + 1 = 10`, the name and
/// its NUL, two bytes of padding to the first double at body offset 24.
#[test]
fn twist_stamped_layout_pads_the_frame_to_the_doubles() {
    let t = TwistStamped {
        header: Header {
            stamp: Time { sec: 7, nanosec: 5 },
            frame_id: "base_link".into(),
        },
        twist: Twist::planar(0.25, -1.0),
    };
    let b = t.to_cdr();
    let body = &b[4..];
    assert_eq!(&body[0..4], &7i32.to_le_bytes());
    assert_eq!(&body[4..8], &5u32.to_le_bytes());
    assert_eq!(&body[8..12], &10u32.to_le_bytes());
    assert_eq!(&body[12..22], b"base_link\0");
    assert_eq!(&body[22..24], &[0, 0]);
    assert_eq!(&body[24..32], &0.25f64.to_le_bytes());
    assert_eq!(body.len(), 24 + 6 * 8);
    assert_eq!(TwistStamped::from_cdr(&b).unwrap(), t);
}

/// A `TFMessage`: the count, then each transform: header, child frame,
/// translation and rotation (doubles 8-aligned after the strings).
#[test]
fn tf_message_layout_and_its_checks() {
    let m = TfMessage {
        transforms: vec![
            TransformStamped::planar("map", "odom", Time::default(), [1.0, 2.0], 0.5),
            TransformStamped::planar("odom", "base_footprint", Time::default(), [0.0, 0.0], 0.0),
        ],
    };
    let b = m.to_cdr();
    let body = &b[4..];
    assert_eq!(&body[0..4], &2u32.to_le_bytes());
    // stamp at 4, "map" at 12..20, "odom" at 20..29, pad to 32
    assert_eq!(&body[12..16], &4u32.to_le_bytes());
    assert_eq!(&body[16..20], b"map\0");
    assert_eq!(&body[20..24], &5u32.to_le_bytes());
    assert_eq!(&body[24..29], b"odom\0");
    assert_eq!(&body[32..40], &1.0f64.to_le_bytes());
    assert_eq!(TfMessage::from_cdr(&b).unwrap(), m);
    // a rotation that is not a unit quaternion is refused
    let mut bad = m.clone();
    bad.transforms[1].rotation = [0.0, 0.0, 0.0, 2.0];
    let e = TfMessage::from_cdr(&bad.to_cdr()).unwrap_err();
    assert!(e.to_string().contains("rotation"), "{e}");
    // a count larger than the payload can hold is refused before allocating
    let mut huge = b.clone();
    huge[4..8].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(TfMessage::from_cdr(&huge).is_err());
}

#[test]
fn every_message_round_trips() {
    let map = room(23, 17, Some((5, 3)));
    assert_eq!(OccupancyGridMsg::from_cdr(&map.to_cdr()).unwrap(), map);
    let base = Base::new([0.5, 0.4], 0.3, 0);
    let s = scan(&mut lidar(), &grid(&map), &base, &[]);
    assert!(s.ranges.iter().any(|r| r.is_infinite()) || s.ranges.iter().all(|r| r.is_finite()));
    assert_eq!(LaserScan::from_cdr(&s.to_cdr()).unwrap(), s);
    let d = DiagnosticStatus {
        level: 2,
        name: "lbcbf".into(),
        message: "stop: odom stale".into(),
        hardware_id: "x".into(),
        values: vec![("h".into(), "0.1".into()), ("".into(), "".into())],
    };
    assert_eq!(DiagnosticStatus::from_cdr(&d.to_cdr()).unwrap(), d);
    let a = DiagnosticArray {
        header: Header {
            stamp: Time::from_seconds(12.5),
            frame_id: String::new(),
        },
        status: vec![d.clone(), DiagnosticStatus::default(), d],
    };
    assert_eq!(DiagnosticArray::from_cdr(&a.to_cdr()).unwrap(), a);
}

#[test]
fn a_grid_whose_cells_do_not_match_its_size_is_rejected() {
    let mut map = room(10, 10, None);
    map.width = 11;
    let e = OccupancyGridMsg::from_cdr(&map.to_cdr()).unwrap_err();
    assert!(e.to_string().contains("data"), "{e}");
}

fn valid_payloads() -> Vec<(Topic, Vec<u8>)> {
    let map = room(12, 9, None);
    let base = Base::new([0.3, 0.2], 0.0, 0);
    vec![
        (Topic::Cmd, Twist::planar(0.1, 0.2).to_cdr()),
        (Topic::Odom, base.odometry("map").to_cdr()),
        (
            Topic::Scan,
            scan(&mut lidar(), &grid(&map), &base, &[]).to_cdr(),
        ),
        (Topic::Map, map.to_cdr()),
        (
            Topic::Tf,
            TfMessage {
                transforms: vec![TransformStamped::planar(
                    "map",
                    "odom",
                    Time::default(),
                    [0.1, 0.2],
                    0.3,
                )],
            }
            .to_cdr(),
        ),
    ]
}

fn stamped() -> NodeConfig {
    let mut c = NodeConfig::default();
    c.topics.stamped = true;
    c
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 2000,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x0009_0001),
        ..ProptestConfig::default()
    })]

    /// Random bytes on any topic: an error or a message, never a panic.
    #[test]
    fn random_payloads_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..600), k in 0usize..7) {
        let _ = decode(Topic::ALL[k], &bytes);
        let _ = decode_for(&stamped(), Topic::ALL[k], &bytes);
        let mut with_header = vec![0, 1, 0, 0];
        with_header.extend_from_slice(&bytes);
        let _ = decode(Topic::ALL[k], &with_header);
        let _ = decode_for(&stamped(), Topic::ALL[k], &with_header);
    }

    /// A valid payload with bytes flipped, cut or appended: never a panic,
    /// and a cut or a long tail is always an error.
    #[test]
    fn damaged_payloads_never_panic(k in 0usize..5, flips in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..8), cut in any::<usize>(), tail in 4usize..64) {
        let (topic, good) = valid_payloads().swap_remove(k);
        let mut b = good.clone();
        for (at, v) in flips {
            let n = b.len();
            b[at % n] = v;
        }
        let _ = decode(topic, &b);
        let short = &good[..cut % good.len()];
        prop_assert!(decode(topic, short).is_err());
        let mut long = good.clone();
        long.extend(std::iter::repeat_n(0u8, tail));
        prop_assert!(decode(topic, &long).is_err());
    }
}
