//! One BARN world driven through the filter: the cover, the nominal, the
//! plant, and what the run measured.

use lbcbf::dynamics::{Rover, RoverParams};
use lbcbf::filter::{
    Controller, Fallback, FilterBuilder, FilterOutput, FilterSettings, FilterStatus,
    FootprintFilter, LinearAlpha, SwitchingFilter, TimingSettings,
};
use lbcbf::geometry::{Boundary, Obstacle, World};
use lbcbf::grid::{Footprint, MarginSettings};
use lbcbf::lyapunov::{RoverClf, RoverClfParams};
use lbcbf::sim::{Connectivity, GridPlanner, PurePursuit};
use nalgebra::{Vector2, Vector4};
use serde::Serialize;

use super::{Args, BarnWorld, WorldsFile, barn_path, jackal};

/// The benchmark's conventions.
const RATE_HZ: f64 = 50.0;
const SECONDS: f64 = 100.0;
const GOAL_REACH: f64 = 1.0;
const B_LEVEL: f64 = 10.0;
const SPACING: f64 = 0.05;
const SUBSTEPS: usize = 10;
/// The trajectory is kept every this many steps (for the figure).
const TRACE_EVERY: usize = 5;
/// The planner's clearances beyond the Jackal's half-width, widest first.
const PLANNER_MARGINS: [f64; 3] = [0.1, 0.05, 0.02];

/// One world's outcome.
#[derive(Debug, Clone, Serialize)]
pub struct WorldResult {
    pub index: u32,
    pub reached: bool,
    pub collided: bool,
    pub time: f64,
    pub t_opt: f64,
    pub score: f64,
    pub min_h: f64,
    pub steps: usize,
    pub fallbacks: usize,
    pub modified: usize,
    pub first_fallback: Option<[f64; 7]>,
    pub first_h_negative: Option<[f64; 5]>,
    pub first_collision: Option<f64>,
    pub end: [f64; 4],
    /// Substeps with `h < 0` that follow a guaranteed step taken in `C`
    /// (the claim: a step from `h < 0`, after a fallback, claims no `h >= 0`).
    pub h_negative_guaranteed: usize,
    /// Steps without the guarantee (fallbacks, uncertified starts).
    pub unguaranteed: usize,
    /// Total variation of the input over the run, per second (`|.|_1`).
    pub input_variation_per_s: f64,
    /// The planner's clearance beyond the half-width (`planner` nominal;
    /// `None`: no path at any margin, BARN's path was pursued).
    pub planner_margin: Option<f64>,
    /// Positions every `TRACE_EVERY` steps (the figure).
    #[serde(skip)]
    pub trace: Vec<[f64; 2]>,
}

/// The rectangle of the Jackal at pose `(p, theta)` against a cylinder
/// centre `c` of radius `r`: the signed clearance.
fn rect_clearance(p: Vector2<f64>, theta: f64, c: Vector2<f64>, r: f64) -> f64 {
    let d = c - p;
    let (s, co) = theta.sin_cos();
    // the cylinder's centre in the body frame
    let bx = co * d.x + s * d.y;
    let by = -s * d.x + co * d.y;
    let (hx, hy) = (0.5 * jackal::SIZE[0], 0.5 * jackal::SIZE[1]);
    let qx = bx.abs() - hx;
    let qy = by.abs() - hy;
    let outside = Vector2::new(qx.max(0.0), qy.max(0.0)).norm();
    let inside = qx.max(qy).min(0.0);
    outside + inside - r
}

/// The filter under the cover chosen.
enum Cover {
    Disk(Box<SwitchingFilter<Rover, RoverClf, 4, 2>>),
    Footprint(Box<FootprintFilter<Rover>>),
}

