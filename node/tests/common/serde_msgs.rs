//! The node's message types as serde structs for the crate `cdr-encoding`
//! (RustDDS's CDR codec): an independent codec for the oracle test and the
//! codec benchmark. Field order and types follow the ROS 2 IDL; fixed
//! arrays are serde tuples (no length), sequences carry a length.

#![allow(dead_code)]

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    pub linear: [f64; 3],
    pub angular: [f64; 3],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Odometry {
    pub header: Header,
    pub child_frame_id: String,
    pub position: [f64; 3],
    pub orientation: [f64; 4],
    pub pose_covariance: [[f64; 6]; 6],
    pub twist: Twist,
    pub twist_covariance: [[f64; 6]; 6],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LaserScan {
    pub header: Header,
    pub angle_min: f32,
    pub angle_max: f32,
    pub angle_increment: f32,
    pub time_increment: f32,
    pub scan_time: f32,
    pub range_min: f32,
    pub range_max: f32,
    pub ranges: Vec<f32>,
    pub intensities: Vec<f32>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OccupancyGrid {
    pub header: Header,
    pub map_load_time: Time,
    pub resolution: f32,
    pub width: u32,
    pub height: u32,
    pub origin_position: [f64; 3],
    pub origin_orientation: [f64; 4],
    pub data: Vec<i8>,
}

/// Decodes a ROS 2 payload (its 4-byte CDR_LE header first) with
/// cdr-encoding, which aligns from the byte after the header.
pub fn decode<T: serde::de::DeserializeOwned>(payload: &[u8]) -> Option<T> {
    if payload.len() < 4 || payload[..2] != [0, 1] {
        return None;
    }
    cdr_encoding::from_bytes::<T, byteorder::LittleEndian>(&payload[4..])
        .ok()
        .map(|(v, _)| v)
}

/// Encodes with cdr-encoding behind the CDR_LE header.
pub fn encode<T: Serialize>(value: &T) -> Vec<u8> {
    let mut out = vec![0, 1, 0, 0];
    out.extend(cdr_encoding::to_vec::<T, byteorder::LittleEndian>(value).unwrap());
    out
}

fn cov(c: &[f64; 36]) -> [[f64; 6]; 6] {
    std::array::from_fn(|i| std::array::from_fn(|j| c[6 * i + j]))
}

/// The serde mirror of the node's `Odometry`.
pub fn odometry(m: &lbcbf_node::msgs::Odometry) -> Odometry {
    Odometry {
        header: header(&m.header),
        child_frame_id: m.child_frame_id.clone(),
        position: m.position,
        orientation: m.orientation,
        pose_covariance: cov(&m.pose_covariance),
        twist: Twist {
            linear: m.twist.linear,
            angular: m.twist.angular,
        },
        twist_covariance: cov(&m.twist_covariance),
    }
}

pub fn header(h: &lbcbf_node::msgs::Header) -> Header {
    Header {
        stamp: Time {
            sec: h.stamp.sec,
            nanosec: h.stamp.nanosec,
        },
        frame_id: h.frame_id.clone(),
    }
}

/// The serde mirror of the node's `LaserScan`.
pub fn laser_scan(m: &lbcbf_node::msgs::LaserScan) -> LaserScan {
    LaserScan {
        header: header(&m.header),
        angle_min: m.angle_min,
        angle_max: m.angle_max,
        angle_increment: m.angle_increment,
        time_increment: m.time_increment,
        scan_time: m.scan_time,
        range_min: m.range_min,
        range_max: m.range_max,
        ranges: m.ranges.clone(),
        intensities: m.intensities.clone(),
    }
}

/// The serde mirror of the node's `OccupancyGridMsg`.
pub fn occupancy_grid(m: &lbcbf_node::msgs::OccupancyGridMsg) -> OccupancyGrid {
    OccupancyGrid {
        header: header(&m.header),
        map_load_time: Time {
            sec: m.map_load_time.sec,
            nanosec: m.map_load_time.nanosec,
        },
        resolution: m.resolution,
        width: m.width,
        height: m.height,
        origin_position: m.origin_position,
        origin_orientation: m.origin_orientation,
        data: m.data.clone(),
    }
}
