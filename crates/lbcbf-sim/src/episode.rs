//! Seeded random closed-loop episodes: random worlds of a scenario family,
//! random starts in `C`, aggressive random references. The invariance
//! property tests and `cargo xtask campaign` are built on these.

use lbcbf_dynamics::ControlAffine;
use lbcbf_filter::{
    Controller, FilterBuilder, FilterError, FilterSettings, LinearAlpha, Selection,
    SwitchingFilter, TimingSettings,
};
use lbcbf_geometry::{RandomDiskWorld, RandomGridWorld, World};
use lbcbf_grid::{ArgmaxIndex, MarginMap, MarginSettings};
use lbcbf_lyapunov::Clf;
use nalgebra::SVector;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::closed_loop::{Hook, LoopMode, LoopSettings, Mismatch, simulate};
use crate::error::SimError;
use crate::integrator::Dopri5Settings;
use crate::metrics::Metrics;
use crate::scenario::{FamilySettings, HardwareTiming, ObstacleMotion};

/// A scenario family of random episodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Family {
    /// Planar multirotor in random 20 m grid worlds.
    Multirotor,
    /// Cart-pole on the track.
    CartPole,
    /// Rover (simulation parameters) in random 10 m grid worlds.
    Rover,
    /// Rover (hardware parameters) among 5 random disks.
    RoverHw,
}

impl Family {
    /// Parses `multirotor`, `cartpole`, `rover`, `rover-hw`.
    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "multirotor" => Some(Self::Multirotor),
            "cartpole" => Some(Self::CartPole),
            "rover" => Some(Self::Rover),
            "rover-hw" => Some(Self::RoverHw),
            _ => None,
        }
    }
}

/// Settings of one random episode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeSettings {
    /// Simulated horizon \[s\]. Default `3`.
    pub horizon: f64,
    /// The switching interval `delta_t` \[s\]. Default `0`.
    pub delta_t: f64,
    /// The selection rule. Default `MaxH`.
    pub selection: Selection,
    /// Integrator tolerances (tight). Default `rtol = 1e-9`, `atol = 1e-11`.
    pub integrator: Dopri5Settings,
    /// rover-hw: the timing `[rate Hz, delay s, lag s]` of every episode
    /// instead of the draw. Default `None` (drawn: [`EpisodeResult::timing`]).
    pub timing: Option<[f64; 3]>,
    /// rover-hw: the obstacles' speed bound the filter is told \[m/s\]
    /// (its obstacles move as in the scenario, [`ObstacleMotion`]).
    /// Default: [`HardwareTiming`]'s, the obstacles' true bound (`0`: untold).
    pub obstacle_speed: f64,
}

impl Default for EpisodeSettings {
    fn default() -> Self {
        Self {
            horizon: 3.0,
            delta_t: 0.0,
            selection: Selection::MaxH,
            integrator: Dopri5Settings {
                rtol: 1e-9,
                atol: 1e-11,
                h_max: 0.01,
                h_floor: 1e-5,
                ..Default::default()
            },
            timing: None,
            obstacle_speed: HardwareTiming::default().obstacle_speed,
        }
    }
}

/// What one episode did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EpisodeResult {
    /// The family.
    pub family: Family,
    /// The seed.
    pub seed: u64,
    /// `h(x0)`.
    pub h0: f64,
    /// The metrics of the filtered run; `None` when the filter refused the
    /// start ([`EpisodeResult::refused`]).
    pub metrics: Option<Metrics>,
    /// Why the filter refused the start, if it did: a start inside `C`
    /// that no input can keep there once the delay and lag have acted
    /// (`FilterError::StartNotViable`). Not run, counted apart.
    pub refused: Option<String>,
    /// rover-hw: the drawn timing `[rate Hz, delay s, lag s]` (the filter
    /// is told it); `None` for the continuous-time families.
    pub timing: Option<[f64; 3]>,
    /// Whether the guarantee covers `h >= 0` in this episode
    /// (`docs/method.md`): no actuator lag, and obstacles that either stay
    /// or move no faster than the speed bound the filter is told.
    pub covered: bool,
}

/// The rover-hw episodes' timing: the rate from {50, 100, 200} Hz, the
/// command delay uniform in [0, 40] ms and the actuator lag in [0, 100] ms;
/// one draw in four is a corner of that box instead (the rate 50 or 200
/// Hz, each of delay and lag at its least or largest), so that the worst
/// corner, the fastest rate with the longest delay and lag, is met on
/// purpose, in one episode of 32.
fn draw_timing(rng: &mut ChaCha8Rng) -> [f64; 3] {
    if rng.random_range(0..4) == 0 {
        let corner = rng.random_range(0..8);
        return [
            if corner & 1 == 0 { 50.0 } else { 200.0 },
            if corner & 2 == 0 { 0.0 } else { 0.04 },
            if corner & 4 == 0 { 0.0 } else { 0.1 },
        ];
    }
    let rate = [50.0, 100.0, 200.0][rng.random_range(0..3)];
    [
        rate,
        rng.random_range(0.0..=0.04),
        rng.random_range(0.0..=0.1),
    ]
}

