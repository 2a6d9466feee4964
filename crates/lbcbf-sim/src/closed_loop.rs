//! The closed loop: plant, reference, filter; continuous or sampled-data.

use std::time::Instant;

use lbcbf_dynamics::{ControlAffine, InputPolytope};
use lbcbf_filter::{Controller, ExtendedClassK, FilterStatus, SwitchingFilter};
use lbcbf_geometry::World;
use lbcbf_lyapunov::Clf;
use nalgebra::{SVector, Vector2};

use crate::error::SimError;
use crate::integrator::{Dopri5, Dopri5Settings};
use crate::trajectory::{Sample, Trajectory};

/// How the filter is connected to the plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LoopMode {
    /// The filter is evaluated inside every right-hand-side call (the paper's
    /// simulations). The reference is sampled and held for `reference_hold`
    /// seconds (`Delta_t`); integration restarts at every hold instant and
    /// every switching instant `k delta_t`. With `delta_t = 0` (the naive
    /// (14)) the active index is re-chosen after every accepted integration
    /// step (at most `h_max` apart): the right-hand side stays smooth within
    /// a step, so the solver does not stall in Zeno chattering, and
    /// Theorem 1 holds for these switching instants.
    Continuous {
        /// The reference hold `Delta_t` \[s\].
        reference_hold: f64,
    },
    /// A digital controller at `rate_hz` with zero-order hold; the plant is
    /// integrated accurately between ticks (the hardware setting).
    SampledData {
        /// Controller rate \[Hz\].
        rate_hz: f64,
    },
}

/// Model mismatch of the sampled-data loop (hardware effects).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Mismatch {
    /// First-order actuator lag time constant \[s\] (`0`: none). Default `0`.
    pub actuator_lag: f64,
    /// Delay from measurement to actuation \[s\] (`0`: none). Default `0`.
    pub command_delay: f64,
}

/// Settings of a closed-loop run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopSettings {
    /// Continuous or sampled-data.
    pub mode: LoopMode,
    /// The simulated horizon \[s\].
    pub horizon: f64,
    /// The integrator.
    pub integrator: Dopri5Settings,
    /// Minimum spacing of recorded samples \[s\]. Default `0.01`.
    pub record_dt: f64,
    /// Model mismatch (sampled-data only).
    pub mismatch: Mismatch,
    /// Stop when the robot is within `goal_radius` of the world's goal.
    pub goal_radius: Option<f64>,
    /// Stop at the first collision (unfiltered runs). Default `true`.
    pub stop_on_collision: bool,
    /// Call the hook every `hook_period` seconds (moving obstacles).
    pub hook_period: Option<f64>,
}

impl Default for LoopSettings {
    fn default() -> Self {
        Self {
            mode: LoopMode::Continuous {
                reference_hold: 0.1,
            },
            horizon: 10.0,
            integrator: Dopri5Settings::default(),
            record_dt: 0.01,
            mismatch: Mismatch::default(),
            goal_radius: None,
            stop_on_collision: true,
            hook_period: None,
        }
    }
}

/// A hook called every `hook_period` (moving obstacles): it may change the
/// world and the filter's margin map; returns the time it spent updating
/// the map \[ns\], if it did.
/// Its arguments: the time, the robot position, the world, the filter.
pub type Hook<'a, F> =
    dyn FnMut(f64, &Vector2<f64>, &mut World, Option<&mut F>) -> Result<Option<f64>, SimError> + 'a;

fn saturate<const M: usize>(u_set: &InputPolytope<M>, u: &SVector<f64, M>) -> SVector<f64, M> {
    match u_set.bounds() {
        Some((lo, hi)) => SVector::from_fn(|i, _| u[i].clamp(lo[i], hi[i])),
        None => *u,
    }
}

/// What the loop needs to know about a filter evaluation.
#[derive(Debug, Clone, Copy)]
struct Eval<const M: usize> {
    u: SVector<f64, M>,
    h_active: f64,
    q: Vector2<f64>,
    index: usize,
    fallback: bool,
}

