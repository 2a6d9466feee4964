//! `cargo xtask barn`: the BARN benchmark's worlds (Perille et al. 2020)
//! driven by a kinematic Jackal through the filter. Each world's
//! cylinders become balls, the Jackal's limits and the told 50 Hz hold
//! set the filter, a nominal (pure pursuit along BARN's path) drives, and
//! the plant is the model itself integrated by RK4. The ground truth of a
//! collision is the Jackal's rectangle against the cylinders, whatever
//! cover the filter uses. Per-world CSV, a summary JSON and the challenge's
//! score go to `--out`.

use std::path::{Path, PathBuf};

use clap::Parser;
use lbcbf::dynamics::{Rover, RoverParams};
use lbcbf::filter::{
    Fallback, FilterBuilder, FilterSettings, FilterStatus, LinearAlpha, TimingSettings,
};
use lbcbf::geometry::{Boundary, Obstacle, World};
use lbcbf::lyapunov::{RoverClf, RoverClfParams};
use nalgebra::{Vector2, Vector4};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Arguments of `cargo xtask barn`.
#[derive(Debug, Parser)]
pub struct Args {
    /// The worlds' file: JSON with `cylinder_radius`, `start` `[x, y,
    /// heading]`, `goal` `[x, y]` and `worlds`, each `{index, cylinders:
    /// [[x, y], ...], path_cells: [[cx, cy], ...]}` (docs/experiments.md,
    /// *BARN*).
    #[arg(long)]
    pub worlds: PathBuf,
    /// Only these world indices (comma-separated; default: every world).
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<u32>,
    /// At most this many worlds (the first ones of the file, after `--only`).
    #[arg(long)]
    pub limit: Option<usize>,
    /// The filter's fallback: `ascent` or `brake`.
    #[arg(long, default_value = "ascent")]
    pub fallback: String,
    /// The covering disk's radius in metres (default: the Jackal's circumradius).
    #[arg(long)]
    pub radius: Option<f64>,
    /// Output directory.
    #[arg(long, default_value = "target/barn")]
    pub out: PathBuf,
    /// Also write the summary table (Markdown) to this file, e.g.
    /// `docs/generated/barn.md`.
    #[arg(long)]
    pub markdown: Option<PathBuf>,
    /// Fail on a collision or on `h < 0` after a guaranteed step.
    #[arg(long)]
    pub require_safe: bool,
}

/// The file of BARN worlds.
#[derive(Debug, Deserialize)]
struct WorldsFile {
    cylinder_radius: f64,
    /// `[x, y, heading]`.
    start: [f64; 3],
    goal: [f64; 2],
    worlds: Vec<BarnWorld>,
}

/// One BARN world.
#[derive(Debug, Deserialize)]
struct BarnWorld {
    index: u32,
    cylinders: Vec<[f64; 2]>,
    path_cells: Vec<[i64; 2]>,
}

/// The Jackal (Clearpath): footprint and top speed (its limits are
/// [`RoverParams::JACKAL`]).
pub mod jackal {
    /// Length and width of the footprint (m).
    pub const SIZE: [f64; 2] = [0.508, 0.430];
    /// Top speed (m/s).
    pub const V_MAX: f64 = 2.0;
    /// The covering disk's radius: half the diagonal (0.333 m).
    pub fn circumradius() -> f64 {
        0.5 * (SIZE[0] * SIZE[0] + SIZE[1] * SIZE[1]).sqrt()
    }
}

/// The benchmark's conventions.
const RATE_HZ: f64 = 50.0;
const SECONDS: f64 = 100.0;
const GOAL_REACH: f64 = 1.0;
const B_LEVEL: f64 = 10.0;
const MU_V: f64 = 0.1;
const SPACING: f64 = 0.05;
const SUBSTEPS: usize = 10;
const CARROT: f64 = 0.8;