/// A seeded aggressive reference: full-bound inputs in random directions,
/// re-drawn at random times.
#[derive(Debug, Clone)]
pub struct RandomBangBang<const M: usize> {
    rng: ChaCha8Rng,
    lo: SVector<f64, M>,
    hi: SVector<f64, M>,
    next: f64,
    current: SVector<f64, M>,
}

impl<const M: usize> RandomBangBang<M> {
    /// Inputs at the corners (and beyond, by 20 %) of `[lo, hi]`.
    pub fn new(lo: SVector<f64, M>, hi: SVector<f64, M>, seed: u64) -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(seed),
            lo,
            hi,
            next: 0.0,
            current: lo,
        }
    }
}

impl<const N: usize, const M: usize> Controller<N, M> for RandomBangBang<M> {
    fn control(&mut self, t: f64, _x: &SVector<f64, N>) -> SVector<f64, M> {
        if t >= self.next {
            let (lo, hi) = (self.lo, self.hi);
            self.current = SVector::from_fn(|i, _| {
                let span = hi[i] - lo[i];
                if self.rng.random::<bool>() {
                    hi[i] + 0.2 * span
                } else {
                    lo[i] - 0.2 * span
                }
            });
            self.next = t + self.rng.random_range(0.1..0.8);
        }
        self.current
    }
}

impl Family {
    /// The family's Table I values.
    pub fn settings(&self) -> FamilySettings {
        match self {
            Family::Multirotor => FamilySettings::MULTIROTOR,
            Family::CartPole => FamilySettings::CARTPOLE,
            Family::Rover => FamilySettings::ROVER,
            Family::RoverHw => FamilySettings::ROVER_HW,
        }
    }
}

/// The obstacles' motion of an episode: the hook that moves them and the
/// motion it plays (its update period, the obstacles' true speed bound).
type Moving<'a, F> = Option<(&'a mut Hook<'a, F>, ObstacleMotion)>;

#[allow(clippy::too_many_arguments)]
fn run<S, C, const N: usize, const M: usize>(
    family: Family,
    seed: u64,
    model: S,
    clf: C,
    world: World,
    settings: &EpisodeSettings,
    moving: Moving<'_, SwitchingFilter<S, C, N, M, LinearAlpha>>,
) -> Result<EpisodeResult, SimError>
where
    S: ControlAffine<N, M> + Clone,
    C: Clf<N> + Clone,
{
    let fam = family.settings();
    let d = fam.episode_grid;
    // static worlds: the hull index; moving obstacles: the family's (the
    // branch and bound, cheap to update)
    let margin = if moving.is_some() {
        fam.margin()
    } else {
        MarginSettings {
            argmax_index: ArgmaxIndex::Hull,
            ..fam.margin()
        }
    };
    let map = MarginMap::build(&world, &clf, d, margin)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    // rover-hw: a random hardware timing (or the one given), told to the filter
    let timing = (family == Family::RoverHw).then(|| {
        // drawn even when given: the start that follows stays the same
        let drawn = draw_timing(&mut rng);
        settings.timing.unwrap_or(drawn)
    });
    let hardware = timing.map(|[rate_hz, d, l]| {
        let truth = Mismatch {
            command_delay: d,
            actuator_lag: l,
        };
        HardwareTiming {
            rate_hz,
            truth,
            told: Some(truth),
            obstacle_speed: settings.obstacle_speed,
            ..Default::default()
        }
    });
    let filter_timing = hardware.map_or(TimingSettings::CONTINUOUS, |h| h.filter_timing());
    // with a delay the first command takes effect at t = delay: the start
    // must still be in C after coasting on u_eq until then
    let coast = hardware
        .map(|_| lbcbf_filter::Predictor::<M>::new(filter_timing, model.equilibrium_input()))
        .transpose()?;
    let (x0, h0) = random_start(&model, &clf, &map, coast.as_ref(), d, &mut rng)?;
    let (lo, hi) = model
        .input_set()
        .bounds()
        .map(|(l, h)| (*l, *h))
        .unwrap_or((SVector::repeat(-1.0), SVector::repeat(1.0)));
    let mut reference = RandomBangBang::new(lo, hi, seed.wrapping_mul(31).wrapping_add(7));
    let fs = FilterSettings {
        alpha: LinearAlpha { gamma: fam.gamma },
        delta_t: settings.delta_t,
        selection: settings.selection,
        timing: filter_timing,
        obstacle_speed: hardware.map_or(0.0, |h| h.obstacle_speed),
        // the obstacles are observed at every mocap update
        map_interval: moving
            .as_ref()
            .map_or(0.0, |(_, motion)| motion.update_period),
        ..Default::default()
    };
    let mut filter = FilterBuilder::new(model.clone(), clf)
        .settings(fs)
        .build_on_map(map)?;
    let mut w = world;
    let lag_free = timing.is_none_or(|t| t[2] == 0.0);
    let (hook, hook_period, covered) = match moving {
        Some((hook, motion)) => (
            Some(hook),
            Some(motion.update_period),
            lag_free && fs.obstacle_speed >= motion.max_speed,
        ),
        None => (None, None, lag_free),
    };
    let ls = LoopSettings {
        hook_period,
        ..loop_settings(hardware, settings)
    };
    let (metrics, refused) = match simulate(
        &model,
        Some(&mut filter),
        &mut reference,
        &mut w,
        &x0,
        &ls,
        hook,
    ) {
        Ok(traj) => (Some(Metrics::of(&traj, 0.0)), None),
        // starts the filter refuses: none that no input keeps in C, none
        // that the obstacles' motion before the first command acts takes
        // out of C (a told speed bound)
        Err(SimError::Filter(
            e @ (FilterError::StartNotViable { .. } | FilterError::StartOutsideSafeSet { .. }),
        )) => (None, Some(e.to_string())),
        Err(e) => return Err(e),
    };
    Ok(EpisodeResult {
        family,
        seed,
        h0,
        metrics,
        refused,
        timing,
        covered,
    })
}

