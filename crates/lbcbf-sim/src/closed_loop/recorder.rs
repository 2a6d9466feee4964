//! The recorder: samples, collision and goal times, and the counters of a
//! run (fallbacks, inputs outside `U`, switches, integrator steps).

use lbcbf_dynamics::{Embedding, InputPolytope};
use lbcbf_geometry::World;
use nalgebra::{SVector, Vector2};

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

/// One accepted integration step of a segment: time, state, evaluation.
pub(super) type Step<const N: usize, const M: usize> = (f64, SVector<f64, N>, Eval<M>);

/// Builds the [`Trajectory`] of a run.
pub(super) struct Recorder<const M: usize> {
    pub traj: Trajectory,
    emb: Embedding,
    u_set: InputPolytope<M>,
    goal: Option<Vector2<f64>>,
    goal_radius: Option<f64>,
    record_dt: f64,
    last_record: f64,
    last_index: Option<usize>,
}

impl<const M: usize> Recorder<M> {
    pub fn new(
        emb: Embedding,
        u_set: InputPolytope<M>,
        goal: Option<Vector2<f64>>,
        goal_radius: Option<f64>,
        record_dt: f64,
    ) -> Self {
        Self {
            traj: Trajectory::default(),
            emb,
            u_set,
            goal,
            goal_radius,
            record_dt,
            last_record: f64::NEG_INFINITY,
            last_index: None,
        }
    }

    /// Records one sample (and the first collision and goal times).
    pub fn sample<const N: usize>(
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
    pub fn segment<const N: usize>(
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
        for (i, (tt, y, e)) in steps.iter().enumerate() {
            self.count(e);
            if count_switches
                && let Some(prev) = self.last_index
                && e.index != prev
            {
                self.traj.switches += 1;
            }
            self.last_index = Some(e.index);
            if tt - self.last_record >= self.record_dt - 1e-12 || i + 1 == steps.len() {
                self.sample(world, *tt, y, u_ref, e, h_max(y));
                self.last_record = *tt;
            }
        }
    }
}
