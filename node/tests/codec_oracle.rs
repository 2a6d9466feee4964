//! The node's hand-written CDR codec against an independent one, the crate
//! `cdr-encoding` (RustDDS's serde codec): seeded random messages encoded
//! by each decode to the same values in the other; on hostile bytes
//! (random, truncated, extended, flipped) neither panics, and where both
//! accept the same bytes they agree.

#[path = "common/serde_msgs.rs"]
mod serde_msgs;

use lbcbf_node::msgs::{Header, LaserScan, OccupancyGridMsg, Odometry, RosMessage, Time};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn rng() -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(0x0cd7)
}

fn name(r: &mut ChaCha8Rng) -> String {
    let n = r.random_range(0..12);
    (0..n)
        .map(|_| char::from(b'a' + r.random_range(0..26u8)))
        .collect()
}

fn header(r: &mut ChaCha8Rng) -> Header {
    Header {
        stamp: Time {
            sec: r.random_range(0..2_000_000_000),
            nanosec: r.random_range(0..1_000_000_000),
        },
        frame_id: name(r),
    }
}

fn odometry(r: &mut ChaCha8Rng) -> Odometry {
    let mut m = Odometry::planar(
        "map",
        Time::default(),
        [r.random_range(-50.0..50.0), r.random_range(-50.0..50.0)],
        r.random_range(-3.1..3.1),
        r.random_range(-1.0..1.0),
        r.random_range(-2.0..2.0),
    );
    m.header = header(r);
    m.child_frame_id = name(r);
    for c in m
        .pose_covariance
        .iter_mut()
        .chain(m.twist_covariance.iter_mut())
    {
        *c = r.random_range(-1.0..1.0);
    }
    m
}

fn scan(r: &mut ChaCha8Rng) -> LaserScan {
    let n = r.random_range(0..720);
    LaserScan {
        header: header(r),
        angle_min: -3.1,
        angle_max: 3.1,
        angle_increment: 6.2 / n.max(1) as f32,
        time_increment: 1e-4,
        scan_time: 0.1,
        range_min: 0.1,
        range_max: 8.0,
        ranges: (0..n).map(|_| r.random_range(0.0..10.0)).collect(),
        intensities: (0..r.random_range(0..3) * n)
            .map(|_| r.random_range(0.0..1.0))
            .collect(),
    }
}

fn grid(r: &mut ChaCha8Rng) -> OccupancyGridMsg {
    let (w, h) = (r.random_range(1..60u32), r.random_range(1..60u32));
    OccupancyGridMsg {
        header: header(r),
        map_load_time: Time::default(),
        resolution: 0.05,
        width: w,
        height: h,
        origin_position: [
            r.random_range(-10.0..10.0),
            r.random_range(-10.0..10.0),
            0.0,
        ],
        origin_orientation: [0.0, 0.0, 0.0, 1.0],
        data: (0..w * h)
            .map(|_| [-1i8, 0, 100, 50][r.random_range(0..4)])
            .collect(),
    }
}

#[test]
fn each_codec_decodes_what_the_other_encodes() {
    let mut r = rng();
    for _ in 0..200 {
        let m = odometry(&mut r);
        let mirror = serde_msgs::odometry(&m);
        assert_eq!(serde_msgs::decode(&m.to_cdr()), Some(mirror.clone()));
        assert_eq!(Odometry::from_cdr(&serde_msgs::encode(&mirror)).unwrap(), m);
        let s = scan(&mut r);
        let mirror = serde_msgs::laser_scan(&s);
        assert_eq!(serde_msgs::decode(&s.to_cdr()), Some(mirror.clone()));
        assert_eq!(
            LaserScan::from_cdr(&serde_msgs::encode(&mirror)).unwrap(),
            s
        );
        let g = grid(&mut r);
        let mirror = serde_msgs::occupancy_grid(&g);
        assert_eq!(serde_msgs::decode(&g.to_cdr()), Some(mirror.clone()));
        assert_eq!(
            OccupancyGridMsg::from_cdr(&serde_msgs::encode(&mirror)).unwrap(),
            g
        );
        // and byte for byte
        assert_eq!(serde_msgs::encode(&mirror), g.to_cdr());
    }
}

/// Damaged copies of `good`: truncated, extended, bytes flipped, random.
fn hostile(r: &mut ChaCha8Rng, good: &[u8]) -> Vec<Vec<u8>> {
    let mut out = vec![good[..r.random_range(0..good.len())].to_vec()];
    let mut long = good.to_vec();
    long.extend((0..r.random_range(1..64)).map(|_| r.random::<u8>()));
    out.push(long);
    for _ in 0..4 {
        let mut f = good.to_vec();
        let i = r.random_range(4..f.len());
        f[i] ^= 1 << r.random_range(0..8);
        out.push(f);
    }
    let n = r.random_range(0..200);
    out.push((0..n).map(|_| r.random::<u8>()).collect());
    out
}

#[test]
fn on_hostile_bytes_neither_panics_and_where_both_accept_they_agree() {
    let mut r = rng();
    let (mut both, mut hand_only, mut serde_only) = (0, 0, 0);
    for _ in 0..300 {
        let m = odometry(&mut r);
        for bytes in hostile(&mut r, &m.to_cdr()) {
            let hand = Odometry::from_cdr(&bytes).ok();
            let other: Option<serde_msgs::Odometry> = serde_msgs::decode(&bytes);
            match (&hand, &other) {
                (Some(h), Some(o)) => {
                    both += 1;
                    assert_eq!(&serde_msgs::odometry(h), o);
                }
                (Some(_), None) => hand_only += 1,
                (None, Some(_)) => serde_only += 1,
                (None, None) => {}
            }
        }
        let g = grid(&mut r);
        for bytes in hostile(&mut r, &g.to_cdr()) {
            let hand = OccupancyGridMsg::from_cdr(&bytes).ok();
            let other: Option<serde_msgs::OccupancyGrid> = serde_msgs::decode(&bytes);
            if let (Some(h), Some(o)) = (&hand, &other) {
                assert_eq!(&serde_msgs::occupancy_grid(h), o);
            }
        }
    }
    eprintln!(
        "odometry, hostile bytes: both accept {both}, only the node's {hand_only}, only cdr-encoding's {serde_only}"
    );
    // the node's decoder is the stricter: it never accepts what the other
    // refuses, and refuses what the other takes (trailing bytes, where
    // cdr-encoding stops when its struct is full; a non-finite position or
    // a quaternion that is not a unit)
    assert_eq!(hand_only, 0);
    assert!(
        serde_only > 0,
        "the node's checks (lengths, trailing bytes, finiteness) refuse more"
    );
}
