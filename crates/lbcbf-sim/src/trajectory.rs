//! Recorded closed-loop trajectories.

use serde::Serialize;

/// One recorded instant of a closed loop.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sample {
    /// Time \[s\].
    pub t: f64,
    /// The state `x`.
    pub x: Vec<f64>,
    /// The reference input `u_ref`.
    pub u_ref: Vec<f64>,
    /// The applied input `u`.
    pub u: Vec<f64>,
    /// `h_j(x)` of the active index (`NaN` for unfiltered runs).
    pub h_active: f64,
    /// `h(x) = max_q h_q(x)` (exact argmax; `NaN` for unfiltered runs).
    pub h_max: f64,
    /// The active grid point `q_j` (`NaN` for unfiltered runs).
    pub q_active: [f64; 2],
    /// Clearance of the robot disk (parry ground truth; `<= 0`: collision).
    pub clearance: f64,
}

/// A recorded run and its counters.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct Trajectory {
    /// The samples, in time order.
    pub samples: Vec<Sample>,
    /// Wall-clock time of every filter evaluation \[ns\].
    pub filter_times_ns: Vec<f64>,
    /// Wall-clock time of every margin-map update \[ns\] (moving obstacles).
    pub map_update_times_ns: Vec<f64>,
    /// Number of switches of the active index.
    pub switches: usize,
    /// Filter evaluations that used the infeasible-QP fallback.
    pub fallbacks: usize,
    /// Filter evaluations whose input was outside `U` (must be zero).
    pub input_violations: usize,
    /// Time of the first collision, if any.
    pub collision_time: Option<f64>,
    /// Time the goal was reached, if it was.
    pub goal_time: Option<f64>,
    /// Integrator steps accepted.
    pub steps: usize,
    /// Integrator steps accepted by force (sliding modes).
    pub forced_steps: usize,
    /// `min h` over the continuous trajectory: every accepted integrator
    /// step and three cubic-Hermite points between consecutive ones
    /// (`inf` until a step was taken; `NaN` entries, unfiltered runs, are
    /// skipped).
    pub dense_min_h: f64,
    /// Time with `h < 0` on the same dense points \[s\].
    pub dense_time_h_negative: f64,
    /// The commands as the actuator received them, one per controller
    /// tick (sampled data) or per recorded sample (continuous time): their
    /// total variation `sum_k |u_k - u_(k-1)|_1`.
    pub input_variation: f64,
    /// Per input component: sign changes of `u_k - u_eq` along the same
    /// sequence (a limit cycle around `u_eq` shows here).
    pub sign_changes: Vec<usize>,
    /// Sampled data: the filter steps whose guarantee held over the next
    /// hold (`FilterOutput::guaranteed`), of `filter_steps`.
    pub guaranteed_steps: usize,
    /// Sampled data: the filter steps (controller ticks).
    pub filter_steps: usize,
}

impl Trajectory {
    /// The largest distance between this run's and `other`'s positions
    /// (state components `ix`, `iy`) at the times both recorded (within
    /// 1e-9 s; in continuous time the reference-hold instants, where every
    /// run ends a segment), and how many such times there were.
    pub fn largest_position_gap(
        &self,
        other: &Trajectory,
        (ix, iy): (usize, usize),
    ) -> (f64, usize) {
        let mut worst: f64 = 0.0;
        let mut shared = 0;
        let mut j = 0;
        for s in &self.samples {
            while j < other.samples.len() && other.samples[j].t < s.t - 1e-9 {
                j += 1;
            }
            let Some(r) = other.samples.get(j) else {
                break;
            };
            if (r.t - s.t).abs() <= 1e-9
                && let (Some(ax), Some(ay), Some(bx), Some(by)) =
                    (s.x.get(ix), s.x.get(iy), r.x.get(ix), r.x.get(iy))
            {
                worst = worst.max((ax - bx).hypot(ay - by));
                shared += 1;
            }
        }
        (worst, shared)
    }
}
