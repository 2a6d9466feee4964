//! The figure of a navigation run: the map's cells (occupied dark, unknown
//! light), the planned path, the trajectory coloured by speed, the set `C`
//! at the last sample, and the people (their tracks, and their disks at
//! the snapshot).

use std::path::Path;

use lbcbf::map::{Cell, OccupancyGrid};
use lbcbf::sim::scenario::RunOutput;
use nalgebra::Vector2;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::figures::{XyChart, ensure_font, err, plane_chart, speed_color};

type Res = Result<(), String>;
/// Plane bounds `(x0, x1, y0, y1)` \[m\].
type Bounds = (f64, f64, f64, f64);
/// A cell range `[i0, i1) x [j0, j1)` as `(i0, i1, j0, j1)`.
type CellRange = (usize, usize, usize, usize);

/// The people of a run: their logged positions `(t, one per person)` and
/// their radius (none without `--people`).
#[derive(Debug, Clone, Copy)]
pub struct PeopleTracks<'a> {
    /// `(t, positions)` at every update (empty: no people).
    pub log: &'a [(f64, Vec<Vector2<f64>>)],
    /// Their disks' radius \[m\].
    pub radius: f64,
}

/// A disk of radius `r` at `c` as a polygon in data coordinates.
fn disk(c: &Vector2<f64>, r: f64) -> Vec<(f64, f64)> {
    (0..24)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / 24.0;
            (c.x + r * a.cos(), c.y + r * a.sin())
        })
        .collect()
}

/// Row runs of equal cells in the crop `[i0, i1) x [j0, j1)`, as rectangles.
fn cell_runs(grid: &OccupancyGrid, (i0, i1, j0, j1): CellRange) -> Vec<(Cell, f64, f64, f64, f64)> {
    let (o, res) = (grid.origin(), grid.resolution());
    let mut out = Vec::new();
    for j in j0..j1 {
        let mut i = i0;
        while i < i1 {
            let c = grid.cell(i, j).unwrap_or(Cell::Unknown);
            let mut k = i + 1;
            while k < i1 && grid.cell(k, j) == Some(c) {
                k += 1;
            }
            if c != Cell::Free {
                out.push((
                    c,
                    o.x + i as f64 * res,
                    o.y + j as f64 * res,
                    o.x + k as f64 * res,
                    o.y + (j + 1) as f64 * res,
                ));
            }
            i = k;
        }
    }
    out
}

/// The crop of the figure: the path and the trajectory with 1.5 m around,
/// square, as plane bounds `(x0, x1, y0, y1)` and the grid's cell range.
fn crop(xs: &[(f64, f64)], path: &[Vector2<f64>], grid: &OccupancyGrid) -> (Bounds, CellRange) {
    let pts = xs.iter().copied().chain(path.iter().map(|p| (p.x, p.y)));
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for (x, y) in pts {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    let half = 0.5 * (x1 - x0).max(y1 - y0) + 1.5;
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let (x0, x1, y0, y1) = (cx - half, cx + half, cy - half, cy + half);
    let (o, res) = (grid.origin(), grid.resolution());
    let idx = |v: f64, o: f64, n: usize| (((v - o) / res).floor().max(0.0) as usize).min(n);
    let cells = (
        idx(x0, o.x, grid.width()),
        (idx(x1, o.x, grid.width()) + 1).min(grid.width()),
        idx(y0, o.y, grid.height()),
        (idx(y1, o.y, grid.height()) + 1).min(grid.height()),
    );
    ((x0, x1, y0, y1), cells)
}

/// The set `C` at the snapshot, as the cells where the union's `h >= 0`.
fn draw_safe_set<DB: DrawingBackend>(chart: &mut XyChart<'_, DB>, run: &RunOutput) -> Res {
    let Some(s) = &run.snapshot else {
        return Ok(());
    };
    let [a0, a1, b0, b1] = s.extent;
    let (dx, dy) = ((a1 - a0) / s.nx as f64, (b1 - b0) / s.ny as f64);
    let cells = (0..s.nx * s.ny).filter(|&k| s.h_union[k] >= 0.0).map(|k| {
        let (i, j) = (k % s.nx, k / s.nx);
        let (a, b) = (a0 + i as f64 * dx, b0 + j as f64 * dy);
        Rectangle::new([(a, b), (a + dx, b + dy)], RGBColor(190, 215, 245).filled())
    });
    chart
        .draw_series(cells)
        .map_err(err)?
        .label(format!("C at t = {:.1} s (this velocity, attitude)", s.t))
        .legend(|(x, y)| {
            Rectangle::new(
                [(x, y - 4), (x + 12, y + 4)],
                RGBColor(190, 215, 245).filled(),
            )
        });
    Ok(())
}

/// The map's occupied (dark) and unknown (light) cells in the crop.
fn draw_cells<DB: DrawingBackend>(
    chart: &mut XyChart<'_, DB>,
    grid: &OccupancyGrid,
    crop: CellRange,
) -> Res {
    let runs = cell_runs(grid, crop);
    chart
        .draw_series(runs.iter().map(|&(c, a, b, e, f)| {
            let color = if c == Cell::Occupied {
                RGBColor(40, 40, 40)
            } else {
                RGBColor(185, 185, 185)
            };
            Rectangle::new([(a, b), (e, f)], color.filled())
        }))
        .map_err(err)?;
    Ok(())
}

/// The planned path and the trajectory coloured by speed.
fn draw_motion<DB: DrawingBackend>(
    chart: &mut XyChart<'_, DB>,
    run: &RunOutput,
    xs: &[(f64, f64)],
    path: &[Vector2<f64>],
) -> Res {
    chart
        .draw_series(LineSeries::new(
            path.iter().map(|p| (p.x, p.y)),
            RGBColor(230, 120, 0).stroke_width(2),
        ))
        .map_err(err)?
        .label("A* path")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 12, y)], RGBColor(230, 120, 0)));
    let vmax = run.speed.iter().copied().fold(1e-9, f64::max);
    chart
        .draw_series(xs.windows(2).zip(&run.speed).map(|(w, &v)| {
            PathElement::new(vec![w[0], w[1]], speed_color(v / vmax).stroke_width(3))
        }))
        .map_err(err)?
        .label(format!("trajectory (colour: speed, max {vmax:.2} m/s)"))
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 12, y)], speed_color(0.7)));
    Ok(())
}

