//! Navigation on a map: the TurtleBot-like rover (or the planar
//! multirotor) tracks a planned path
//! through a margin map built elsewhere (an occupancy grid's), at the
//! controller rate with the sampled-data guarantee.

use std::time::Instant;

use lbcbf_dynamics::ControlAffine;
use lbcbf_filter::{Controller, FilterSettings, LinearAlpha, SwitchingFilter, TimingSettings};
use lbcbf_geometry::World;
use lbcbf_grid::MarginMap;
use lbcbf_lyapunov::Clf;
use nalgebra::{SVector, Vector2, Vector4};

use super::families::{FamilySettings, multirotor_model, rover_hw_model};
use super::run::{Parts, RunOutput, run_parts_with};
use crate::closed_loop::{LoopMode, LoopSettings};
use crate::error::SimError;
use crate::integrator::Dopri5Settings;
use crate::references::{MultirotorPathTracker, RoverPathTracker};

/// A navigation run.
pub struct Navigation<'a, 'w> {
    /// The world: the map's extent (walls), the start and the goal.
    pub world: World,
    /// `W(q)` over the map, built for the model's CLF ([`rover_hw_model`]'s
    /// for [`navigate_rover`], [`multirotor_model`]'s for
    /// [`navigate_multirotor`]).
    pub map: MarginMap,
    /// The time the map and `W(q)` took \[ms\] (the offline phase).
    pub offline_ms: f64,
    /// The path from the start to the goal (the planner's).
    pub path: Vec<Vector2<f64>>,
    /// The initial heading \[rad\].
    pub theta0: f64,
    /// The simulated horizon \[s\].
    pub horizon: f64,
    /// The controller rate \[Hz\].
    pub rate_hz: f64,
    /// The robot disk's clearance at a time and position (the map's cells,
    /// and the people if any).
    pub clearance: &'a dyn Fn(f64, &Vector2<f64>) -> f64,
    /// The run's parameters for the JSON record.
    pub settings: serde_json::Value,
    /// A rolling window: `map` is the window at the start, re-centred as
    /// the robot moves (`None`: `map` covers the whole map).
    pub window: Option<Window<'w>>,
    /// A range sensor feeding the filter's scan layer (`None`: the map
    /// only).
    pub scan: Option<ScanFeed<'w>>,
}

/// A scan's hits, taken at a time from a position.
pub type ScanHits<'a> = &'a mut dyn FnMut(f64, &Vector2<f64>) -> Vec<Vector2<f64>>;

/// Range scans into the filter (`MarginMap::set_scan`).
pub struct ScanFeed<'a> {
    /// The scan period \[s\].
    pub period: f64,
    /// The radius of each hit's disk \[m\] (the range noise's bound).
    pub rho: f64,
    /// The hits of a scan taken at a time from a position (the points the
    /// map does not explain).
    pub hits: ScanHits<'a>,
}

impl std::fmt::Debug for ScanFeed<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ScanFeed")
            .field("period", &self.period)
            .field("rho", &self.rho)
            .finish_non_exhaustive()
    }
}

/// A rolling window's re-centring (see `lbcbf_map::window_map`).
pub struct Window<'a> {
    /// The centre of the window `map` was built for.
    pub centre: Vector2<f64>,
    /// Re-centre when the robot is farther than this from the centre \[m\].
    pub recentre: f64,
    /// How often the distance is checked \[s\].
    pub period: f64,
    /// Builds the window centred at a position (`None`: keep the old one).
    /// It runs off the control loop on a robot; here its time is recorded
    /// as the map update time.
    pub rebuild: &'a mut dyn FnMut(&Vector2<f64>) -> Option<MarginMap>,
}

impl std::fmt::Debug for Window<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Window")
            .field("centre", &self.centre)
            .field("recentre", &self.recentre)
            .field("period", &self.period)
            .finish_non_exhaustive()
    }
}

impl std::fmt::Debug for Navigation<'_, '_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Navigation")
            .field("path", &self.path.len())
            .field("horizon", &self.horizon)
            .field("rate_hz", &self.rate_hz)
            .field("window", &self.window)
            .finish_non_exhaustive()
    }
}

/// The loop of a navigation run: the controller rate, the horizon, the goal
/// within `0.15 m`, and the map hook's period (the scan's, else the
/// window's).
fn nav_loop(nav: &Navigation<'_, '_>) -> LoopSettings {
    LoopSettings {
        mode: LoopMode::SampledData {
            rate_hz: nav.rate_hz,
        },
        horizon: nav.horizon,
        integrator: Dopri5Settings {
            rtol: 1e-8,
            atol: 1e-10,
            h_max: 0.01,
            h_floor: 0.0,
            ..Default::default()
        },
        goal_radius: Some(0.15),
        stop_on_collision: false,
        hook_period: match (&nav.window, &nav.scan) {
            (_, Some(s)) => Some(s.period),
            (Some(w), None) => Some(w.period),
            (None, None) => None,
        },
        ..Default::default()
    }
}

