//! `/diagnostics`: what diagnostic_aggregator, rqt_robot_monitor and
//! Foxglove read. Every `diagnostics_period` the node publishes one
//! `DiagnosticArray` with one status that sums up the ticks since the last
//! one: its level is the worst (ERROR if any tick stopped, WARN if any fell
//! back, OK otherwise: a modified command is the filter at work, not a
//! problem), its values the latest tick's status values and the window's
//! counts, the told timing and the inputs' ages.

use lbcbf_filter::FilterStatus;

use crate::msgs::{DiagnosticArray, DiagnosticStatus, Header, Time};
use crate::safety::{SafetyNode, Tick, Topic};

/// The ticks since the last `/diagnostics`, counted without allocating.
#[derive(Debug, Clone, Default)]
pub struct Diagnostics {
    /// The node time of the window's first tick \[s\].
    since: Option<f64>,
    ticks: u64,
    stops: u64,
    fallbacks: u64,
    modified: u64,
    /// Ticks the filter ran (neither a stop nor idle).
    filtered: u64,
    idle: u64,
    /// The smallest `h_j` of the window's filtered ticks.
    min_h: f64,
    /// The latest stop's tick (its reason is the message when it was the
    /// worst of the window).
    last_stop: Option<u64>,
}

/// Diagnostic levels (`diagnostic_msgs/DiagnosticStatus`).
const OK: u8 = 0;
const WARN: u8 = 1;
const ERROR: u8 = 2;

impl Diagnostics {
    /// An empty window.
    pub fn new() -> Self {
        Self {
            min_h: f64::INFINITY,
            ..Self::default()
        }
    }

    /// Counts the tick at node time `now` \[s\].
    pub fn record(&mut self, tick: &Tick, now: f64) {
        self.since.get_or_insert(now);
        self.ticks += 1;
        if tick.stop.is_some() {
            self.stops += 1;
            self.last_stop = Some(self.ticks);
        }
        self.idle += u64::from(tick.idle);
        self.filtered += u64::from(tick.status.is_some());
        match tick.status {
            Some(FilterStatus::Fallback) => self.fallbacks += 1,
            Some(FilterStatus::Modified) => self.modified += 1,
            _ => {}
        }
        if let Some((_, h, _)) = tick.active {
            self.min_h = self.min_h.min(h);
        }
    }

    /// Whether the window is `period` \[s\] long at `now`.
    pub fn due(&self, now: f64, period: f64) -> bool {
        self.since.is_some_and(|s| now - s >= period)
    }

    /// The window as a `DiagnosticArray` stamped `ros_time` \[s\], from the
    /// node at `now` and the latest tick's status (`latest`, with the
    /// reason of a stop); starts the next window.
    pub fn take(
        &mut self,
        node: &SafetyNode,
        latest: &DiagnosticStatus,
        now: f64,
        ros_time: f64,
    ) -> DiagnosticArray {
        let cfg = node.config();
        let window = self.since.map_or(0.0, |s| now - s).max(f64::MIN_POSITIVE);
        let level = if self.stops > 0 {
            ERROR
        } else if self.fallbacks > 0 {
            WARN
        } else {
            OK
        };
        let message = if latest.level == ERROR || level != ERROR {
            // the latest tick says it (a stop now, or no stop this window)
            match level {
                WARN => format!("{} fallback steps; {}", self.fallbacks, latest.message),
                _ => latest.message.clone(),
            }
        } else {
            format!(
                "{} stops in the last {window:.1} s; now {}",
                self.stops, latest.message
            )
        };
        let rate = |n: u64| format!("{:.3}", n as f64 / window);
        let mut values = latest.values.clone();
        values.extend([
            ("window_s".to_string(), format!("{window:.3}")),
            ("ticks".to_string(), self.ticks.to_string()),
            ("stops".to_string(), self.stops.to_string()),
            ("stops_per_s".to_string(), rate(self.stops)),
            ("fallbacks_per_s".to_string(), rate(self.fallbacks)),
            (
                "modified_fraction".to_string(),
                format!("{:.3}", self.modified as f64 / self.filtered.max(1) as f64),
            ),
            ("idle_ticks".to_string(), self.idle.to_string()),
            (
                "min_h".to_string(),
                if self.min_h.is_finite() {
                    self.min_h.to_string()
                } else {
                    "none".to_string()
                },
            ),
            ("told_rate_hz".to_string(), cfg.rate_hz.to_string()),
            ("told_delay_s".to_string(), cfg.delay.to_string()),
            ("told_lag_s".to_string(), cfg.lag.to_string()),
        ]);
        for topic in Topic::ALL {
            if !cfg.subscribes(topic) {
                continue;
            }
            let age = node
                .input_age(topic, now)
                .map_or("none".to_string(), |a| format!("{:.1}", a * 1e3));
            values.push((format!("age_ms_{}", topic.role()), age));
        }
        *self = Self::new();
        DiagnosticArray {
            header: Header {
                stamp: Time::from_seconds(ros_time),
                frame_id: String::new(),
            },
            status: vec![DiagnosticStatus {
                level,
                name: format!("{}: safety filter", cfg.rmw_zenoh.node_name),
                message,
                hardware_id: latest.hardware_id.clone(),
                values,
            }],
        }
    }
}
