//! `cargo xtask barn`: the BARN benchmark's worlds (Perille et al. 2020)
//! driven by a kinematic Jackal through the filter. Each world's
//! cylinders become balls, the Jackal's limits and the told 50 Hz hold
//! set the filter, a nominal (pure pursuit along BARN's path, or along the
//! project's A* path) drives, and the plant is the model itself integrated
//! by RK4. The ground truth of a collision is the Jackal's rectangle
//! against the cylinders, whatever cover the filter uses. Per-run CSV, a
//! summary JSON, the challenge's score and a figure of trajectories go to
//! `--out`.

use std::path::{Path, PathBuf};

use clap::Parser;
use nalgebra::Vector2;
use rayon::prelude::*;
use serde::Deserialize;

mod episode;
mod figure;
mod summary;

use episode::{WorldResult, run_world};
use summary::Summary;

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
    /// The covers to run, comma-separated: `disk` (one disk of radius
    /// `--radius`) and `footprint` (the rectangle covered by `--disks`
    /// disks along the body, in `--layers` heading layers).
    #[arg(long, value_delimiter = ',', default_value = "disk,footprint")]
    pub cover: Vec<String>,
    /// The nominals to run, comma-separated: `path` (pure pursuit along
    /// BARN's path) and `planner` (pure pursuit along the project's A*
    /// path, planned for the Jackal's half-width).
    #[arg(long, value_delimiter = ',', default_value = "path,planner")]
    pub nominal: Vec<String>,
    /// The covering disk's radius in metres (`--cover disk`; default: the
    /// Jackal's circumradius).
    #[arg(long)]
    pub radius: Option<f64>,
    /// Disks along the body (`--cover footprint`).
    #[arg(long, default_value_t = 3)]
    pub disks: usize,
    /// Heading layers (`--cover footprint`).
    #[arg(long, default_value_t = 16)]
    pub layers: usize,
    /// The CLF's heading weight `mu_theta` (`--cover footprint`; the disk
    /// uses the paper's `1e-3`).
    #[arg(long, default_value_t = 0.05)]
    pub mu_theta: f64,
    /// The class-K gain `gamma` (`alpha(h) = gamma h`; the sampled-data
    /// rows keep their guarantee at any gamma).
    #[arg(long, default_value_t = 25.0)]
    pub gamma: f64,
    /// The CLF's speed weight `mu_v`.
    #[arg(long, default_value_t = 0.1)]
    pub mu_v: f64,
    /// Output directory.
    #[arg(long, default_value = "target/barn")]
    pub out: PathBuf,
    /// Also write the summary table (Markdown) to this file, e.g.
    /// `docs/generated/barn.md`.
    #[arg(long)]
    pub markdown: Option<PathBuf>,
    /// Also copy the trajectories' figure (PNG) to this file, e.g.
    /// `docs/figures/barn-trajectories.png`.
    #[arg(long)]
    pub figure: Option<PathBuf>,
    /// Fail on a collision or on `h < 0` after a guaranteed step in `C`.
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
/// `RoverParams::JACKAL`).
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

/// A cell of BARN's path grid in metres (the challenge's `run.py`).
fn cell_xy(c: [i64; 2]) -> Vector2<f64> {
    Vector2::new(
        c[0] as f64 * 0.15 - 0.075 - 4.5,
        c[1] as f64 * 0.15 + 0.075 + 5.0,
    )
}

/// BARN's path of a world: the start, the path cells, the goal.
fn barn_path(file: &WorldsFile, w: &BarnWorld) -> Vec<Vector2<f64>> {
    let mut knots = vec![Vector2::new(file.start[0], file.start[1])];
    knots.extend(w.path_cells.iter().map(|c| cell_xy(*c)));
    knots.push(Vector2::from(file.goal));
    knots
}

fn load(path: &Path) -> Result<WorldsFile, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

fn write(path: &Path, text: &str) -> Result<(), String> {
    std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))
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
    for c in &args.cover {
        if c != "disk" && c != "footprint" {
            return Err(format!("--cover {c}: disk or footprint"));
        }
    }
    for n in &args.nominal {
        if n != "path" && n != "planner" {
            return Err(format!("--nominal {n}: path or planner"));
        }
    }
    std::fs::create_dir_all(&args.out).map_err(|e| format!("{}: {e}", args.out.display()))?;
    let mut runs: Vec<(Summary, Vec<WorldResult>)> = Vec::new();
    for nominal in &args.nominal {
        for cover in &args.cover {
            let results: Vec<WorldResult> = worlds
                .par_iter()
                .map(|w| run_world(&file, w, args, cover, nominal))
                .collect::<Result<_, _>>()?;
            let summary = Summary::of(&results, &path, args, cover, nominal);
            write(
                &args.out.join(format!("barn-worlds-{cover}-{nominal}.csv")),
                &summary::worlds_csv(&results),
            )?;
            println!("{cover}, {nominal}: {}", summary.row());
            runs.push((summary, results));
        }
    }
    let summaries: Vec<&Summary> = runs.iter().map(|(s, _)| s).collect();
    write(
        &args.out.join("barn-summary.json"),
        &serde_json::to_string_pretty(&summaries).map_err(|e| e.to_string())?,
    )?;
    let png = args.out.join("barn-trajectories.png");
    figure::draw(&png, &file, &worlds, &runs)?;
    if let Some(copy) = &args.figure {
        std::fs::copy(&png, copy).map_err(|e| format!("{}: {e}", copy.display()))?;
    }
    if let Some(doc) = &args.markdown {
        write(doc, &summary::markdown(&runs))?;
    }
    if args.require_safe {
        for (s, _) in &runs {
            if s.collisions > 0 || s.h_negative_guaranteed > 0 {
                return Err(format!(
                    "{}, {}: {} collisions, {} worlds with h < 0 after a guaranteed step in C",
                    s.cover, s.nominal, s.collisions, s.h_negative_guaranteed
                ));
            }
        }
    }
    Ok(())
}
