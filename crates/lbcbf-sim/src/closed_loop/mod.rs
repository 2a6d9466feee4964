//! The closed loop: plant, reference, filter; continuous or sampled-data.
//!
//! [`simulate`] drives segments between hold (and switching) instants; each
//! mode has its stepper (`continuous.rs`: the filter inside the right-hand
//! side; `sampled.rs`: zero-order hold with delay and lag), and
//! `recorder.rs` turns the accepted steps into the [`Trajectory`].

mod continuous;
mod recorder;
mod sampled;

use std::time::Instant;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use lbcbf_dynamics::{ControlAffine, InputPolytope};
use lbcbf_filter::{Controller, ExtendedClassK, FilterStatus, SwitchingFilter};
use lbcbf_geometry::World;
use lbcbf_lyapunov::Clf;
use lbcbf_validate::{Validate, non_negative, positive};
use nalgebra::{SVector, Vector2};

use crate::error::SimError;
use crate::integrator::{Dopri5, Dopri5Settings};
use crate::trajectory::Trajectory;
use recorder::{Eval, Recorder, Step};
use sampled::SampledStepper;

/// How the filter is connected to the plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LoopMode {
    /// The filter is evaluated inside every right-hand-side call (the paper's
    /// simulations). The reference is sampled and held for `reference_hold`
    /// seconds (`Delta_t`); integration restarts at every hold instant and
    /// every switching instant `k delta_t`. With `delta_t = 0` (the naive
    /// (14)) the active index is re-chosen after every accepted integration
    /// step, and with the `MaxH` rule the switching instant is located
    /// inside the step (where the new argmax's `h` reaches the active
    /// one's) and the integration restarts there: the right-hand side
    /// stays smooth within a step, so the solver does not stall in Zeno
    /// chattering, the switching instants do not depend on the step size,
    /// and Theorem 1 holds for these switching instants.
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

/// Gaussian noise on the measured position (the state the filter and the
/// reference see; the plant is not disturbed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionNoise {
    /// Standard deviation per position coordinate \[m\].
    pub std: f64,
    /// The seed of its generator.
    pub seed: u64,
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
    /// Noise on the measured position. Default `None`.
    pub position_noise: Option<PositionNoise>,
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
            position_noise: None,
        }
    }
}

impl Validate for LoopSettings {
    type Error = SimError;

    /// Checks every field against its documented range (called by
    /// [`simulate`]): positive finite periods, a non-negative horizon, delay
    /// and lag, and the integrator's own settings.
    fn validate(&self) -> Result<(), SimError> {
        let period = match self.mode {
            LoopMode::Continuous { reference_hold } => reference_hold,
            LoopMode::SampledData { rate_hz } => 1.0 / rate_hz,
        };
        positive("reference_hold / rate_hz", period)?;
        non_negative("horizon", self.horizon)?;
        non_negative("record_dt", self.record_dt)?;
        non_negative("actuator_lag", self.mismatch.actuator_lag)?;
        non_negative("command_delay", self.mismatch.command_delay)?;
        if let Some(r) = self.goal_radius {
            non_negative("goal_radius", r)?;
        }
        if let Some(p) = self.hook_period {
            positive("hook_period", p)?;
        }
        if let Some(n) = self.position_noise {
            non_negative("position_noise.std", n.std)?;
        }
        self.integrator.validate()
    }
}

/// A hook called every `hook_period` (moving obstacles): it may change the
/// world and the filter's margin map; returns the time it spent updating
/// the map \[ns\], if it did.
/// Its arguments: the time, the robot position, the world, the filter.
pub type Hook<'a, F> =
    dyn FnMut(f64, &Vector2<f64>, &mut World, Option<&mut F>) -> Result<Option<f64>, SimError> + 'a;

/// A zero-mean normal of standard deviation `.0` (Box–Muller).
struct Gaussian(f64);

