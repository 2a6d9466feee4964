//! `cargo xtask navigate`: the rover on a ROS map_server map. A* on the map
//! (the robot radius plus a clearance), the path tracked at the controller
//! rate, the filter on `W(q)` over the map's cells keeping it safe; the
//! trajectory, the metrics and a figure are written to `--out`.
//!
//! The steps of a run: the offline phase (the map and its `W(q)`), the
//! route (`plan.rs`), the simulated world and its ground truth, the scan
//! (`scan.rs`) and the rolling window (`window.rs`), the run, the outputs.

mod built_in;
mod plan;
mod scan;
mod window;

use std::cell::RefCell;
use std::path::PathBuf;
use std::time::Instant;

use clap::Parser;
use lbcbf::geometry::{Boundary, World};
use lbcbf::grid::{GridAlignment, MarginMap, MarginSettings};
use lbcbf::lyapunov::Clf;
use lbcbf::map::{
    DistanceField, LidarSettings, MapSettings, OccupancyGrid, free_world, margin_map, window_map,
};
use lbcbf::sim::SimError;
use lbcbf::sim::scenario::{
    FamilySettings, Navigation, RunOutput, ScanFeed, Window, multirotor_model, navigate_multirotor,
    navigate_rover, rover_hw_model,
};
use nalgebra::Vector2;

use crate::map_figure;
use crate::output::{git_revision, trajectory_csv};
use crate::people::People;
use plan::plan;
use scan::Scanner;
use window::Windows;

/// Arguments of `cargo xtask navigate`.
#[derive(Debug, Parser)]
pub struct Args {
    /// The map_server YAML. Absent: the built-in room (8 m x 6 m, a
    /// doorway, boxes), from its lower left to its upper right.
    #[arg(long, requires_all = ["start", "goal"])]
    map: Option<PathBuf>,
    /// Start `X,Y[,THETA]` (m, rad); negative values as typed
    /// (`--start -2.3,8.52`). Required with `--map`.
    #[arg(long, value_parser = parse_pose, allow_hyphen_values = true)]
    start: Option<Pose>,
    /// Goal `X,Y` (m). Required with `--map`.
    #[arg(long, value_parser = parse_pose, allow_hyphen_values = true)]
    goal: Option<Pose>,
    /// The robot model: the TurtleBot-like rover, or the planar multirotor
    /// (the map's y axis as height, gravity along -y; the paper's V-A CLF).
    #[arg(long, default_value = "rover", value_parser = ["rover", "multirotor"])]
    model: String,
    /// Robot radius (m).
    #[arg(long, default_value_t = 0.2)]
    radius: f64,
    /// Extra clearance the planner keeps beyond the radius (m).
    #[arg(long, default_value_t = 0.1)]
    plan_clearance: f64,
    /// Simulated seconds.
    #[arg(long, default_value_t = 120.0)]
    seconds: f64,
    /// Controller rate (Hz).
    #[arg(long, default_value_t = 50.0)]
    rate_hz: f64,
    /// Grid spacing of Q in map cells.
    #[arg(long, default_value_t = 1)]
    spacing_cells: usize,
    /// Output directory.
    #[arg(long, default_value = "target/navigate")]
    out: PathBuf,
    /// A rolling window of this side (m) around the robot instead of the
    /// whole map (re-centred when the robot is a quarter side from its
    /// centre).
    #[arg(long)]
    window: Option<f64>,
    /// Simulate a 2-D LiDAR (360 beams, 6 m, 20 Hz) and feed its returns
    /// that the map does not explain to the filter.
    #[arg(long)]
    scan: bool,
    /// People walking on the map (seen only by the scan).
    #[arg(long, default_value_t = 0)]
    people: usize,
    /// Seed of the people's paths and the range noise.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Fail unless the goal is reached (CI).
    #[arg(long)]
    require_goal: bool,
}

/// `X,Y[,THETA]`.
#[derive(Debug, Clone)]
struct Pose(Vec<f64>);

fn parse_pose(s: &str) -> Result<Pose, String> {
    let v: Result<Vec<f64>, _> = s.split(',').map(|p| p.trim().parse::<f64>()).collect();
    match v {
        Ok(v) if (2..=3).contains(&v.len()) && v.iter().all(|x| x.is_finite()) => Ok(Pose(v)),
        _ => Err(format!(
            "expected X,Y or X,Y,THETA (finite numbers), got {s:?}"
        )),
    }
}

