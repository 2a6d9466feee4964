//! `diagnostic_msgs`: the status and `/diagnostics`.

use super::{Header, RosMessage};
use crate::cdr::{CdrReader, CdrWriter};
use crate::error::NodeError;

/// `diagnostic_msgs/msg/DiagnosticStatus`: the node's status topic.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct DiagnosticStatus {
    /// `0` OK, `1` WARN, `2` ERROR, `3` STALE.
    pub level: u8,
    /// The component (`lbcbf`).
    pub name: String,
    /// A one-line summary (the reason for a stop).
    pub message: String,
    /// The hardware id (the node's name).
    pub hardware_id: String,
    /// Key-value pairs (`diagnostic_msgs/msg/KeyValue`).
    pub values: Vec<(String, String)>,
}

impl DiagnosticStatus {
    /// The value of `key`, if present.
    pub fn value(&self, key: &str) -> Option<&str> {
        self.values
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
}

impl RosMessage for DiagnosticStatus {
    const TYPE: &'static str = "diagnostic_msgs/msg/DiagnosticStatus";
    fn write(&self, w: &mut CdrWriter) {
        w.u8(self.level);
        w.string(&self.name);
        w.string(&self.message);
        w.string(&self.hardware_id);
        w.u32(u32::try_from(self.values.len()).unwrap_or(u32::MAX));
        for (k, v) in &self.values {
            w.string(k);
            w.string(v);
        }
    }
    fn read(r: &mut CdrReader<'_>) -> Result<Self, NodeError> {
        let level = r.u8()?;
        let name = r.string()?;
        let message = r.string()?;
        let hardware_id = r.string()?;
        // each pair holds at least two 4-byte lengths and two NULs
        let n = r.count(10)?;
        let values = (0..n)
            .map(|_| Ok((r.string()?, r.string()?)))
            .collect::<Result<_, NodeError>>()?;
        Ok(Self {
            level,
            name,
            message,
            hardware_id,
            values,
        })
    }
}

/// `diagnostic_msgs/msg/DiagnosticArray`: what `/diagnostics` carries
/// (diagnostic_aggregator, rqt_robot_monitor and Foxglove read it).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct DiagnosticArray {
    /// The stamp (no frame).
    pub header: Header,
    /// One status per component.
    pub status: Vec<DiagnosticStatus>,
}

impl RosMessage for DiagnosticArray {
    const TYPE: &'static str = "diagnostic_msgs/msg/DiagnosticArray";
    fn write(&self, w: &mut CdrWriter) {
        self.header.write(w);
        w.u32(u32::try_from(self.status.len()).unwrap_or(u32::MAX));
        for s in &self.status {
            s.write(w);
        }
    }
    fn read(r: &mut CdrReader<'_>) -> Result<Self, NodeError> {
        let header = Header::read(r)?;
        // each status holds at least a level, three 4-byte lengths with
        // their NULs and a count
        let n = r.count(20)?;
        let status = (0..n)
            .map(|_| DiagnosticStatus::read(r))
            .collect::<Result<_, NodeError>>()?;
        Ok(Self { header, status })
    }
}
