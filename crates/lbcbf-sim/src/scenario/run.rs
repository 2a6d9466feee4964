//! What a scenario run returns, and the shared runner.

use std::time::Instant;

use lbcbf_dynamics::{ControlAffine, Embedding};
use lbcbf_filter::{
    Controller, Fallback, FilterBuilder, FilterSettings, LinearAlpha, SwitchingFilter,
    TimingSettings,
};
use lbcbf_geometry::World;
use lbcbf_grid::{MarginMap, MarginSettings};
use lbcbf_lyapunov::Clf;
use nalgebra::{SVector, Vector2};
use serde::Serialize;

use super::rover_hw::HardwareTiming;
use crate::closed_loop::{Hook, LoopMode, LoopSettings, simulate};
use crate::error::SimError;
use crate::integrator::Dopri5Settings;
use crate::metrics::Metrics;
use crate::trajectory::Trajectory;

/// The integrator's forced-acceptance floor in the continuous scenarios
/// \[s\] (sliding modes against the boundary of `C`, see
/// `Dopri5Settings::h_floor`).
pub const H_FLOOR: f64 = 1e-4;

/// The scenarios' integrator: `rtol = 1e-8`, `atol = 1e-10`, `h_max = 0.01 s`,
/// the forced-acceptance floor [`H_FLOOR`] (continuous-time loops tighten
/// the tolerances by [`CONTINUOUS_TIGHTENING`]).
pub(crate) fn scenario_integrator() -> Dopri5Settings {
    Dopri5Settings {
        rtol: 1e-8,
        atol: 1e-10,
        h_max: 0.01,
        h_floor: H_FLOOR,
        ..Default::default()
    }
}

/// How much tighter the continuous-time loops integrate than
/// [`scenario_integrator`]: the switching instants are located exactly, so
/// a trajectory that slides along the boundary of `C` (`h -> 0` with no
/// late switch to lift it) keeps its integration error of `h` well under
/// the paper's `epsilon = 1e-6` (multirotor: min h -2e-7 instead of
/// -1.4e-6 on the dense check).
pub(crate) const CONTINUOUS_TIGHTENING: f64 = 0.1;

/// A continuous-mode loop with reference hold `Delta_t`, a horizon and an
/// optional goal radius.
pub(crate) fn continuous_loop(
    opts: &ScenarioOptions,
    reference_hold: f64,
    horizon: f64,
    goal_radius: Option<f64>,
) -> LoopSettings {
    let mut integrator = opts.integrator();
    if opts.sampled_rate_hz.is_none() {
        integrator.rtol *= CONTINUOUS_TIGHTENING;
        integrator.atol *= CONTINUOUS_TIGHTENING;
    }
    LoopSettings {
        mode: match opts.sampled_rate_hz {
            Some(rate_hz) => LoopMode::SampledData { rate_hz },
            None => LoopMode::Continuous { reference_hold },
        },
        horizon,
        integrator,
        goal_radius,
        ..Default::default()
    }
}

/// Options shared by every scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScenarioOptions {
    /// The seed (worlds, operators). Default `0`.
    pub seed: u64,
    /// Short horizons (CI). Default `false`.
    pub quick: bool,
    /// Scales the integrator's `rtol` and `atol` (`0.001`: 1000x tighter).
    /// Default `1`.
    pub tolerance_scale: f64,
    /// The rover hardware timing (`None`: [`HardwareTiming::default`]).
    /// Default `None`.
    pub hardware: Option<HardwareTiming>,
    /// Run the continuous-time scenarios (multirotor, cart-pole, rover)
    /// as a sampled-data loop at this rate \[Hz\] instead (zero-order
    /// hold, no delay; the filter told the period; the rover's also slew
    /// limited by the hardware's [`HardwareTiming::slew`], default
    /// [`super::HARDWARE_SLEW`]). Default `None`.
    pub sampled_rate_hz: Option<f64>,
    /// The rover filters' fallback (rover, rover-hw;
    /// [`lbcbf_filter::FilterSettings::fallback`]; the other models have no
    /// braking input). Default [`Fallback::Ascent`], the paper's.
    pub fallback: Fallback,
}