impl Args {
    /// The start and goal positions (the built-in map's by default).
    fn endpoints(&self) -> (Vector2<f64>, Vector2<f64>) {
        let start = self
            .start
            .as_ref()
            .map_or(&built_in::START[..], |p| &p.0[..]);
        let goal = self.goal.as_ref().map_or(&built_in::GOAL[..], |p| &p.0[..]);
        (
            Vector2::new(start[0], start[1]),
            Vector2::new(goal[0], goal[1]),
        )
    }

    /// The start heading, if given (the built-in map's by default).
    fn heading(&self) -> Option<f64> {
        match &self.start {
            Some(p) => p.0.get(2).copied(),
            None => Some(built_in::START[2]),
        }
    }

    /// The map's name in the outputs.
    fn map_name(&self) -> String {
        self.map
            .as_ref()
            .map_or("built-in room".to_string(), |p| p.display().to_string())
    }
}

/// A navigation run of one model (`lbcbf_sim::scenario::navigate_*`).
type NavigateFn = for<'a, 'w> fn(Navigation<'a, 'w>) -> Result<RunOutput, SimError>;

/// Runs `cargo xtask navigate`.
pub fn run(args: &Args) -> Result<(), String> {
    match args.model.as_str() {
        "multirotor" => {
            let (_, clf, _) = multirotor_model().map_err(|e| e.to_string())?;
            run_with(args, clf, FamilySettings::MULTIROTOR, navigate_multirotor)
        }
        _ => {
            let (_, clf) = rover_hw_model().map_err(|e| e.to_string())?;
            run_with(args, clf, FamilySettings::ROVER_HW, navigate_rover)
        }
    }
}

/// The offline phase: the map, its `W(q)` and what they took.
struct Offline {
    grid: OccupancyGrid,
    map: MarginMap,
    margin: MarginSettings,
    settings: MapSettings,
    load_ms: f64,
    w_ms: f64,
}

impl Offline {
    /// Loads the map and builds `W(q)` (over the window at the start, with
    /// `--window`) for `clf` with the family's margin settings.
    fn build<C: Clf<N>, const N: usize>(
        args: &Args,
        clf: &C,
        family: FamilySettings,
    ) -> Result<Self, String> {
        let t0 = Instant::now();
        let grid = match &args.map {
            Some(path) => OccupancyGrid::load(path).map_err(|e| e.to_string())?,
            None => built_in::room()?,
        };
        let load_ms = t0.elapsed().as_secs_f64() * 1e3;
        let margin = MarginSettings {
            alignment: GridAlignment::CellCenters,
            ..family.margin()
        };
        let settings = MapSettings {
            unknown_is_obstacle: true,
            spacing_cells: args.spacing_cells,
        };
        let (start, _) = args.endpoints();
        let t1 = Instant::now();
        let (_, map) = match args.window {
            None => margin_map(&grid, clf, args.radius, &settings, margin),
            Some(size) => window_map(&grid, clf, args.radius, &start, size, &settings, margin),
        }
        .map_err(|e| e.to_string())?;
        let w_ms = t1.elapsed().as_secs_f64() * 1e3;
        Ok(Self {
            grid,
            map,
            margin,
            settings,
            load_ms,
            w_ms,
        })
    }
}

/// The simulated world: the whole map's free part (the same as the margin
/// map's without a window; a window's is only where `W(q)` is built).
fn simulated_world(args: &Args, grid: &OccupancyGrid) -> Result<World, String> {
    let (start, goal) = args.endpoints();
    let (lo, hi) = free_world(grid, args.radius, true)
        .map_err(|e| e.to_string())?
        .bounds();
    World::new(
        [lo.x, lo.y],
        [hi.x, hi.y],
        Vec::new(),
        args.radius,
        Some([start.x, start.y]),
        Some([goal.x, goal.y]),
        Boundary::Walls,
    )
    .map_err(|e| e.to_string())
}

/// The run's settings as its JSON records them.
fn run_settings(args: &Args, lidar: &LidarSettings, rho: f64) -> serde_json::Value {
    serde_json::json!({
        "map": args.map_name(), "model": args.model, "robot_radius": args.radius,
        "plan_clearance": args.plan_clearance, "rate_hz": args.rate_hz,
        "spacing_cells": args.spacing_cells, "horizon": args.seconds,
        "mode": "sampled_data", "unknown_is_obstacle": true, "window": args.window,
        "scan": args.scan, "people": args.people, "seed": args.seed,
        "lidar": args.scan.then(|| serde_json::json!({
            "beams": lidar.beams, "fov": lidar.fov,
            "max_range": lidar.max_range, "range_std": lidar.range_std,
            "rate_hz": lidar.rate_hz, "hit_radius": rho,
        })),
    })
}

