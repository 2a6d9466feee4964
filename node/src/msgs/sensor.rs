//! `sensor_msgs`: range scans.

use super::{Header, RosMessage, finite, invalid};
use crate::cdr::{CdrReader, CdrWriter};
use crate::error::NodeError;

/// `sensor_msgs/msg/LaserScan`: beam `k` points at `angle_min + k
/// angle_increment` in `header.frame_id`.
#[derive(Debug, Clone, PartialEq)]
pub struct LaserScan {
    /// Stamp (the first beam's time) and the scanner's frame.
    pub header: Header,
    /// The first beam's angle \[rad\].
    pub angle_min: f32,
    /// The last beam's angle \[rad\].
    pub angle_max: f32,
    /// The angle between beams \[rad\].
    pub angle_increment: f32,
    /// Time between beams \[s\].
    pub time_increment: f32,
    /// Time between scans \[s\].
    pub scan_time: f32,
    /// Shortest valid range \[m\].
    pub range_min: f32,
    /// Longest valid range \[m\].
    pub range_max: f32,
    /// Ranges \[m\] (outside `[range_min, range_max]`, `inf` or `NaN`: no
    /// return).
    pub ranges: Vec<f32>,
    /// Intensities (may be empty).
    pub intensities: Vec<f32>,
}

impl RosMessage for LaserScan {
    const TYPE: &'static str = "sensor_msgs/msg/LaserScan";
    fn write(&self, w: &mut CdrWriter) {
        self.header.write(w);
        for v in [
            self.angle_min,
            self.angle_max,
            self.angle_increment,
            self.time_increment,
            self.scan_time,
            self.range_min,
            self.range_max,
        ] {
            w.f32(v);
        }
        w.f32_seq(&self.ranges);
        w.f32_seq(&self.intensities);
    }
    fn read(r: &mut CdrReader<'_>) -> Result<Self, NodeError> {
        let m = Self {
            header: Header::read(r)?,
            angle_min: r.f32()?,
            angle_max: r.f32()?,
            angle_increment: r.f32()?,
            time_increment: r.f32()?,
            scan_time: r.f32()?,
            range_min: r.f32()?,
            range_max: r.f32()?,
            ranges: r.f32_seq()?,
            intensities: r.f32_seq()?,
        };
        let t = Self::TYPE;
        let angles = [
            f64::from(m.angle_min),
            f64::from(m.angle_max),
            f64::from(m.angle_increment),
        ];
        finite(t, "angle_min/angle_max/angle_increment", &angles)?;
        if !(m.range_min >= 0.0 && m.range_max > m.range_min && m.range_max.is_finite()) {
            return Err(invalid(
                t,
                "range_min/range_max",
                format!("[{}, {}]", m.range_min, m.range_max),
            ));
        }
        if m.ranges.len() > 1 {
            let span = f64::from(m.angle_increment) * (m.ranges.len() - 1) as f64;
            let expected = f64::from(m.angle_max) - f64::from(m.angle_min);
            if (span - expected).abs() > f64::from(m.angle_increment).abs() + 1e-6 {
                return Err(invalid(
                    t,
                    "ranges",
                    format!(
                        "{} beams of {} rad span {span} rad, angle_max - angle_min = {expected}",
                        m.ranges.len(),
                        m.angle_increment
                    ),
                ));
            }
        }
        Ok(m)
    }
}
