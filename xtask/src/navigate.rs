//! `cargo xtask navigate`: the rover on a ROS map_server map. A* on the map
//! (the robot radius plus a clearance), the path tracked at the controller
//! rate, the filter on `W(q)` over the map's cells keeping it safe; the
//! trajectory, the metrics and a figure are written to `--out`.

use std::path::PathBuf;
use std::time::Instant;

use clap::Parser;
use lbcbf::geometry::{Boundary, World};
use lbcbf::grid::GridAlignment;
use lbcbf::lyapunov::Clf;
use lbcbf::map::{
    DistanceField, MapSettings, OccupancyGrid, RollingWindow, free_world, margin_map, window_map,
};
use lbcbf::sim::SimError;
use lbcbf::sim::scenario::{
    FamilySettings, Navigation, RunOutput, Window, multirotor_model, navigate_multirotor,
    navigate_rover, rover_hw_model,
};
use nalgebra::Vector2;
use pathfinding::prelude::astar;

use std::cell::RefCell;

use lbcbf::map::{Lidar, LidarSettings};
use lbcbf::sim::scenario::ScanFeed;

use crate::map_figure;
use crate::output::{git_revision, trajectory_csv};
use crate::people::People;

/// Arguments of `cargo xtask navigate`.
#[derive(Debug, Parser)]
pub struct Args {
    /// The map_server YAML.
    #[arg(long)]
    map: PathBuf,
    /// Start `X,Y[,THETA]` (m, rad); negative values as typed
    /// (`--start -2.3,8.52`).
    #[arg(long, value_parser = parse_pose, allow_hyphen_values = true)]
    start: Pose,
    /// Goal `X,Y` (m).
    #[arg(long, value_parser = parse_pose, allow_hyphen_values = true)]
    goal: Pose,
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

/// A* over the free cells (8-connected; a cell is free when its centre is
/// at least `keep` from every obstacle cell), with a cost that prefers
/// clearance. Returns the cell centres from `start` to `goal`.
fn plan(
    grid: &OccupancyGrid,
    field: &DistanceField,
    keep: f64,
    start: Vector2<f64>,
    goal: Vector2<f64>,
) -> Result<Vec<Vector2<f64>>, String> {
    let res = grid.resolution();
    let centre =
        |i: i64, j: i64| grid.origin() + Vector2::new(i as f64 + 0.5, j as f64 + 0.5) * res;
    let clearance = |i: i64, j: i64| -> f64 {
        if i < 0 || j < 0 || i >= grid.width() as i64 || j >= grid.height() as i64 {
            return 0.0;
        }
        field.at(&centre(i, j)).unwrap_or(0.0)
    };
    let cell_of = |p: Vector2<f64>| {
        let r = (p - grid.origin()) / res;
        (r.x.floor() as i64, r.y.floor() as i64)
    };
    let (s, g) = (cell_of(start), cell_of(goal));
    for (what, c, p) in [("start", s, start), ("goal", g, goal)] {
        let e = clearance(c.0, c.1);
        if e < keep {
            return Err(format!(
                "the {what} ({:.2}, {:.2}) is not free: its cell is {e:.3} m from the nearest obstacle cell, \
                 the robot needs {keep:.3} m (radius + planner clearance)",
                p.x, p.y
            ));
        }
    }
    // costs in millimetres; near obstacles a step costs up to 3x
    let cost = |i: i64, j: i64, diag: bool| -> u64 {
        let step = if diag { std::f64::consts::SQRT_2 } else { 1.0 } * res * 1000.0;
        let e = clearance(i, j);
        (step * (1.0 + 2.0 * (-(e - keep) / 0.3).exp())) as u64
    };
    let result = astar(
        &s,
        |&(i, j)| {
            let mut next = Vec::with_capacity(8);
            for (di, dj) in [
                (1, 0),
                (-1, 0),
                (0, 1),
                (0, -1),
                (1, 1),
                (1, -1),
                (-1, 1),
                (-1, -1),
            ] {
                let (a, b) = (i + di, j + dj);
                if clearance(a, b) >= keep {
                    next.push(((a, b), cost(a, b, di != 0 && dj != 0)));
                }
            }
            next
        },
        |&(i, j)| {
            let d = (((i - g.0).pow(2) + (j - g.1).pow(2)) as f64).sqrt();
            (d * res * 1000.0) as u64
        },
        |&c| c == g,
    );
    let (cells, _) = result.ok_or_else(|| {
        format!(
            "no path from ({:.2}, {:.2}) to ({:.2}, {:.2}) keeping {keep:.2} m from obstacle cells",
            start.x, start.y, goal.x, goal.y
        )
    })?;
    let mut path: Vec<Vector2<f64>> = cells.iter().map(|&(i, j)| centre(i, j)).collect();
    if let Some(first) = path.first_mut() {
        *first = start;
    }
    Ok(path)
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
    let t0 = Instant::now();
    let grid = OccupancyGrid::load(&args.map).map_err(|e| e.to_string())?;
    let load_ms = t0.elapsed().as_secs_f64() * 1e3;
    let margin = lbcbf::grid::MarginSettings {
        alignment: GridAlignment::CellCenters,
        ..family.margin()
    };
    let settings = MapSettings {
        unknown_is_obstacle: true,
        spacing_cells: args.spacing_cells,
    };
    let (start, goal) = (
        Vector2::new(args.start.0[0], args.start.0[1]),
        Vector2::new(args.goal.0[0], args.goal.0[1]),
    );
    let t1 = Instant::now();
    let (_, map) = match args.window {
        None => margin_map(&grid, &clf, args.radius, &settings, margin),
        Some(size) => window_map(&grid, &clf, args.radius, &start, size, &settings, margin),
    }
    .map_err(|e| e.to_string())?;
    let w_ms = t1.elapsed().as_secs_f64() * 1e3;
    let keep = args.radius + args.plan_clearance;
    let field =
        DistanceField::within(&grid, true, keep + grid.resolution()).map_err(|e| e.to_string())?;
    let path = plan(&grid, &field, keep, start, goal)?;
    let theta0 = args.start.0.get(2).copied().unwrap_or_else(|| {
        let ahead = path.get(10.min(path.len() - 1)).copied().unwrap_or(goal);
        (ahead.y - start.y).atan2(ahead.x - start.x)
    });
    // the simulated world: the whole map's free part (the same as the
    // margin map's without a window; a window's is only where W(q) is built)
    let (lo, hi) = free_world(&grid, args.radius, true)
        .map_err(|e| e.to_string())?
        .bounds();
    let world = World::new(
        [lo.x, lo.y],
        [hi.x, hi.y],
        Vec::new(),
        args.radius,
        Some([start.x, start.y]),
        Some([goal.x, goal.y]),
        Boundary::Walls,
    )
    .map_err(|e| e.to_string())?;
    let r = args.radius;
    // the ground truth: the robot disk against the cells, by brute force
    if args.people > 0 && !args.scan {
        return Err("--people needs --scan (the filter sees people only through the scan)".into());
    }
    let people = RefCell::new(People::new(&grid, &field, args.people, args.seed, &start));
    let person_radius = people.borrow().radius;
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
    let settings_lidar = LidarSettings::default();
    let mut lidar = Lidar::new(settings_lidar).map_err(|e| e.to_string())?;
    let rho = 3.0 * settings_lidar.range_std + 0.5 * grid.resolution();
    let mut noise_state = args.seed.wrapping_add(0x5EED) | 1;
    let mut uniform = move || {
        noise_state ^= noise_state << 13;
        noise_state ^= noise_state >> 7;
        noise_state ^= noise_state << 17;
        ((noise_state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    // a standard normal, clipped at 3 sigma (the hit disks' radius bounds it)
    let mut normal = move || {
        let (u1, u2) = (uniform(), uniform());
        ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()).clamp(-3.0, 3.0)
    };
    let mut scanned = 0usize;
    let mut hits = |t: f64, p: &Vector2<f64>| -> Vec<Vector2<f64>> {
        people.borrow_mut().step(&grid, &field, t, p);
        let disks = people.borrow().disks();
        lidar.scan(&grid, true, p, 0.0, &disks, &mut normal);
        scanned += 1;
        // the returns the map explains are in its field already
        lidar
            .hits()
            .iter()
            .copied()
            .filter(|h| grid.clearance(h, rho + grid.resolution(), true) > rho + grid.resolution())
            .collect()
    };
    let scan = args.scan.then(|| ScanFeed {
        period: 1.0 / settings_lidar.rate_hz,
        rho,
        hits: &mut hits,
    });
    let (free, occupied, unknown) = grid.counts();
    let (width, height) = (grid.width(), grid.height());
    let kept = map.kept();
    let points = map.grid().len();
    // the rolling window's whole-map distance field, computed once on a
    // second thread while the first (one-shot) window drives. The first
    // re-centre waits for it: the simulation runs faster than real time,
    // and a robot needs seconds to leave the first window's centre by a
    // quarter of its side, where the field takes a fraction of one (the
    // wait is not counted as the re-centre's time; if the field fails, a
    // one-shot window)
    let mut field_job = args.window.map(|size| {
        let (g, c) = (grid.clone(), clf.clone());
        std::thread::spawn(move || {
            let t = Instant::now();
            RollingWindow::new(g, &c, r, size, settings, margin)
                .map(|w| (w, t.elapsed().as_secs_f64() * 1e3))
        })
    });
    let mut rolling: Option<RollingWindow> = None;
    let mut field_ms = None;
    let mut recentres: Vec<(f64, bool)> = Vec::new();
    let mut rebuild = |p: &Vector2<f64>| {
        if rolling.is_none()
            && let Some(Ok(Ok((w, ms)))) = field_job.take().map(|j| j.join())
        {
            rolling = Some(w);
            field_ms = Some(ms);
        }
        let t = Instant::now();
        let built = match &rolling {
            Some(w) => w.at(&clf, p),
            None => window_map(
                &grid,
                &clf,
                r,
                p,
                args.window.unwrap_or(f64::INFINITY),
                &settings,
                margin,
            ),
        };
        recentres.push((t.elapsed().as_secs_f64() * 1e3, rolling.is_some()));
        built.ok().map(|(_, m)| m)
    };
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
        args.map.display(),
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
        settings: serde_json::json!({
            "map": args.map.display().to_string(), "model": args.model, "robot_radius": r,
            "plan_clearance": args.plan_clearance, "rate_hz": args.rate_hz,
            "spacing_cells": args.spacing_cells, "horizon": args.seconds,
            "mode": "sampled_data", "unknown_is_obstacle": true, "window": args.window,
            "scan": args.scan, "people": args.people, "seed": args.seed,
            "lidar": args.scan.then(|| serde_json::json!({
                "beams": settings_lidar.beams, "fov": settings_lidar.fov,
                "max_range": settings_lidar.max_range, "range_std": settings_lidar.range_std,
                "rate_hz": settings_lidar.rate_hz, "hit_radius": rho,
            })),
        }),
        window,
        scan,
    })
    .map_err(|e| e.to_string());
    bar.finish_and_clear();
    let run = run?;
    std::fs::create_dir_all(&args.out).map_err(|e| e.to_string())?;
    std::fs::write(
        args.out.join("navigate.csv"),
        trajectory_csv(&run, &run.filtered),
    )
    .map_err(|e| e.to_string())?;
    let m = &run.metrics;
    let mut rolled: Vec<f64> = recentres.iter().filter(|r| r.1).map(|r| r.0).collect();
    rolled.sort_by(f64::total_cmp);
    let recentre = serde_json::json!({
        "count": recentres.len(),
        "from_the_whole_map_field": rolled.len(),
        "median_ms": rolled.get(rolled.len() / 2),
        "max_ms": rolled.last(),
        "one_shot_ms": recentres.iter().filter(|r| !r.1).map(|r| r.0).collect::<Vec<_>>(),
        "whole_map_field_ms": field_ms,
    });
    let summary = serde_json::json!({
        "git_revision": git_revision(),
        "map": args.map.display().to_string(),
        "map_cells": {"width": width, "height": height,
                      "free": free, "occupied": occupied, "unknown": unknown},
        "grid_points": points, "kept_points": kept,
        "load_ms": load_ms, "w_build_ms": w_ms,
        "first_filter_step_ms": load_ms + w_ms,
        "window": args.window,
        "recentre": recentre,
        "map_update_ms": m.map_update_ms,
        "map_update_is": if args.scan { "the scan update (set_scan)" } else { "the window build" },
        "scans": scanned, "people": args.people,
        "path_points": path.len(),
        "collided": m.collided, "goal_reached": m.goal_reached, "goal_time": m.goal_time,
        "min_h": m.min_h, "min_clearance": m.min_clearance,
        "input_violations": m.input_violations,
        "metrics": m, "settings": run.settings,
    });
    std::fs::write(
        args.out.join("navigate.json"),
        serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?,
    )
    .map_err(|e| e.to_string())?;
    let people = people.borrow();
    let tracks = map_figure::PeopleTracks {
        log: if args.people > 0 { &people.log } else { &[] },
        radius: person_radius,
    };
    map_figure::draw(&args.out, &run, &grid, &path, tracks)?;
    println!(
        "navigate {}: {} x {} cells, load {load_ms:.1} ms, W(q) {w_ms:.1} ms ({kept} of {points} points kept); \
         goal {} after {:.1} s, collided {}, min h {:.2e}, min clearance {:.3} m -> {}",
        args.map.display(),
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
            assert_eq!(a.start.0, vec![-2.3, 8.52]);
            assert_eq!(a.goal.0, vec![-1.0, -0.5]);
        }
    }
}