/// The people's tracks, and their disks at the snapshot.
fn draw_people<DB: DrawingBackend>(
    chart: &mut XyChart<'_, DB>,
    run: &RunOutput,
    people: PeopleTracks<'_>,
) -> Res {
    let violet = RGBColor(150, 60, 170);
    let count = people.log.first().map_or(0, |(_, p)| p.len());
    for k in 0..count {
        let track = people
            .log
            .iter()
            .filter_map(|(_, p)| p.get(k))
            .map(|p| (p.x, p.y));
        let series = chart
            .draw_series(LineSeries::new(track, violet.mix(0.6).stroke_width(1)))
            .map_err(err)?;
        if k == 0 {
            series
                .label(format!("people's tracks ({count}); disks at the snapshot"))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 12, y)], violet));
        }
    }
    if let (Some(s), false) = (&run.snapshot, people.log.is_empty()) {
        let at = people
            .log
            .partition_point(|(t, _)| *t <= s.t)
            .saturating_sub(1);
        chart
            .draw_series(
                people.log[at]
                    .1
                    .iter()
                    .map(|c| Polygon::new(disk(c, people.radius), violet.filled())),
            )
            .map_err(err)?;
    }
    Ok(())
}

/// The figure, layer by layer: `C`, the cells, the path and trajectory,
/// the people, the start and goal, the legend.
fn figure<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    run: &RunOutput,
    grid: &OccupancyGrid,
    path: &[Vector2<f64>],
    people: PeopleTracks<'_>,
) -> Res {
    root.fill(&WHITE).map_err(err)?;
    // the position's state indices (rover [0, 1], multirotor [0, 2])
    let (ix, iy) = match run.position_indices[..] {
        [a, b] => (a, b),
        _ => (0, 1),
    };
    let xs: Vec<(f64, f64)> = run
        .filtered
        .samples
        .iter()
        .map(|s| (s.x[ix], s.x[iy]))
        .collect();
    let ((x0, x1, y0, y1), cells) = crop(&xs, path, grid);
    let caption = format!(
        "navigate: goal {} in {:.1} s, min clearance {:.3} m",
        if run.metrics.goal_reached {
            "reached"
        } else {
            "not reached"
        },
        run.metrics.goal_time.unwrap_or(run.metrics.duration),
        run.metrics.min_clearance
    );
    let mut chart = plane_chart(&root, caption, (x0, x1), (y0, y1))?;
    draw_safe_set(&mut chart, run)?;
    draw_cells(&mut chart, grid, cells)?;
    draw_motion(&mut chart, run, &xs, path)?;
    draw_people(&mut chart, run, people)?;
    if let (Some(s), Some(g)) = (run.world.start(), run.world.goal()) {
        chart
            .draw_series([
                Circle::new((s.x, s.y), 5, GREEN.filled()),
                Circle::new((g.x, g.y), 5, RED.filled()),
            ])
            .map_err(err)?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)
}

/// Writes `navigate.png` and `navigate.svg` into `dir`.
pub fn draw(
    dir: &Path,
    run: &RunOutput,
    grid: &OccupancyGrid,
    path: &[Vector2<f64>],
    people: PeopleTracks<'_>,
) -> Res {
    ensure_font()?;
    figure(
        SVGBackend::new(&dir.join("navigate.svg"), (900, 900)).into_drawing_area(),
        run,
        grid,
        path,
        people,
    )?;
    figure(
        BitMapBackend::new(&dir.join("navigate.png"), (900, 900)).into_drawing_area(),
        run,
        grid,
        path,
        people,
    )
}