/// [`run`] for the model whose CLF is `clf` (its family's margin settings).
fn run_with<C, const N: usize>(
    args: &Args,
    clf: C,
    family: FamilySettings,
    navigate: NavigateFn,
) -> Result<(), String>
where
    C: Clf<N> + Clone + Send + 'static,
{
    let Offline {
        grid,
        map,
        margin,
        settings,
        load_ms,
        w_ms,
    } = Offline::build(args, &clf, family)?;
    let grid = &grid;
    let (start, goal) = args.endpoints();
    let keep = args.radius + args.plan_clearance;
    let field =
        DistanceField::within(grid, true, keep + grid.resolution()).map_err(|e| e.to_string())?;
    let path = plan(grid, &field, keep, start, goal)?;
    let theta0 = args.heading().unwrap_or_else(|| {
        let ahead = path.get(10.min(path.len() - 1)).copied().unwrap_or(goal);
        (ahead.y - start.y).atan2(ahead.x - start.x)
    });
    let world = simulated_world(args, grid)?;
    if args.people > 0 && !args.scan {
        return Err("--people needs --scan (the filter sees people only through the scan)".into());
    }
    let people = RefCell::new(People::new(grid, &field, args.people, args.seed, &start));
    let person_radius = people.borrow().radius;
    let r = args.radius;
    // the ground truth: the robot disk against the cells (brute force) and
    // the people (at their last update)
    let clearance = |t: f64, p: &Vector2<f64>| {
        let cells = grid.clearance(p, r + 1.0, true).min(r + 1.0) - r;
        people
            .borrow()
            .at(t)
            .iter()
            .fold(cells, |c, q| c.min((p - q).norm() - person_radius - r))
    };
    let mut scanner = Scanner::new(grid, &field, &people, args.seed)?;
    let (lidar, rho) = (scanner.settings(), scanner.rho());
    let mut hits = |t: f64, p: &Vector2<f64>| scanner.hits(t, p);
    let scan = args.scan.then(|| ScanFeed {
        period: 1.0 / lidar.rate_hz,
        rho,
        hits: &mut hits,
    });
    let (kept, points) = (map.kept(), map.grid().len());
    let mut windows = Windows::new(grid, &clf, r, args.window, settings, margin);
    let mut rebuild = |p: &Vector2<f64>| windows.rebuild(p);
    let window = args.window.map(|size| Window {
        centre: start,
        recentre: 0.25 * size,
        period: 0.1,
        rebuild: &mut rebuild,
    });
    // a spinner while the run lasts (hidden when stderr is not a terminal)
    let bar = indicatif::ProgressBar::new_spinner();
    bar.set_message(format!(
        "navigating {} ({} s simulated)",
        args.map_name(),
        args.seconds
    ));
    bar.enable_steady_tick(std::time::Duration::from_millis(120));
    let run = navigate(Navigation {
        world,
        map,
        offline_ms: load_ms + w_ms,
        path: path.clone(),
        theta0,
        horizon: args.seconds,
        rate_hz: args.rate_hz,
        clearance: &clearance,
        settings: run_settings(args, &lidar, rho),
        window,
        scan,
    })
    .map_err(|e| e.to_string());
    bar.finish_and_clear();
    let run = run?;
    let summary = serde_json::json!({
        "git_revision": git_revision(),
        "map": args.map_name(),
        "map_cells": map_cells(grid),
        "grid_points": points, "kept_points": kept,
        "load_ms": load_ms, "w_build_ms": w_ms,
        "first_filter_step_ms": load_ms + w_ms,
        "window": args.window,
        "recentre": windows.summary(),
        "map_update_ms": run.metrics.map_update_ms,
        "map_update_is": if args.scan { "the scan update (set_scan)" } else { "the window build" },
        "scans": scanner.scans, "people": args.people,
        "path_points": path.len(),
        "collided": run.metrics.collided, "goal_reached": run.metrics.goal_reached,
        "goal_time": run.metrics.goal_time,
        "min_h": run.metrics.min_h, "min_clearance": run.metrics.min_clearance,
        "input_violations": run.metrics.input_violations,
        "metrics": run.metrics, "settings": run.settings,
    });
    let people = people.borrow();
    let tracks = map_figure::PeopleTracks {
        log: if args.people > 0 { &people.log } else { &[] },
        radius: person_radius,
    };
    write_outputs(args, &run, &summary, grid, &path, tracks)?;
    report(args, &run, grid, [load_ms, w_ms], [kept, points])
}