/// Runs one closed loop from `x0`. With `filter = None` the reference is
/// applied directly (saturated to `U`: the unfiltered comparison).
#[allow(clippy::too_many_arguments)]
pub fn simulate<S, C, A, K, const N: usize, const M: usize>(
    model: &S,
    mut filter: Option<&mut SwitchingFilter<S, C, N, M, A>>,
    reference: &mut K,
    world: &mut World,
    x0: &SVector<f64, N>,
    settings: &LoopSettings,
    hook: Option<&mut Hook<'_, SwitchingFilter<S, C, N, M, A>>>,
) -> Result<Trajectory, SimError>
where
    S: ControlAffine<N, M>,
    C: Clf<N>,
    A: ExtendedClassK,
    K: Controller<N, M>,
{
    let mut hook = hook;
    let mut traj = Trajectory::default();
    let mut ode = Dopri5::new(settings.integrator)?;
    let u_set = model.input_set().clone();
    let emb = *model.embedding();
    let goal = world.goal();
    let mut x = *x0;
    let mut t = 0.0;
    let (tick, delta_t) = match settings.mode {
        LoopMode::Continuous { reference_hold } => (
            reference_hold,
            filter.as_ref().map_or(0.0, |f| f.settings().delta_t),
        ),
        LoopMode::SampledData { rate_hz } => (1.0 / rate_hz, 0.0),
    };
    if !(tick > 0.0 && tick.is_finite()) {
        return Err(SimError::InvalidSetting {
            name: "reference_hold / rate_hz",
            value: tick,
            expected: "a positive, finite period",
        });
    }
    let sampled = matches!(settings.mode, LoopMode::SampledData { .. });
    let mut next_hook = 0.0;
    let mut last_record = f64::NEG_INFINITY;
    let mut u_prev_cmd = model.equilibrium_input();
    let mut u_applied = u_prev_cmd;
    let mut last_index: Option<usize> = None;

    let record = |traj: &mut Trajectory,
                  world: &World,
                  t: f64,
                  x: &SVector<f64, N>,
                  u_ref: &SVector<f64, M>,
                  e: &Eval<M>,
                  h_max: f64| {
        let p = emb.position_f64(x);
        let clearance = world.clearance(&p);
        if clearance <= 0.0 && traj.collision_time.is_none() {
            traj.collision_time = Some(t);
        }
        if let (Some(g), Some(r)) = (goal, settings.goal_radius)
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
    };

    while t < settings.horizon - 1e-12 {
        // moving obstacles
        if let (Some(period), Some(h)) = (settings.hook_period, hook.as_deref_mut())
            && t + 1e-12 >= next_hook
        {
            let p = emb.position_f64(&x);
            if let Some(ns) = h(t, &p, world, filter.as_deref_mut())? {
                traj.map_update_times_ns.push(ns);
            }
            next_hook += period;
        }
        let t_end = {
            let mut te = ((t / tick + 1e-9).floor() + 1.0) * tick;
            if !sampled && delta_t > 0.0 {
                te = te.min(((t / delta_t + 1e-9).floor() + 1.0) * delta_t);
            }
            te.min(settings.horizon)
        };
        let u_ref = reference.control(t, &x);
        // the filter at the segment start (its clock decides switching)
        let start_eval = match filter.as_deref_mut() {
            Some(f) => {
                let t0 = Instant::now();
                let out = f.step(t, &x, &u_ref)?;
                traj.filter_times_ns.push(t0.elapsed().as_nanos() as f64);
                if out.switched {
                    traj.switches += 1;
                }
                Some(Eval {
                    u: out.u,
                    h_active: out.h_active,
                    q: out.q,
                    index: out.index,
                    fallback: out.status == FilterStatus::Fallback,
                })
            }
            None => None,
        };
        let fixed_j = start_eval.map(|e| e.index);
        let frozen = filter.as_deref();
        if traj.samples.is_empty() {
            let e0 = start_eval.unwrap_or(Eval {
                u: saturate(&u_set, &u_ref),
                h_active: f64::NAN,
                q: Vector2::repeat(f64::NAN),
                index: usize::MAX,
                fallback: false,
            });
            let h0 = frozen
                .and_then(|f| f.h_max(&x).ok())
                .map_or(f64::NAN, |a| a.h);
            record(&mut traj, world, t, &x, &u_ref, &e0, h0);
        }
        // The active index inside the segment: fixed for delta_t > 0; for
        // delta_t = 0 (the naive (14)) re-selected after every accepted
        // integration step, so the right-hand side is smooth within a step
        // (no Zeno chattering in the solver) and Theorem 1 still applies
        // with these (variable, at most h_max apart) switching instants.
        let naive = delta_t == 0.0 && !sampled;
        let active = std::cell::Cell::new(fixed_j.unwrap_or(0));
        let times = std::cell::RefCell::new(Vec::<f64>::new());
        let eval_at = |y: &SVector<f64, N>, timed: bool| -> Eval<M> {
            match frozen {
                Some(f) => {
                    let t0 = Instant::now();
                    let j = active.get();
                    let out = f.solve_for(y, &u_ref, j);
                    if timed {
                        times.borrow_mut().push(t0.elapsed().as_nanos() as f64);
                    }
                    Eval {
                        u: out.u,
                        h_active: out.h_active,
                        q: out.q,
                        index: j,
                        fallback: out.status == FilterStatus::Fallback,
                    }
                }
                None => Eval {
                    u: saturate(&u_set, &u_ref),
                    h_active: f64::NAN,
                    q: Vector2::repeat(f64::NAN),
                    index: usize::MAX,
                    fallback: false,
                },
            }
        };
        // re-selection after an accepted step (naive mode): returns whether j changed
        let reselect = |y: &SVector<f64, N>| -> bool {
            match frozen {
                Some(f) if naive => {
                    let t0 = Instant::now();
                    let changed = match f.select(y, &u_ref) {
                        Ok((j, _)) if j != active.get() => {
                            active.set(j);
                            true
                        }
                        _ => false,
                    };
                    times.borrow_mut().push(t0.elapsed().as_nanos() as f64);
                    changed
                }
                _ => false,
            }
        };
        let mut recorded: Vec<(f64, SVector<f64, N>, Eval<M>)> = Vec::new();
        if sampled {
            // zero-order hold with delay and lag
            let cmd = start_eval.map_or(saturate(&u_set, &u_ref), |e| e.u);
            let delay = settings.mismatch.command_delay.clamp(0.0, t_end - t);
            let lag = settings.mismatch.actuator_lag;
            let mut seg_t = t;
            for (seg_end, target) in [(t + delay, u_prev_cmd), (t_end, cmd)] {
                if seg_end <= seg_t {
                    continue;
                }
                let ua0 = u_applied;
                let ts = seg_t;
                let applied = move |tt: f64| -> SVector<f64, M> {
                    if lag > 0.0 {
                        target + (ua0 - target) * (-(tt - ts) / lag).exp()
                    } else {
                        target
                    }
                };
                let e0 = start_eval.unwrap_or(Eval {
                    u: cmd,
                    h_active: f64::NAN,
                    q: Vector2::repeat(f64::NAN),
                    index: usize::MAX,
                    fallback: false,
                });
                x = ode.integrate(
                    |tt, y| model.dynamics(y, &applied(tt)),
                    seg_t,
                    seg_end,
                    &x,
                    |tt, y| {
                        recorded.push((
                            tt,
                            *y,
                            Eval {
                                u: applied(tt),
                                ..e0
                            },
                        ));
                        false
                    },
                )?;
                u_applied = applied(seg_end);
                seg_t = seg_end;
            }
            u_prev_cmd = cmd;
        } else {
            x = ode.integrate(
                |_, y| {
                    let e = eval_at(y, true);
                    model.dynamics(y, &e.u)
                },
                t,
                t_end,
                &x,
                |tt, y| {
                    // recorded with the index active during the step
                    recorded.push((tt, *y, eval_at(y, false)));
                    reselect(y)
                },
            )?;
        }
        traj.filter_times_ns.extend(times.into_inner());
        // the segment start itself
        if let Some(e) = start_eval {
            if e.fallback {
                traj.fallbacks += 1;
            }
            if !u_set.contains(&e.u, 1e-12) {
                traj.input_violations += 1;
            }
        }
        traj.steps += recorded.len();
        let n_rec = recorded.len();
        for (i, (tt, y, e)) in recorded.into_iter().enumerate() {
            if e.fallback {
                traj.fallbacks += 1;
            }
            if !u_set.contains(&e.u, 1e-12) {
                traj.input_violations += 1;
            }
            if !sampled
                && let Some(prev) = last_index
                && e.index != prev
                && delta_t == 0.0
            {
                traj.switches += 1;
            }
            last_index = Some(e.index);
            if tt - last_record >= settings.record_dt - 1e-12 || i + 1 == n_rec {
                let h_max = frozen
                    .and_then(|f| f.h_max(&y).ok())
                    .map_or(f64::NAN, |a| a.h);
                record(&mut traj, world, tt, &y, &u_ref, &e, h_max);
                last_record = tt;
            }
        }
        t = t_end;
        if traj.goal_time.is_some() && settings.goal_radius.is_some() {
            break;
        }
        if settings.stop_on_collision && traj.collision_time.is_some() {
            break;
        }
    }
    traj.forced_steps = ode.stats().forced;
    Ok(traj)
}
