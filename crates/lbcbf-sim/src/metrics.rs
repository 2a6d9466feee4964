//! Metrics of a closed-loop run.

use serde::Serialize;

use crate::trajectory::Trajectory;

/// Summary statistics of a set of durations.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct TimeStats {
    /// Number of measurements.
    pub count: usize,
    /// Mean.
    pub mean: f64,
    /// Median.
    pub median: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Maximum.
    pub max: f64,
}

impl TimeStats {
    /// Statistics of `values` scaled by `scale` (e.g. `1e-3` for ns → µs).
    pub fn of(values: &[f64], scale: f64) -> Self {
        if values.is_empty() {
            return Self::default();
        }
        let mut v: Vec<f64> = values.iter().map(|x| x * scale).collect();
        v.sort_by(f64::total_cmp);
        let q = |p: f64| v[((p * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)];
        Self {
            count: v.len(),
            mean: v.iter().sum::<f64>() / v.len() as f64,
            median: q(0.5),
            p99: q(0.99),
            max: v[v.len() - 1],
        }
    }
}

/// What a run achieved (paper Section V and Table II, and more).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    /// `min_t h(x(t))` with `h = max_q h_q` (exact argmax) on the
    /// continuous trajectory: every accepted integrator step and three
    /// cubic-Hermite points between consecutive steps.
    pub min_h: f64,
    /// `min_t h_j(x(t))` of the active index.
    pub min_h_active: f64,
    /// Time spent with `h < 0` \[s\] (on the same dense points).
    pub time_h_negative: f64,
    /// The most negative `h` (`0` if never negative).
    pub most_negative_h: f64,
    /// Whether the robot collided (parry ground truth).
    pub collided: bool,
    /// First collision time.
    pub collision_time: Option<f64>,
    /// Smallest clearance of the robot disk \[m\].
    pub min_clearance: f64,
    /// Inputs outside `U` (must be zero).
    pub input_violations: usize,
    /// Whether the goal was reached.
    pub goal_reached: bool,
    /// When.
    pub goal_time: Option<f64>,
    /// `∫ ||u - u_ref|| dt`.
    pub intervention: f64,
    /// Switches of the active index.
    pub switches: usize,
    /// Infeasible-QP fallbacks.
    pub fallbacks: usize,
    /// Input variation per second: `sum_k |u_k - u_(k-1)|_1 / duration`
    /// over the commands (per controller tick in sampled data, per
    /// recorded sample in continuous time).
    pub input_variation_per_s: f64,
    /// Sign changes of each input component around `u_eq` along the same
    /// sequence.
    pub sign_changes: Vec<usize>,
    /// Sampled data: the fraction of controller ticks whose guarantee held
    /// over the next hold (`NaN` in continuous time).
    pub guaranteed_fraction: f64,
    /// Filter time per call \[µs\].
    pub filter_time_us: TimeStats,
    /// Margin-map update time \[ms\] (moving obstacles).
    pub map_update_ms: TimeStats,
    /// Offline time: the margin-map build \[ms\].
    pub offline_ms: f64,
    /// Simulated duration \[s\].
    pub duration: f64,
    /// Recorded samples.
    pub samples: usize,
    /// Accepted integrator steps.
    pub steps: usize,
    /// Of which accepted by force (sliding modes, see `Dopri5Settings::h_floor`).
    pub forced_steps: usize,
}

impl Metrics {
    /// The metrics of `traj`, with the offline time `offline_ms`.
    pub fn of(traj: &Trajectory, offline_ms: f64) -> Self {
        let s = &traj.samples;
        let min = |f: fn(&crate::Sample) -> f64| {
            s.iter()
                .map(f)
                .filter(|v| !v.is_nan())
                .fold(f64::INFINITY, f64::min)
        };
        let min_h = min(|x| x.h_max).min(traj.dense_min_h);
        // the dense points when there were integrator steps, else the samples
        let mut time_neg = traj.dense_time_h_negative;
        let mut intervention = 0.0;
        for w in s.windows(2) {
            let dt = w[1].t - w[0].t;
            if w[1].h_max < 0.0 && traj.steps == 0 {
                time_neg += dt;
            }
            let du = |x: &crate::Sample| {
                x.u.iter()
                    .zip(&x.u_ref)
                    .map(|(a, b)| (a - b) * (a - b))
                    .sum::<f64>()
                    .sqrt()
            };
            intervention += 0.5 * dt * (du(&w[0]) + du(&w[1]));
        }
        let duration = s.last().map_or(0.0, |x| x.t);
        Self {
            min_h,
            min_h_active: min(|x| x.h_active),
            time_h_negative: time_neg,
            most_negative_h: min_h.min(0.0),
            collided: traj.collision_time.is_some(),
            collision_time: traj.collision_time,
            min_clearance: min(|x| x.clearance),
            input_violations: traj.input_violations,
            goal_reached: traj.goal_time.is_some(),
            goal_time: traj.goal_time,
            intervention,
            switches: traj.switches,
            fallbacks: traj.fallbacks,
            input_variation_per_s: if duration > 0.0 {
                traj.input_variation / duration
            } else {
                0.0
            },
            sign_changes: traj.sign_changes.clone(),
            guaranteed_fraction: if traj.filter_steps > 0 {
                traj.guaranteed_steps as f64 / traj.filter_steps as f64
            } else {
                f64::NAN
            },
            filter_time_us: TimeStats::of(&traj.filter_times_ns, 1e-3),
            map_update_ms: TimeStats::of(&traj.map_update_times_ns, 1e-6),
            offline_ms,
            duration,
            samples: s.len(),
            steps: traj.steps,
            forced_steps: traj.forced_steps,
        }
    }
}
