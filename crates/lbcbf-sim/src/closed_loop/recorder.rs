//! The recorder: samples, collision and goal times, and the counters of a
//! run (fallbacks, inputs outside `U`, switches, integrator steps).

use lbcbf_dynamics::{Embedding, InputPolytope};
use lbcbf_geometry::World;
use nalgebra::{SVector, Vector2};

use crate::integrator::hermite;
use crate::trajectory::{Sample, Trajectory};

/// What the loop needs to know about a filter evaluation.
#[derive(Debug, Clone, Copy)]
pub(super) struct Eval<const M: usize> {
    pub u: SVector<f64, M>,
    pub h_active: f64,
    pub q: Vector2<f64>,
    pub index: usize,
    pub fallback: bool,
}

impl<const M: usize> Eval<M> {
    /// An evaluation without a filter: the input `u`, no CBF.
    pub fn unfiltered(u: SVector<f64, M>) -> Self {
        Self {
            u,
            h_active: f64::NAN,
            q: Vector2::repeat(f64::NAN),
            index: usize::MAX,
            fallback: false,
        }
    }
}

/// One accepted integration step of a segment: time, state, evaluation,
/// and the derivatives the step used at its start and end (the
/// integrator's own, for the dense check).
pub(super) type Step<const N: usize, const M: usize> =
    (f64, SVector<f64, N>, Eval<M>, [SVector<f64, N>; 2]);

/// Builds the [`Trajectory`] of a run.
pub(super) struct Recorder<const N: usize, const M: usize> {
    pub traj: Trajectory,
    emb: Embedding,
    u_set: InputPolytope<M>,
    goal: Option<Vector2<f64>>,
    goal_radius: Option<f64>,
    record_dt: f64,
    last_record: f64,
    last_index: Option<usize>,
    /// The last accepted step `(t, x, h)`, for the dense check.
    prev: Option<(f64, SVector<f64, N>, f64)>,
    /// The input the sign changes are counted around.
    u_eq: SVector<f64, M>,
    last_command: Option<SVector<f64, M>>,
    /// Continuous time: the commands are the recorded samples' inputs.
    commands_from_samples: bool,
}

/// The interior points of the dense check between two accepted steps.
const DENSE_POINTS: [f64; 3] = [0.25, 0.5, 0.75];