impl Default for ScenarioOptions {
    fn default() -> Self {
        Self {
            seed: 0,
            quick: false,
            tolerance_scale: 1.0,
            hardware: None,
            sampled_rate_hz: None,
            fallback: Fallback::Ascent,
        }
    }
}

impl ScenarioOptions {
    /// The filter's timing in the continuous-time scenarios: the hold of
    /// [`ScenarioOptions::sampled_rate_hz`], if set.
    pub fn filter_timing(&self) -> TimingSettings {
        self.sampled_rate_hz
            .map_or(TimingSettings::CONTINUOUS, |r| {
                TimingSettings::sampled(r, 0.0, 0.0)
            })
    }

    /// The scenarios' integrator with the tolerances scaled.
    pub(crate) fn integrator(&self) -> Dopri5Settings {
        let base = scenario_integrator();
        Dopri5Settings {
            rtol: base.rtol * self.tolerance_scale,
            atol: base.atol * self.tolerance_scale,
            ..base
        }
    }
}

/// The sets `C_q` at one instant (paper Fig. 9, middle): `h_q(p, v, theta)`
/// over a raster of positions `p` with the robot's `(v, theta)` (or, for
/// the multirotor, its velocities and attitude).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Snapshot {
    /// Time of the snapshot \[s\].
    pub t: f64,
    /// Robot position.
    pub robot: [f64; 2],
    /// The active grid point `q_j`.
    pub q_active: [f64; 2],
    /// Raster extent `[x_min, x_max, y_min, y_max]`.
    pub extent: [f64; 4],
    /// Raster size.
    pub nx: usize,
    /// Raster size.
    pub ny: usize,
    /// `h_{q_j}` at each raster point (row-major, `y` outer).
    pub h_active: Vec<f64>,
    /// `h = max_q h_q` at each raster point.
    pub h_union: Vec<f64>,
}

/// One scenario run: the world, the filtered (and unfiltered) trajectories,
/// the metrics, the settings.
#[derive(Debug, Clone, Serialize)]
pub struct RunOutput {
    /// Run name (`multirotor-1`, `cartpole`, ...).
    pub name: String,
    /// Scenario family (`multirotor`, `cartpole`, `rover`, `rover-hw`).
    pub scenario: String,
    /// The world at the start.
    pub world: World,
    /// The world at the end (obstacles may have moved).
    pub final_world: World,
    /// The filtered run.
    pub filtered: Trajectory,
    /// The same reference without the filter (saturated to `U`).
    pub unfiltered: Option<Trajectory>,
    /// Metrics of the filtered run.
    pub metrics: Metrics,
    /// Metrics of the unfiltered run.
    pub unfiltered_metrics: Option<Metrics>,
    /// State coordinate names.
    pub state_names: Vec<String>,
    /// Input names.
    pub input_names: Vec<String>,
    /// Input bounds (lower).
    pub input_lower: Vec<f64>,
    /// Input bounds (upper).
    pub input_upper: Vec<f64>,
    /// The position coordinates (`n_q` of them).
    pub position_indices: Vec<usize>,
    /// Speed at each filtered sample (for colouring).
    pub speed: Vec<f64>,
    /// Speed at each unfiltered sample.
    pub unfiltered_speed: Vec<f64>,
    /// Kept grid points.
    pub kept_cells: usize,
    /// Grid points.
    pub grid_cells: usize,
    /// The snapshot of the sets `C_q` (2-D scenarios).
    pub snapshot: Option<Snapshot>,
    /// Every parameter of the run.
    pub settings: serde_json::Value,
}