impl Gaussian {
    fn sample(&self, rng: &mut ChaCha8Rng) -> f64 {
        let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
        let u2: f64 = rng.random::<f64>();
        self.0 * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

fn saturate<const M: usize>(u_set: &InputPolytope<M>, u: &SVector<f64, M>) -> SVector<f64, M> {
    match u_set.bounds() {
        Some((lo, hi)) => SVector::from_fn(|i, _| u[i].clamp(lo[i], hi[i])),
        None => *u,
    }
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
    settings.validate()?;
    let mut hook = hook;
    let mut ode = Dopri5::new(settings.integrator)?;
    let u_set = model.input_set().clone();
    let sampled = matches!(settings.mode, LoopMode::SampledData { .. });
    let mut rec = Recorder::<N, M>::new(
        *model.embedding(),
        u_set.clone(),
        model.equilibrium_input(),
        world.goal(),
        settings.goal_radius,
        settings.record_dt,
        !sampled,
    );
    let mut x = *x0;
    let mut t = 0.0;
    let (tick, delta_t) = match settings.mode {
        LoopMode::Continuous { reference_hold } => (
            reference_hold,
            filter.as_ref().map_or(0.0, |f| f.settings().delta_t),
        ),
        LoopMode::SampledData { rate_hz } => (1.0 / rate_hz, 0.0),
    };
    // the naive (14): the index may change inside a segment
    let naive = delta_t == 0.0 && !sampled;
    let mut stepper = SampledStepper::new(settings.mismatch, model.equilibrium_input(), tick);
    let mut next_hook = 0.0;
    let mut noise = match settings.position_noise {
        Some(n) if n.std > 0.0 => Some((ChaCha8Rng::seed_from_u64(n.seed), Gaussian(n.std))),
        _ => None,
    };
    // allocated once, reused by every segment
    let mut steps: Vec<Step<N, M>> = Vec::new();

    while t < settings.horizon - 1e-12 {
        // moving obstacles
        if let (Some(period), Some(h)) = (settings.hook_period, hook.as_deref_mut())
            && t + 1e-12 >= next_hook
        {
            let p = model.embedding().position_f64(&x);
            if let Some(ns) = h(t, &p, world, filter.as_deref_mut())? {
                rec.traj.map_update_times_ns.push(ns);
            }
            next_hook += period;
        }
        // the segment ends at the next tick (or switching instant)
        let mut t_end = ((t / tick + 1e-9).floor() + 1.0) * tick;
        if !sampled && delta_t > 0.0 {
            t_end = t_end.min(((t / delta_t + 1e-9).floor() + 1.0) * delta_t);
        }
        let t_end = t_end.min(settings.horizon);
        // what the controller measures
        let x_meas = match noise.as_mut() {
            Some((rng, normal)) => measured(model, &x, rng, normal),
            None => x,
        };
        let u_ref = reference.control(t, &x_meas);
        // the filter at the segment start (its clock decides switching)
        let start_eval = match filter.as_deref_mut() {
            Some(f) => Some(filter_step(f, t, &x_meas, &u_ref, sampled, &mut rec.traj)?),
            None => None,
        };
        let frozen = filter.as_deref();
        let h_max = |y: &SVector<f64, N>| {
            frozen
                .and_then(|f| f.h_max(y).ok())
                .map_or(f64::NAN, |a| a.h)
        };
        if rec.traj.samples.is_empty() {
            let e0 = start_eval.unwrap_or(Eval::unfiltered(saturate(&u_set, &u_ref)));
            rec.sample(world, t, &x, &u_ref, &e0, h_max(&x));
        }
        steps.clear();
        x = if sampled {
            let cmd = start_eval.map_or(saturate(&u_set, &u_ref), |e| e.u);
            let start = start_eval.unwrap_or(Eval::unfiltered(cmd));
            rec.command(&cmd);
            stepper.advance(&mut ode, model, t, t_end, &x, cmd, start, &mut steps)?
        } else {
            // the active index: fixed for delta_t > 0, re-selected after
            // every accepted step for delta_t = 0
            let j0 = start_eval.map_or(0, |e| e.index);
            continuous::advance(
                &mut ode,
                model,
                frozen,
                naive,
                j0,
                &u_ref,
                t,
                t_end,
                &x,
                &mut steps,
                &mut rec.traj.filter_times_ns,
            )?
        };
        rec.segment(world, &u_ref, start_eval.as_ref(), &steps, naive, h_max);
        t = t_end;
        if rec.traj.goal_time.is_some() && settings.goal_radius.is_some() {
            break;
        }
        if settings.stop_on_collision && rec.traj.collision_time.is_some() {
            break;
        }
    }
    let mut traj = rec.traj;
    traj.forced_steps = ode.stats().forced;
    Ok(traj)
}

/// The state the controller measures: `x` with Gaussian noise on the
/// position components.
fn measured<S: ControlAffine<N, M>, const N: usize, const M: usize>(
    model: &S,
    x: &SVector<f64, N>,
    rng: &mut ChaCha8Rng,
    normal: &Gaussian,
) -> SVector<f64, N> {
    let mut y = *x;
    for &i in model.embedding().indices() {
        y[i] += normal.sample(rng);
    }
    y
}

/// One filter step at a segment start, counted in `traj` (its time, a
/// switch, a sampled-data step and whether it was guaranteed).
fn filter_step<S, C, A, const N: usize, const M: usize>(
    f: &mut SwitchingFilter<S, C, N, M, A>,
    t: f64,
    x_meas: &SVector<f64, N>,
    u_ref: &SVector<f64, M>,
    sampled: bool,
    traj: &mut Trajectory,
) -> Result<Eval<M>, SimError>
where
    S: ControlAffine<N, M>,
    C: Clf<N>,
    A: ExtendedClassK,
{
    let t0 = Instant::now();
    let out = f.step(t, x_meas, u_ref)?;
    traj.filter_times_ns.push(t0.elapsed().as_nanos() as f64);
    if out.switched {
        traj.switches += 1;
    }
    if sampled {
        traj.filter_steps += 1;
        traj.guaranteed_steps += usize::from(out.guaranteed);
    }
    Ok(Eval {
        u: out.u,
        h_active: out.h_active,
        q: out.q,
        index: out.index,
        fallback: out.status == FilterStatus::Fallback,
    })
}