impl Cover {
    fn new(
        cover: &str,
        world: &World,
        model: &Rover,
        args: &Args,
        settings: FilterSettings,
    ) -> Result<Self, String> {
        let clf = |mu_theta: f64| {
            RoverClf::new(RoverClfParams {
                a_m: model.params().a_m,
                mu_v: args.mu_v,
                mu_theta,
                ..Default::default()
            })
            .map_err(|e| e.to_string())
        };
        let radius = args.radius.unwrap_or_else(jackal::circumradius);
        Ok(match cover {
            "disk" => {
                let world = with_radius(world, radius).map_err(|e| e.to_string())?;
                Cover::Disk(Box::new(
                    FilterBuilder::new(model.clone(), clf(1e-3)?)
                        .spacing(SPACING)
                        .b(B_LEVEL)
                        .settings(settings)
                        .build(&world)
                        .map_err(|e| e.to_string())?,
                ))
            }
            _ => {
                let footprint = Footprint::rectangle(jackal::SIZE[0], jackal::SIZE[1], args.disks)
                    .map_err(|e| e.to_string())?;
                let margin = MarginSettings {
                    b: B_LEVEL,
                    ..Default::default()
                };
                Cover::Footprint(Box::new(
                    FootprintFilter::build(
                        model.clone(),
                        &clf(args.mu_theta)?,
                        world,
                        footprint,
                        args.layers,
                        SPACING,
                        margin,
                        settings,
                    )
                    .map_err(|e| e.to_string())?,
                ))
            }
        })
    }

    fn step(
        &mut self,
        t: f64,
        x: &Vector4<f64>,
        u_ref: &Vector2<f64>,
    ) -> Result<FilterOutput<2>, String> {
        match self {
            Cover::Disk(f) => f.step(t, x, u_ref).map_err(|e| e.to_string()),
            Cover::Footprint(f) => f
                .step(t, x, u_ref)
                .map(|o| o.output)
                .map_err(|e| e.to_string()),
        }
    }

    /// `h(x)` of the whole family.
    fn h_max(&self, x: &Vector4<f64>) -> Result<f64, String> {
        match self {
            Cover::Disk(f) => f.h_max(x).map(|a| a.h).map_err(|e| e.to_string()),
            Cover::Footprint(f) => f.h_max(x).map(|(_, a)| a.h).map_err(|e| e.to_string()),
        }
    }
}

/// The BARN world `world` (open, its cylinders) with the robot disk `r`.
fn with_radius(world: &World, r: f64) -> Result<World, lbcbf::geometry::GeometryError> {
    World::new(
        world.data().bounds_min,
        world.data().bounds_max,
        world.obstacles().to_vec(),
        r,
        None,
        None,
        Boundary::Open,
    )
}

/// The project's planner: A* (8-connected, 5 cm) for a disk of the
/// Jackal's half-width plus the widest of [`PLANNER_MARGINS`] that has a
/// path; `None` when none has.
fn planned(
    world: &World,
    from: Vector2<f64>,
    to: Vector2<f64>,
) -> Option<(f64, Vec<Vector2<f64>>)> {
    let world = with_radius(world, 0.5 * jackal::SIZE[1]).ok()?;
    PLANNER_MARGINS.iter().find_map(|&m| {
        let planner = GridPlanner::new(&world, 0.05, m, Connectivity::Eight).ok()?;
        let mut path = planner.plan(&from, &to).ok()?;
        // from the start itself to the goal itself
        path.insert(0, from);
        path.push(to);
        Some((m, path))
    })
}