/// Everything a scenario specifies.
pub(crate) struct Parts<S, C, K, const N: usize, const M: usize> {
    pub name: String,
    pub scenario: &'static str,
    pub model: S,
    pub clf: C,
    pub world: World,
    pub d: f64,
    pub margin: MarginSettings,
    pub filter: FilterSettings<LinearAlpha>,
    pub reference: K,
    pub unfiltered_reference: Option<K>,
    pub x0: SVector<f64, N>,
    pub loop_settings: LoopSettings,
    pub state_names: [&'static str; N],
    pub input_names: [&'static str; M],
    pub speed: fn(&[f64]) -> f64,
    pub settings: serde_json::Value,
}

type Filter<S, C, const N: usize, const M: usize> = SwitchingFilter<S, C, N, M, LinearAlpha>;

/// Builds the margin map (timed: the offline phase), runs the filtered and
/// the unfiltered loops, and collects the metrics.
pub(crate) fn run_parts<S, C, K, const N: usize, const M: usize>(
    parts: Parts<S, C, K, N, M>,
    hook: Option<&mut Hook<'_, Filter<S, C, N, M>>>,
) -> Result<RunOutput, SimError>
where
    S: ControlAffine<N, M> + Clone,
    C: Clf<N> + Clone,
    K: Controller<N, M>,
{
    run_parts_with(parts, None, None, hook)
}

/// The clearance of the robot disk at a position, from a source the world
/// does not hold (an occupancy map): it replaces the recorded clearance and
/// the collision time before the metrics are taken.
pub(crate) type Clearance<'a> = &'a dyn Fn(f64, &Vector2<f64>) -> f64;

/// [`run_parts`] with a margin map built elsewhere (`prebuilt`: the map and
/// the time it took \[ms\]) and the clearance measured elsewhere.
pub(crate) fn run_parts_with<S, C, K, const N: usize, const M: usize>(
    parts: Parts<S, C, K, N, M>,
    prebuilt: Option<(MarginMap, f64)>,
    clearance: Option<Clearance<'_>>,
    hook: Option<&mut Hook<'_, Filter<S, C, N, M>>>,
) -> Result<RunOutput, SimError>
where
    S: ControlAffine<N, M> + Clone,
    C: Clf<N> + Clone,
    K: Controller<N, M>,
{
    let Parts {
        name,
        scenario,
        model,
        clf,
        world,
        d,
        margin,
        filter,
        mut reference,
        unfiltered_reference,
        x0,
        loop_settings,
        state_names,
        input_names,
        speed,
        settings,
    } = parts;
    let (map, offline_ms) = match prebuilt {
        Some(built) => built,
        None => {
            let t0 = Instant::now();
            let map = MarginMap::build(&world, &clf, d, margin)?;
            (map, t0.elapsed().as_secs_f64() * 1e3)
        }
    };
    let kept_cells = map.kept();
    let grid_cells = map.grid().len();
    let emb = *model.embedding();
    let x0 = start_on_grid(&map, &emb, x0, d);
    let mut filt = FilterBuilder::new(model.clone(), clf.clone())
        .settings(filter)
        .build_on_map(map)?;
    let mut final_world = world.clone();
    let traj = simulate(
        &model,
        Some(&mut filt),
        &mut reference,
        &mut final_world,
        &x0,
        &loop_settings,
        hook,
    )?;
    let unfiltered = match unfiltered_reference {
        Some(mut r) => {
            let mut w = world.clone();
            Some(simulate::<S, C, LinearAlpha, K, N, M>(
                &model,
                None,
                &mut r,
                &mut w,
                &x0,
                &loop_settings,
                None,
            )?)
        }
        None => None,
    };
    let mut traj = traj;
    if let Some(clear) = clearance {
        recheck_clearance::<N>(&mut traj, &emb, clear);
    }
    let metrics = Metrics::of(&traj, offline_ms);
    let unfiltered_metrics = unfiltered.as_ref().map(|t| Metrics::of(t, 0.0));
    let snapshot = (emb.n_q() == 2)
        .then(|| {
            traj.samples
                .last()
                .map(|s| snapshot_of(&filt, &final_world, s))
        })
        .flatten();
    let (lo, hi) = model
        .input_set()
        .bounds()
        .map(|(l, h)| (l.iter().copied().collect(), h.iter().copied().collect()))
        .unwrap_or_default();
    Ok(RunOutput {
        name,
        scenario: scenario.to_string(),
        world,
        final_world,
        speed: traj.samples.iter().map(|s| speed(&s.x)).collect(),
        unfiltered_speed: unfiltered
            .as_ref()
            .map(|t| t.samples.iter().map(|s| speed(&s.x)).collect())
            .unwrap_or_default(),
        filtered: traj,
        unfiltered,
        metrics,
        unfiltered_metrics,
        state_names: state_names.iter().map(|s| s.to_string()).collect(),
        input_names: input_names.iter().map(|s| s.to_string()).collect(),
        input_lower: lo,
        input_upper: hi,
        position_indices: emb.indices().to_vec(),
        kept_cells,
        grid_cells,
        snapshot,
        settings,
    })
}

/// The kept grid point nearest to the nominal start `x0` (ties: the larger
/// margin), within `2 d`: `x0 = E q` gives `h_q(x0) = W(q) - V(0) > 0`, so
/// the start is in `C`. Without one, `x0` unchanged.
fn start_on_grid<const N: usize>(
    map: &MarginMap,
    emb: &Embedding,
    mut x0: SVector<f64, N>,
    d: f64,
) -> SVector<f64, N> {
    let p0 = emb.position_f64(&x0);
    if let Some(k) = (0..map.grid().len())
        .filter(|&k| map.is_kept(k) && (map.q(k) - p0).norm() <= 2.0 * d)
        .min_by(|&a, &b| {
            let (da, db) = ((map.q(a) - p0).norm(), (map.q(b) - p0).norm());
            if (da - db).abs() < 1e-12 {
                map.w(b).total_cmp(&map.w(a))
            } else {
                da.total_cmp(&db)
            }
        })
    {
        let q = map.q(k);
        for (i, &idx) in emb.indices().iter().enumerate() {
            x0[idx] = q[i];
        }
    }
    x0
}

/// Every sample's clearance from the caller's ground truth (a map's cells,
/// people), and the first collision by it.
fn recheck_clearance<const N: usize>(traj: &mut Trajectory, emb: &Embedding, clear: Clearance<'_>) {
    traj.collision_time = None;
    for smp in &mut traj.samples {
        smp.clearance = clear(
            smp.t,
            &emb.position_f64(&SVector::<f64, N>::from_column_slice(&smp.x)),
        );
        if smp.clearance < 0.0 && traj.collision_time.is_none() {
            traj.collision_time = Some(smp.t);
        }
    }
}

fn snapshot_of<S, C, const N: usize, const M: usize>(
    filter: &Filter<S, C, N, M>,
    world: &World,
    sample: &crate::Sample,
) -> Snapshot
where
    S: ControlAffine<N, M>,
    C: Clf<N>,
{
    let emb = *filter.clf().embedding();
    let x = SVector::<f64, N>::from_column_slice(&sample.x);
    let p = emb.position_f64(&x);
    let (lo, hi) = world.bounds();
    let n = 120usize;
    let (nx, ny) = (n, n);
    let mut h_active = Vec::with_capacity(nx * ny);
    let mut h_union = Vec::with_capacity(nx * ny);
    let q = Vector2::new(sample.q_active[0], sample.q_active[1]);
    // W of the sample's active point (looked up by position: in naive mode
    // the index is re-chosen inside the integrator, not stored in the filter)
    let w_active = (0..filter.map().grid().len())
        .find(|&k| (filter.map().q(k) - q).norm() < 1e-9)
        .map_or(f64::NAN, |k| filter.map().w(k));
    for j in 0..ny {
        for i in 0..nx {
            let px = lo.x + (i as f64 + 0.5) * (hi.x - lo.x) / nx as f64;
            let py = lo.y + (j as f64 + 0.5) * (hi.y - lo.y) / ny as f64;
            let mut y = x;
            let idx = emb.indices();
            y[idx[0]] = px;
            y[idx[1]] = py;
            h_active.push(w_active - filter.clf().value_at(&y, &q));
            h_union.push(filter.h_max(&y).map_or(f64::NAN, |a| a.h));
        }
    }
    Snapshot {
        t: sample.t,
        robot: [p.x, p.y],
        q_active: sample.q_active,
        extent: [lo.x, hi.x, lo.y, hi.y],
        nx,
        ny,
        h_active,
        h_union,
    }
}