/// A cell of BARN's path grid in metres (the challenge's `run.py`).
fn cell_xy(c: [i64; 2]) -> Vector2<f64> {
    Vector2::new(
        c[0] as f64 * 0.15 - 0.075 - 4.5,
        c[1] as f64 * 0.15 + 0.075 + 5.0,
    )
}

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
    /// Substeps with `h < 0` that follow a guaranteed step (the claim).
    pub h_negative_guaranteed: usize,
    /// Steps without the guarantee (fallbacks, uncertified starts).
    pub unguaranteed: usize,
    /// Total variation of the input over the run, per second (`|.|_1`).
    pub input_variation_per_s: f64,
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

fn run_world(file: &WorldsFile, w: &BarnWorld, args: &Args) -> Result<WorldResult, String> {
    let index = w.index;
    let r_cyl = file.cylinder_radius;
    let radius = args.radius.unwrap_or_else(jackal::circumradius);
    let world = World::builder([-4.7, -0.2], [0.2, 14.0])
        .obstacles(w.cylinders.iter().map(|c| Obstacle::ball(*c, r_cyl)))
        .robot_radius(radius)
        .boundary(Boundary::Open)
        .build()
        .map_err(|e| e.to_string())?;
    let limits = RoverParams::JACKAL;
    let model = Rover::new(limits).map_err(|e| e.to_string())?;
    let clf = RoverClf::new(RoverClfParams {
        a_m: limits.a_m,
        mu_v: MU_V,
        ..Default::default()
    })
    .map_err(|e| e.to_string())?;
    let fallback = match args.fallback.as_str() {
        "brake" => Fallback::Brake,
        "ascent" => Fallback::Ascent,
        other => return Err(format!("--fallback {other}: ascent or brake")),
    };
    let settings = FilterSettings {
        alpha: LinearAlpha { gamma: 1.0 },
        timing: TimingSettings::sampled(RATE_HZ, 0.0, 0.0),
        fallback,
        ..Default::default()
    };
    let mut filter = FilterBuilder::new(model.clone(), clf)
        .spacing(SPACING)
        .b(B_LEVEL)
        .settings(settings)
        .build(&world)
        .map_err(|e| e.to_string())?;
    // BARN's path: start, cells, goal, densified to 5 cm
    let start = Vector2::new(file.start[0], file.start[1]);
    let goal = Vector2::from(file.goal);
    let mut knots = vec![start];
    knots.extend(w.path_cells.iter().map(|c| cell_xy(*c)));
    knots.push(goal);
    let length: f64 = knots.windows(2).map(|s| (s[1] - s[0]).norm()).sum();
    let t_opt = length / jackal::V_MAX;
    let mut path = vec![start];
    for s in knots.windows(2) {
        let n = ((s[1] - s[0]).norm() / 0.05).ceil().max(1.0) as usize;
        for k in 1..=n {
            path.push(s[0] + (s[1] - s[0]) * (k as f64 / n as f64));
        }
    }
    let cylinders: Vec<Vector2<f64>> = w.cylinders.iter().map(|c| Vector2::from(*c)).collect();
    let period = 1.0 / RATE_HZ;
    let mut x = Vector4::new(start.x, start.y, 0.0, file.start[2]);
    let mut progress = 0usize;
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
    };
    let mut last_u: Option<nalgebra::Vector2<f64>> = None;
    let mut variation = 0.0;
    let steps = (SECONDS * RATE_HZ).round() as usize;
    for k in 0..steps {
        let t = k as f64 * period;
        let p = Vector2::new(x[0], x[1]);
        if (p - goal).norm() <= GOAL_REACH {
            res.reached = true;
            res.time = t;
            break;
        }
        // the carrot: CARROT ahead along the path from the nearest point
        // (progress only forward)
        let look = (CARROT / 0.05).round() as usize;
        let window_end = (progress + 2 * look).min(path.len() - 1);
        let mut nearest = progress;
        for (i, q) in path.iter().enumerate().take(window_end + 1).skip(progress) {
            if (q - p).norm() < (path[nearest] - p).norm() {
                nearest = i;
            }
        }
        progress = nearest;
        let c = (progress + look).min(path.len() - 1);
        let to = path[c] - p;
        let e = wrap(to.y.atan2(to.x) - x[3]);
        let v_ref = jackal::V_MAX * e.cos().max(0.2);
        let u_ref = nalgebra::Vector2::new(
            (3.0 * (v_ref - x[2])).clamp(-limits.a_m, limits.a_m),
            (3.0 * e).clamp(-limits.omega_m, limits.omega_m),
        );
        let out = filter
            .step(t, &x, &u_ref)
            .map_err(|e| format!("world {index} t {t}: {e}"))?;
        res.steps += 1;
        res.unguaranteed += usize::from(!out.guaranteed);
        if let Some(l) = last_u {
            variation += (out.u - l).abs().sum();
        }
        last_u = Some(out.u);
        let fb_state = [t, x[0], x[1], x[2], x[3], path[c].x, path[c].y];
        match out.status {
            FilterStatus::Fallback => {
                res.fallbacks += 1;
                res.first_fallback.get_or_insert(fb_state);
            }
            FilterStatus::Modified => res.modified += 1,
            FilterStatus::Nominal => {}
        }
        // the plant: the model itself, RK4 in substeps, h and the
        // rectangle checked at every substep
        let dt = period / SUBSTEPS as f64;
        for s in 0..SUBSTEPS {
            let u = out.u;
            x = lbcbf_testkit::rk4_held(&model, &x, &u, dt);
            let ts = t + (s + 1) as f64 * dt;
            let h = filter.h_max(&x).map_err(|e| e.to_string())?.h;
            if h < res.min_h {
                res.min_h = h;
            }
            if h < 0.0 && out.guaranteed {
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

fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    (a + std::f64::consts::PI).rem_euclid(t) - std::f64::consts::PI
}

fn load(path: &Path) -> Result<WorldsFile, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// Runs `cargo xtask barn`.
pub fn run(args: &Args) -> Result<(), String> {
    let path = args.worlds.clone();
    let file = load(&path)?;
    let mut worlds: Vec<&BarnWorld> = file
        .worlds
        .iter()
        .filter(|w| args.only.is_empty() || args.only.contains(&w.index))
        .collect();
    if let Some(n) = args.limit {
        worlds.truncate(n);
    }
    let results: Vec<WorldResult> = worlds
        .par_iter()
        .map(|w| run_world(&file, w, args))
        .collect::<Result<_, _>>()?;
    std::fs::create_dir_all(&args.out).map_err(|e| format!("{}: {e}", args.out.display()))?;
    let summary = Summary::of(&results, &path, args);
    std::fs::write(args.out.join("barn-worlds.csv"), worlds_csv(&results))
        .map_err(|e| e.to_string())?;
    std::fs::write(
        args.out.join("barn-summary.json"),
        serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?,
    )
    .map_err(|e| e.to_string())?;
    print!("{}", summary.table());
    if let Some(doc) = &args.markdown {
        std::fs::write(doc, summary.markdown(&results))
            .map_err(|e| format!("{}: {e}", doc.display()))?;
    }
    if args.require_safe && (summary.collisions > 0 || summary.h_negative_guaranteed > 0) {
        return Err(format!(
            "{} collisions, {} worlds with h < 0 after a guaranteed step",
            summary.collisions, summary.h_negative_guaranteed
        ));
    }
    Ok(())
}

/// The totals of a run over the worlds.
#[derive(Debug, Serialize)]
struct Summary {
    git_revision: String,
    worlds_file: String,
    cover: String,
    fallback: String,
    worlds: usize,
    reached: usize,
    collisions: usize,
    timeouts: usize,
    /// Worlds with `h < 0` at any substep.
    h_negative: usize,
    /// Worlds with `h < 0` after a step that carried the guarantee.
    h_negative_guaranteed: usize,
    min_h: f64,
    mean_score: f64,
    steps: usize,
    fallbacks: usize,
    unguaranteed_steps: usize,
    modified_fraction: f64,
    mean_input_variation_per_s: f64,
}

impl Summary {
    fn of(results: &[WorldResult], path: &Path, args: &Args) -> Self {
        let n = results.len().max(1) as f64;
        let steps: usize = results.iter().map(|r| r.steps).sum();
        let count = |f: &dyn Fn(&WorldResult) -> bool| results.iter().filter(|r| f(r)).count();
        Self {
            git_revision: crate::output::git_revision(),
            worlds_file: path
                .file_name()
                .map_or_else(String::new, |f| f.to_string_lossy().into_owned()),
            cover: format!(
                "disk r = {:.3} m",
                args.radius.unwrap_or_else(jackal::circumradius)
            ),
            fallback: args.fallback.clone(),
            worlds: results.len(),
            reached: count(&|r| r.reached),
            collisions: count(&|r| r.collided),
            timeouts: count(&|r| !r.reached && !r.collided),
            h_negative: count(&|r| r.min_h < 0.0),
            h_negative_guaranteed: count(&|r| r.h_negative_guaranteed > 0),
            min_h: results
                .iter()
                .map(|r| r.min_h)
                .fold(f64::INFINITY, f64::min),
            mean_score: results.iter().map(|r| r.score).sum::<f64>() / n,
            steps,
            fallbacks: results.iter().map(|r| r.fallbacks).sum(),
            unguaranteed_steps: results.iter().map(|r| r.unguaranteed).sum(),
            modified_fraction: results.iter().map(|r| r.modified).sum::<usize>() as f64
                / steps.max(1) as f64,
            mean_input_variation_per_s: results
                .iter()
                .map(|r| r.input_variation_per_s)
                .sum::<f64>()
                / n,
        }
    }

    /// The summary as a Markdown table (header and one row).
    fn table(&self) -> String {
        format!(
            "| worlds | reached | collisions (rectangle) | timeouts | worlds with h < 0 | of them after a guaranteed step | min h | mean score | fallback steps | modified steps | input variation (1/s, mean) |\n\
             |---|---|---|---|---|---|---|---|---|---|---|\n\
             | {} | {} | {} | {} | {} | {} | {:.2e} | {:.3} | {} of {} | {:.1} % | {:.2} |\n",
            self.worlds,
            self.reached,
            self.collisions,
            self.timeouts,
            self.h_negative,
            self.h_negative_guaranteed,
            self.min_h,
            self.mean_score,
            self.fallbacks,
            self.steps,
            100.0 * self.modified_fraction,
            self.mean_input_variation_per_s
        )
    }

    fn markdown(&self, results: &[WorldResult]) -> String {
        let mut md = String::new();
        md.push_str(
            "<!-- generated by `cargo xtask barn --worlds $BARN/barn_worlds.json --markdown docs/generated/barn.md`: do not edit -->\n\n",
        );
        md.push_str(&format!(
            "BARN, a kinematic Jackal covered by one {}, {} worlds of `{}`, fallback `{}`, revision `{}`.\n\n",
            self.cover, self.worlds, self.worlds_file, self.fallback, self.git_revision
        ));
        md.push_str(&self.table());
        md.push('\n');
        let mut most: Vec<&WorldResult> = results.iter().filter(|r| r.fallbacks > 0).collect();
        most.sort_by_key(|r| std::cmp::Reverse(r.fallbacks));
        let most: Vec<String> = most
            .iter()
            .take(5)
            .map(|r| format!("{} ({})", r.index, r.fallbacks))
            .collect();
        if !most.is_empty() {
            md.push_str(&format!(
                "Most fallback steps, world (steps): {}.\n",
                most.join(", ")
            ));
        }
        md
    }
}

/// One row per world.
fn worlds_csv(results: &[WorldResult]) -> String {
    let mut csv = String::from(
        "world,reached,collided,time_s,t_opt_s,score,min_h,steps,fallbacks,modified,unguaranteed,h_negative_guaranteed,input_variation_per_s\n",
    );
    for r in results {
        csv.push_str(&format!(
            "{},{},{},{:.2},{:.3},{:.4},{:.6e},{},{},{},{},{},{:.4}\n",
            r.index,
            r.reached,
            r.collided,
            r.time,
            r.t_opt,
            r.score,
            r.min_h,
            r.steps,
            r.fallbacks,
            r.modified,
            r.unguaranteed,
            r.h_negative_guaranteed,
            r.input_variation_per_s
        ));
    }
    csv
}