/// The map hook of a navigation run: each scan into the filter's scan
/// layer, and the window re-centred (offered to the filter) when the robot
/// is `recentre` from its centre. Its time is the scan update when
/// scanning, else the window build.
#[allow(clippy::type_complexity)]
fn map_hook<'a, S, C, const N: usize>(
    mut window: Option<Window<'a>>,
    mut scan: Option<ScanFeed<'a>>,
) -> impl FnMut(
    f64,
    &Vector2<f64>,
    &mut World,
    Option<&mut SwitchingFilter<S, C, N, 2, LinearAlpha>>,
) -> Result<Option<f64>, SimError>
+ 'a
where
    S: ControlAffine<N, 2>,
    C: Clf<N>,
{
    let mut centre = window.as_ref().map(|w| w.centre).unwrap_or_default();
    let mut last_hits: Vec<Vector2<f64>> = Vec::new();
    move |t, p, _w, f| {
        let Some(f) = f else { return Ok(None) };
        let mut spent = None;
        let rho = scan.as_ref().map_or(0.0, |s| s.rho);
        if let Some(s) = scan.as_mut() {
            last_hits = (s.hits)(t, p);
            let t0 = Instant::now();
            f.map_mut().set_scan(&last_hits, s.rho)?;
            spent = Some(t0.elapsed().as_nanos() as f64);
        }
        if let Some(w) = window.as_mut()
            && (p - centre).norm() > w.recentre
        {
            let t0 = Instant::now();
            if let Some(mut map) = (w.rebuild)(p) {
                // the new window sees the current scan from the start
                map.set_scan(&last_hits, rho)?;
                f.offer_map(map)?;
                centre = *p;
                if scan.is_none() {
                    spent = Some(t0.elapsed().as_nanos() as f64);
                }
            }
        }
        Ok(spent)
    }
}

/// The model-specific parts of a navigation run.
struct Robot<S, C, K, const N: usize> {
    model: S,
    clf: C,
    reference: K,
    x0: SVector<f64, N>,
    state_names: [&'static str; N],
    input_names: [&'static str; 2],
    speed: fn(&[f64]) -> f64,
}

/// A navigation run of `robot` (its family's filter settings) at the
/// controller rate, with the sampled-data filter on `nav.map`.
fn drive<S, C, K, const N: usize>(
    nav: Navigation<'_, '_>,
    family: FamilySettings,
    robot: Robot<S, C, K, N>,
) -> Result<RunOutput, SimError>
where
    S: ControlAffine<N, 2> + Clone,
    C: Clf<N> + Clone,
    K: Controller<N, 2>,
{
    let loop_settings = nav_loop(&nav);
    let (d, margin) = (nav.map.grid().d(), *nav.map.settings());
    let settings = family.record(nav.settings);
    let mut hook = map_hook(nav.window, nav.scan);
    run_parts_with(
        Parts {
            name: "navigate".to_string(),
            scenario: "navigate",
            model: robot.model,
            clf: robot.clf,
            world: nav.world,
            d,
            margin,
            filter: FilterSettings {
                timing: TimingSettings::sampled(nav.rate_hz, 0.0, 0.0),
                ..family.filter()
            },
            reference: robot.reference,
            unfiltered_reference: None,
            x0: robot.x0,
            loop_settings,
            state_names: robot.state_names,
            input_names: robot.input_names,
            speed: robot.speed,
            settings,
        },
        Some((nav.map, nav.offline_ms)),
        Some(nav.clearance),
        Some(&mut hook),
    )
}

/// Runs the rover along `nav.path` with the filter on `nav.map` (built
/// for [`rover_hw_model`]'s CLF); stops at the goal (within `0.15 m`).
pub fn navigate_rover(nav: Navigation<'_, '_>) -> Result<RunOutput, SimError> {
    let (model, clf) = rover_hw_model()?;
    let start = nav.path.first().copied().unwrap_or_default();
    let mut reference = RoverPathTracker::new(nav.path.clone());
    // a TurtleBot's top speed; the filter brakes below it near obstacles
    reference.v_max = 0.22;
    reference.goal_radius = 0.1;
    let x0 = Vector4::new(start.x, start.y, 0.0, nav.theta0);
    let robot = Robot {
        model,
        clf,
        reference,
        x0,
        state_names: ["px", "py", "v", "theta"],
        input_names: ["a", "omega"],
        speed: |x| x[2].abs(),
    };
    drive(nav, FamilySettings::ROVER_HW, robot)
}

/// Runs the planar multirotor (the map's `y` axis is height, gravity along
/// `-y`) along `nav.path` with the filter on `nav.map` (built for
/// [`multirotor_model`]'s CLF), from hover at the path's start;
/// `nav.theta0` is ignored (the multirotor starts upright). Stops at the
/// goal (within `0.15 m`).
pub fn navigate_multirotor(nav: Navigation<'_, '_>) -> Result<RunOutput, SimError> {
    let (model, clf, care) = multirotor_model()?;
    let start = nav.path.first().copied().unwrap_or_default();
    let reference = MultirotorPathTracker::new(
        nav.path.clone(),
        care.k,
        model.equilibrium_input(),
        model.params().thrust_max,
    );
    let robot = Robot {
        model,
        clf,
        reference,
        x0: SVector::<f64, 6>::from([start.x, 0.0, start.y, 0.0, 0.0, 0.0]),
        state_names: ["px", "vx", "py", "vy", "theta", "omega"],
        input_names: ["f1", "f2"],
        speed: |x| x[1].hypot(x[3]),
    };
    drive(nav, FamilySettings::MULTIROTOR, robot)
}