impl<const N: usize, const M: usize> Recorder<N, M> {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        emb: Embedding,
        u_set: InputPolytope<M>,
        u_eq: SVector<f64, M>,
        goal: Option<Vector2<f64>>,
        goal_radius: Option<f64>,
        record_dt: f64,
        commands_from_samples: bool,
    ) -> Self {
        Self {
            traj: Trajectory {
                dense_min_h: f64::INFINITY,
                sign_changes: vec![0; M],
                ..Default::default()
            },
            emb,
            u_set,
            goal,
            goal_radius,
            record_dt,
            last_record: f64::NEG_INFINITY,
            last_index: None,
            prev: None,
            u_eq,
            last_command: None,
            commands_from_samples,
        }
    }

    /// One command as the actuator receives it: its variation from the
    /// previous one and the sign changes of `u - u_eq`.
    pub fn command(&mut self, u: &SVector<f64, M>) {
        if let Some(p) = self.last_command {
            self.traj.input_variation += (u - p).abs().sum();
            for j in 0..M {
                let (a, b) = (p[j] - self.u_eq[j], u[j] - self.u_eq[j]);
                if (a > 1e-12 && b < -1e-12) || (a < -1e-12 && b > 1e-12) {
                    self.traj.sign_changes[j] += 1;
                }
            }
        }
        // a zero (within 1e-12) keeps the previous sign
        let keep = self.last_command.unwrap_or(*u);
        self.last_command = Some(SVector::from_fn(|j, _| {
            if (u[j] - self.u_eq[j]).abs() <= 1e-12 {
                keep[j]
            } else {
                u[j]
            }
        }));
    }

    /// The dense check at one accepted step ending at `(t, x)` with the
    /// derivatives `[d0, xdot]` it used at its ends: `h` there and at the
    /// cubic-Hermite points between it and the previous step.
    fn dense(
        &mut self,
        t: f64,
        x: &SVector<f64, N>,
        [d0, xdot]: &[SVector<f64, N>; 2],
        h_max: &impl Fn(&SVector<f64, N>) -> f64,
    ) {
        let h1 = h_max(x);
        if let Some((t0, x0, h0)) = self.prev {
            let dt = t - t0;
            let mut last = (0.0, h0);
            for s in DENSE_POINTS.into_iter().chain([1.0]) {
                let h = if s == 1.0 {
                    h1
                } else {
                    h_max(&hermite(&x0, d0, x, xdot, dt, s))
                };
                if !h.is_nan() {
                    self.traj.dense_min_h = self.traj.dense_min_h.min(h);
                    if h < 0.0 {
                        self.traj.dense_time_h_negative += (s - last.0) * dt;
                    }
                }
                last = (s, h);
            }
        } else if !h1.is_nan() {
            self.traj.dense_min_h = self.traj.dense_min_h.min(h1);
        }
        self.prev = Some((t, *x, h1));
    }

    /// Records one sample (and the first collision and goal times).
    pub fn sample(
        &mut self,
        world: &World,
        t: f64,
        x: &SVector<f64, N>,
        u_ref: &SVector<f64, M>,
        e: &Eval<M>,
        h_max: f64,
    ) {
        let traj = &mut self.traj;
        let p = self.emb.position_f64(x);
        let clearance = world.clearance(&p);
        if clearance <= 0.0 && traj.collision_time.is_none() {
            traj.collision_time = Some(t);
        }
        if let (Some(g), Some(r)) = (self.goal, self.goal_radius)
            && (p - g).norm() <= r
            && traj.goal_time.is_none()
        {
            traj.goal_time = Some(t);
        }
        traj.samples.push(Sample {
            t,
            x: x.iter().copied().collect(),
            u_ref: u_ref.iter().copied().collect(),
            u: e.u.iter().copied().collect(),
            h_active: e.h_active,
            h_max,
            q_active: [e.q.x, e.q.y],
            clearance,
        });
    }

    /// Counts a fallback and an input outside `U`.
    fn count(&mut self, e: &Eval<M>) {
        if e.fallback {
            self.traj.fallbacks += 1;
        }
        if !self.u_set.contains(&e.u, 1e-12) {
            self.traj.input_violations += 1;
        }
    }

    /// Takes in one segment: the evaluation at its start, its accepted
    /// steps (recorded at most every `record_dt`, and its last one), with
    /// `h_max` evaluated for the recorded ones. `count_switches`: the index
    /// may change inside the segment (the naive (14)).
    #[allow(clippy::too_many_arguments)]
    pub fn segment(
        &mut self,
        world: &World,
        u_ref: &SVector<f64, M>,
        start: Option<&Eval<M>>,
        steps: &[Step<N, M>],
        count_switches: bool,
        h_max: impl Fn(&SVector<f64, N>) -> f64,
    ) {
        if let Some(e) = start {
            self.count(e);
        }
        self.traj.steps += steps.len();
        for (i, (tt, y, e, ends)) in steps.iter().enumerate() {
            self.count(e);
            if count_switches
                && let Some(prev) = self.last_index
                && e.index != prev
            {
                self.traj.switches += 1;
            }
            self.last_index = Some(e.index);
            self.dense(*tt, y, ends, &h_max);
            if tt - self.last_record >= self.record_dt - 1e-12 || i + 1 == steps.len() {
                let h = self.prev.map_or(f64::NAN, |p| p.2);
                self.sample(world, *tt, y, u_ref, e, h);
                self.last_record = *tt;
                if self.commands_from_samples {
                    self.command(&e.u);
                }
            }
        }
    }
}