/// The map's size and cell counts.
fn map_cells(grid: &OccupancyGrid) -> serde_json::Value {
    let (free, occupied, unknown) = grid.counts();
    serde_json::json!({"width": grid.width(), "height": grid.height(),
                       "free": free, "occupied": occupied, "unknown": unknown})
}

/// `navigate.csv`, `navigate.json` and the figure under `--out`.
fn write_outputs(
    args: &Args,
    run: &RunOutput,
    summary: &serde_json::Value,
    grid: &OccupancyGrid,
    path: &[Vector2<f64>],
    tracks: map_figure::PeopleTracks<'_>,
) -> Result<(), String> {
    std::fs::create_dir_all(&args.out).map_err(|e| e.to_string())?;
    std::fs::write(
        args.out.join("navigate.csv"),
        trajectory_csv(run, &run.filtered),
    )
    .map_err(|e| e.to_string())?;
    std::fs::write(
        args.out.join("navigate.json"),
        serde_json::to_string_pretty(summary).map_err(|e| e.to_string())?,
    )
    .map_err(|e| e.to_string())?;
    map_figure::draw(&args.out, run, grid, path, tracks)
}

/// One line on stdout, and the run's verdict: an error on a collision, an
/// input outside `U`, or (with `--require-goal`) a missed goal.
fn report(
    args: &Args,
    run: &RunOutput,
    grid: &OccupancyGrid,
    [load_ms, w_ms]: [f64; 2],
    [kept, points]: [usize; 2],
) -> Result<(), String> {
    let m = &run.metrics;
    println!(
        "navigate {}: {} x {} cells, load {load_ms:.1} ms, W(q) {w_ms:.1} ms ({kept} of {points} points kept); \
         goal {} after {:.1} s, collided {}, min h {:.2e}, min clearance {:.3} m -> {}",
        args.map_name(),
        grid.width(),
        grid.height(),
        if m.goal_reached {
            "reached"
        } else {
            "NOT reached"
        },
        m.goal_time.unwrap_or(m.duration),
        m.collided,
        m.min_h,
        m.min_clearance,
        args.out.display()
    );
    if m.collided || m.input_violations > 0 {
        return Err("the filtered run collided or left U".into());
    }
    if args.require_goal && !m.goal_reached {
        return Err(format!(
            "the goal was not reached within {} s",
            args.seconds
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn negative_poses_parse_as_typed_and_with_an_equals_sign() {
        let typed = vec![
            "x",
            "--map",
            "m.yaml",
            "--start",
            "-2.3,8.52",
            "--goal",
            "-1,-0.5",
        ];
        let joined = vec![
            "x",
            "--map",
            "m.yaml",
            "--start=-2.3,8.52",
            "--goal=-1,-0.5",
        ];
        for argv in [typed, joined] {
            let a = Args::try_parse_from(argv).unwrap();
            assert_eq!(a.start.unwrap().0, vec![-2.3, 8.52]);
            assert_eq!(a.goal.unwrap().0, vec![-1.0, -0.5]);
        }
    }

    #[test]
    fn a_map_needs_its_start_and_goal_and_no_map_is_the_built_in_room() {
        assert!(Args::try_parse_from(["x", "--map", "m.yaml"]).is_err());
        let a = Args::try_parse_from(["x"]).unwrap();
        assert!(a.map.is_none() && a.start.is_none());
        assert_eq!(a.map_name(), "built-in room");
        let (start, goal) = a.endpoints();
        assert_eq!([start.x, start.y, goal.x, goal.y], [0.8, 0.8, 7.0, 5.0]);
    }

    /// What a new user runs first: the built-in room, to the goal, without
    /// a collision (the run's own verdict), its outputs written.
    #[test]
    fn the_built_in_room_reaches_its_goal() {
        let out = std::env::temp_dir().join(format!("lbcbf-navigate-{}", std::process::id()));
        let out_arg = out.display().to_string();
        let args =
            Args::try_parse_from(["x", "--require-goal", "--seconds", "90", "--out", &out_arg])
                .unwrap();
        run(&args).unwrap();
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("navigate.json")).unwrap())
                .unwrap();
        assert_eq!(summary["goal_reached"], true);
        assert_eq!(summary["collided"], false);
        assert!(out.join("navigate.png").exists());
        std::fs::remove_dir_all(&out).unwrap();
    }
}