/// A random start in `C`: a random kept point, perturbed, with
/// `h(x0) >= 0` (and, with a delay, still in `C` after coasting on `u_eq`
/// until the first command acts); after 100 draws, the first kept point.
/// Returns the start and its `h`.
fn random_start<S, C, const N: usize, const M: usize>(
    model: &S,
    clf: &C,
    map: &MarginMap,
    coast: Option<&lbcbf_filter::Predictor<M>>,
    d: f64,
    rng: &mut ChaCha8Rng,
) -> Result<(SVector<f64, N>, f64), SimError>
where
    S: ControlAffine<N, M>,
    C: Clf<N>,
{
    let safe_after_coast = |x: &SVector<f64, N>| -> Result<bool, SimError> {
        Ok(match coast {
            Some(p) => {
                let (xp, _) = p.predict(model, 0.0, x);
                map.argmax(clf, &xp, None)?.h >= 0.0
            }
            None => true,
        })
    };
    let kept = map.kept_indices();
    let emb = *model.embedding();
    for _ in 0..100 {
        let k = kept[rng.random_range(0..kept.len())];
        let q = map.q(k);
        let mut x = emb.embed::<N>(&q);
        for i in 0..N {
            if !emb.indices().contains(&i) {
                x[i] += rng.random_range(-0.3..0.3);
            } else {
                x[i] += rng.random_range(-0.5 * d..0.5 * d);
            }
        }
        let h = map.argmax(clf, &x, None)?.h;
        if h >= 0.0 && safe_after_coast(&x)? {
            return Ok((x, h));
        }
    }
    let x0 = emb.embed::<N>(&map.q(kept[0]));
    let h0 = map.argmax(clf, &x0, None)?.h;
    Ok((x0, h0))
}

/// The episode's loop: sampled data at the drawn rate with the drawn
/// timing (no forced acceptance: smooth between ticks), else continuous
/// with a 0.05 s reference hold; stops at a collision.
fn loop_settings(hardware: Option<HardwareTiming>, settings: &EpisodeSettings) -> LoopSettings {
    LoopSettings {
        mode: match hardware {
            Some(h) => LoopMode::SampledData { rate_hz: h.rate_hz },
            None => LoopMode::Continuous {
                reference_hold: 0.05,
            },
        },
        mismatch: hardware.map_or(Mismatch::default(), |h| h.truth),
        horizon: settings.horizon,
        integrator: if hardware.is_some() {
            Dopri5Settings {
                h_floor: 0.0,
                ..settings.integrator
            }
        } else {
            settings.integrator
        },
        record_dt: 0.0,
        stop_on_collision: true,
        ..Default::default()
    }
}

/// Runs the random episode `seed` of `family`.
pub fn random_episode(
    family: Family,
    seed: u64,
    settings: &EpisodeSettings,
) -> Result<EpisodeResult, SimError> {
    use crate::scenario as sc;
    match family {
        Family::Multirotor => {
            let (m, clf, _) = sc::multirotor_model()?;
            let world = RandomGridWorld::multirotor().generate(seed)?;
            run(family, seed, m, clf, world, settings, None)
        }
        Family::CartPole => {
            let (m, clf, _) = sc::cartpole_model()?;
            run(family, seed, m, clf, sc::cartpole_track()?, settings, None)
        }
        Family::Rover => {
            let (m, clf) = sc::rover_model()?;
            let world = RandomGridWorld::rover().generate(seed)?;
            run(family, seed, m, clf, world, settings, None)
        }
        Family::RoverHw => {
            let (m, clf) = sc::rover_hw_model()?;
            let world = RandomDiskWorld::default().generate(seed)?;
            // its obstacles move as in the scenario
            let motion = sc::ObstacleMotion::default();
            let mut hook = motion.hook(&world);
            let moving: Moving<'_, sc::RoverHwFilter> = Some((&mut hook, motion));
            run(family, seed, m, clf, world, settings, moving)
        }
    }
}