pub fn run_world(
    file: &WorldsFile,
    w: &BarnWorld,
    args: &Args,
    cover: &str,
    nominal: &str,
) -> Result<WorldResult, String> {
    let index = w.index;
    let r_cyl = file.cylinder_radius;
    let world = World::builder([-4.7, -0.2], [0.2, 14.0])
        .obstacles(w.cylinders.iter().map(|c| Obstacle::ball(*c, r_cyl)))
        .boundary(Boundary::Open)
        .build()
        .map_err(|e| e.to_string())?;
    let limits = RoverParams::JACKAL;
    let model = Rover::new(limits).map_err(|e| e.to_string())?;
    let fallback = match args.fallback.as_str() {
        "brake" => Fallback::Brake,
        "ascent" => Fallback::Ascent,
        other => return Err(format!("--fallback {other}: ascent or brake")),
    };
    let settings = FilterSettings {
        alpha: LinearAlpha { gamma: args.gamma },
        timing: TimingSettings::sampled(RATE_HZ, 0.0, 0.0),
        fallback,
        ..Default::default()
    };
    let mut filter = Cover::new(cover, &world, &model, args, settings)?;
    let knots = barn_path(file, w);
    let length: f64 = knots.windows(2).map(|s| (s[1] - s[0]).norm()).sum();
    let t_opt = length / jackal::V_MAX;
    let (start, goal) = (knots[0], knots[knots.len() - 1]);
    let (planner_margin, pursued) = match nominal {
        "planner" => match planned(&world, start, goal) {
            Some((m, path)) => (Some(m), path),
            None => (None, knots.clone()),
        },
        _ => (None, knots.clone()),
    };
    let mut pursuit = PurePursuit::new(&pursued, limits.a_m, limits.omega_m);
    pursuit.v_max = jackal::V_MAX;
    let cylinders: Vec<Vector2<f64>> = w.cylinders.iter().map(|c| Vector2::from(*c)).collect();
    let period = 1.0 / RATE_HZ;
    let mut x = Vector4::new(start.x, start.y, 0.0, file.start[2]);
    let mut res = WorldResult {
        index,
        reached: false,
        collided: false,
        time: SECONDS,
        t_opt,
        score: 0.0,
        min_h: f64::INFINITY,
        steps: 0,
        fallbacks: 0,
        modified: 0,
        first_fallback: None,
        first_h_negative: None,
        first_collision: None,
        end: [0.0; 4],
        h_negative_guaranteed: 0,
        unguaranteed: 0,
        input_variation_per_s: 0.0,
        planner_margin,
        trace: Vec::new(),
    };
    let mut last_u: Option<Vector2<f64>> = None;
    let mut variation = 0.0;
    let steps = (SECONDS * RATE_HZ).round() as usize;
    for k in 0..steps {
        let t = k as f64 * period;
        let p = Vector2::new(x[0], x[1]);
        if k % TRACE_EVERY == 0 {
            res.trace.push([p.x, p.y]);
        }
        if (p - goal).norm() <= GOAL_REACH {
            res.reached = true;
            res.time = t;
            break;
        }
        let u_ref = pursuit.control(t, &x);
        let carrot = pursuit.carrot().unwrap_or(goal);
        let h_start = filter.h_max(&x)?;
        let out = filter
            .step(t, &x, &u_ref)
            .map_err(|e| format!("world {index} t {t}: {e}"))?;
        res.steps += 1;
        res.unguaranteed += usize::from(!out.guaranteed);
        if let Some(l) = last_u {
            variation += (out.u - l).abs().sum();
        }
        last_u = Some(out.u);
        match out.status {
            FilterStatus::Fallback => {
                res.fallbacks += 1;
                res.first_fallback
                    .get_or_insert([t, x[0], x[1], x[2], x[3], carrot.x, carrot.y]);
            }
            FilterStatus::Modified => res.modified += 1,
            FilterStatus::Nominal => {}
        }
        // the plant: the model itself, RK4 in substeps, h and the
        // rectangle checked at every substep
        let dt = period / SUBSTEPS as f64;
        for s in 0..SUBSTEPS {
            x = lbcbf_testkit::rk4_held(&model, &x, &out.u, dt);
            let ts = t + (s + 1) as f64 * dt;
            let h = filter.h_max(&x)?;
            res.min_h = res.min_h.min(h);
            if h < 0.0 && out.guaranteed && h_start >= 0.0 {
                res.h_negative_guaranteed += 1;
            }
            if h < 0.0 {
                res.first_h_negative
                    .get_or_insert([ts, x[0], x[1], x[2], x[3]]);
            }
            let p = Vector2::new(x[0], x[1]);
            let hit = cylinders
                .iter()
                .filter(|c| (*c - p).norm() < 1.0)
                .any(|c| rect_clearance(p, x[3], *c, r_cyl) < 0.0);
            if hit && !res.collided {
                res.collided = true;
                res.first_collision = Some(ts);
            }
        }
        if res.collided {
            res.time = t;
            break;
        }
    }
    res.trace.push([x[0], x[1]]);
    res.end = [x[0], x[1], x[2], x[3]];
    let driven = res.steps as f64 * period;
    res.input_variation_per_s = if driven > 0.0 {
        variation / driven
    } else {
        0.0
    };
    if res.reached && !res.collided {
        res.score = t_opt / res.time.clamp(2.0 * t_opt, 8.0 * t_opt);
    }
    Ok(res)
}
