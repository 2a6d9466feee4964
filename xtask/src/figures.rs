//! Figures (plotters, SVG and PNG with a bundled font) showing what the
//! paper's figures show: the world and trajectories coloured by speed
//! (Fig. 4, 7), `h` and the inputs against time with the bounds (Fig. 5, 6,
//! 8), and the sets `C_q` at a snapshot (Fig. 9, middle).

use std::path::Path;
use std::sync::OnceLock;

use lbcbf::geometry::{Obstacle, ObstacleShape, World};
use lbcbf::sim::Trajectory;
use lbcbf::sim::scenario::RunOutput;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};

static FONT: OnceLock<Result<(), String>> = OnceLock::new();

pub(crate) fn ensure_font() -> Result<(), String> {
    FONT.get_or_init(|| {
        register_font(
            "sans-serif",
            FontStyle::Normal,
            include_bytes!("../assets/DejaVuSans.ttf"),
        )
        .map_err(|_| "bundled font rejected".to_string())
    })
    .clone()
}

/// A viridis-like colour for `s` in `[0, 1]`.
pub(crate) fn speed_color(s: f64) -> RGBColor {
    const STOPS: [(f64, (u8, u8, u8)); 5] = [
        (0.0, (68, 1, 84)),
        (0.25, (59, 82, 139)),
        (0.5, (33, 145, 140)),
        (0.75, (94, 201, 98)),
        (1.0, (253, 231, 37)),
    ];
    let s = s.clamp(0.0, 1.0);
    for w in STOPS.windows(2) {
        let ((a, ca), (b, cb)) = (w[0], w[1]);
        if s <= b {
            let f = (s - a) / (b - a);
            let mix = |x: u8, y: u8| (x as f64 + f * (y as f64 - x as f64)).round() as u8;
            return RGBColor(mix(ca.0, cb.0), mix(ca.1, cb.1), mix(ca.2, cb.2));
        }
    }
    RGBColor(253, 231, 37)
}

type Res = Result<(), String>;

pub(crate) fn err<E: std::fmt::Debug>(e: E) -> String {
    format!("plotting: {e:?}")
}

/// A chart of two continuous axes (time or the plane).
pub(crate) type XyChart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// One time-series panel: caption, `t` on the x axis up to `t_max`, the
/// y range and its label, the mesh drawn.
fn time_panel<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    caption: &str,
    caption_size: u32,
    y_desc: &str,
    t_max: f64,
    y: std::ops::Range<f64>,
) -> Result<XyChart<'a, DB>, String> {
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", caption_size))
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_max, y)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("t [s]")
        .y_desc(y_desc)
        .draw()
        .map_err(err)?;
    Ok(chart)
}

/// Dashed horizontal lines at `levels` over `[0, t_max]` (bounds, walls).
fn dashed_levels<DB: DrawingBackend>(
    chart: &mut XyChart<'_, DB>,
    levels: [f64; 2],
    t_max: f64,
) -> Res {
    for b in levels {
        chart
            .draw_series(DashedLineSeries::new(
                vec![(0.0, b), (t_max, b)],
                5,
                4,
                BLACK.stroke_width(1),
            ))
            .map_err(err)?;
    }
    Ok(())
}

/// The legend box of a chart, in the corner where it hides the least.
fn legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
) -> Res {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(err)
}

/// A vertical colour bar for the speed, `0` to `vmax`, with ticks, and a
/// legend drawn below it (outside the map, so it hides nothing).
fn speed_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    vmax: f64,
    entries: &[(&str, RGBColor)],
) -> Res {
    let (w, h) = area.dim_in_pixel();
    let (top, bottom) = (40i32, (h as i32 * 55) / 100);
    let (x0, x1) = (12i32, 34i32);
    area.draw(&Text::new("speed [m/s]", (6, 14), ("sans-serif", 15)))
        .map_err(err)?;
    let span = (bottom - top).max(1);
    for k in 0..span {
        let s = 1.0 - k as f64 / span as f64;
        area.draw(&Rectangle::new(
            [(x0, top + k), (x1, top + k + 1)],
            speed_color(s).filled(),
        ))
        .map_err(err)?;
    }
    area.draw(&Rectangle::new(
        [(x0, top), (x1, bottom)],
        BLACK.stroke_width(1),
    ))
    .map_err(err)?;
    for i in 0..=4 {
        let f = i as f64 / 4.0;
        let y = bottom - (f * span as f64).round() as i32;
        area.draw(&PathElement::new(vec![(x1, y), (x1 + 5, y)], BLACK))
            .map_err(err)?;
        area.draw(&Text::new(
            format!("{:.2}", f * vmax),
            (x1 + 8, y - 7),
            ("sans-serif", 13),
        ))
        .map_err(err)?;
    }
    let mut y = bottom + 30;
    for (label, color) in entries {
        area.draw(&Circle::new((x0 + 6, y + 6), 5, color.filled()))
            .map_err(err)?;
        area.draw(&Text::new(*label, (x0 + 18, y), ("sans-serif", 13)))
            .map_err(err)?;
        y += 22;
    }
    let _ = w;
    Ok(())
}

fn obstacle_polygon(o: &Obstacle) -> Vec<(f64, f64)> {
    match &o.shape {
        ObstacleShape::Ball { radius } => (0..48)
            .map(|k| {
                let a = k as f64 / 48.0 * std::f64::consts::TAU;
                (
                    o.center[0] + radius * a.cos(),
                    o.center[1] + radius * a.sin(),
                )
            })
            .collect(),
        _ => o
            .world_vertices()
            .unwrap_or_default()
            .iter()
            .map(|v| (v.x, v.y))
            .collect(),
    }
}

fn draw_obstacles<DB: DrawingBackend>(
    chart: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    world: &World,
    color: RGBColor,
) -> Res {
    for o in world.obstacles() {
        chart
            .draw_series(std::iter::once(Polygon::new(
                obstacle_polygon(o),
                color.filled(),
            )))
            .map_err(err)?;
    }
    Ok(())
}

fn xy(run: &RunOutput, traj: &Trajectory) -> Vec<(f64, f64)> {
    let (i, j) = (
        run.position_indices[0],
        run.position_indices.get(1).copied(),
    );
    traj.samples
        .iter()
        .map(|s| (s.x[i], j.map_or(s.t, |j| s.x[j])))
        .collect()
}

/// A chart of the plane `[x0, x1] x [y0, y1]` in metres, with its caption
/// and axis labels.
pub(crate) fn plane_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    caption: String,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> Result<XyChart<'a, DB>, String> {
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(45)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("x [m]")
        .y_desc("y [m]")
        .disable_mesh()
        .draw()
        .map_err(err)?;
    Ok(chart)
}

fn world_figure<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, run: &RunOutput) -> Res {
    root.fill(&WHITE).map_err(err)?;
    let (lo, hi) = run.world.bounds();
    let vmax = run.speed.iter().cloned().fold(1e-9, f64::max);
    let (w, _) = root.dim_in_pixel();
    let (map_area, side) = root.split_horizontally(w.saturating_sub(150));
    let mut chart = plane_chart(
        &map_area,
        format!("{}: trajectory coloured by speed", run.name),
        (lo.x, hi.x),
        (lo.y, hi.y),
    )?;
    draw_obstacles(&mut chart, &run.world, RGBColor(150, 150, 150))?;
    let mut entries: Vec<(&str, RGBColor)> = vec![("obstacle", RGBColor(150, 150, 150))];
    if let Some(u) = &run.unfiltered {
        let pts = xy(run, u);
        chart
            .draw_series(
                pts.iter()
                    .step_by(3)
                    .map(|p| Circle::new(*p, 1, RED.filled())),
            )
            .map_err(err)?;
        entries.push(("unfiltered", RED));
    }
    let pts = xy(run, &run.filtered);
    for (k, w) in pts.windows(2).enumerate() {
        let c = speed_color(run.speed[k] / vmax);
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![w[0], w[1]],
                c.stroke_width(3),
            )))
            .map_err(err)?;
    }
    if let Some(s) = pts.first() {
        chart
            .draw_series(std::iter::once(Circle::new(*s, 6, GREEN.filled())))
            .map_err(err)?;
        entries.push(("start", GREEN));
    }
    if let Some(g) = run.world.goal() {
        chart
            .draw_series(std::iter::once(TriangleMarker::new(
                (g.x, g.y),
                8,
                BLUE.filled(),
            )))
            .map_err(err)?;
        entries.push(("goal", BLUE));
    }
    speed_bar(&side, vmax, &entries)?;
    root.present().map_err(err)
}

fn series_figure<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, run: &RunOutput) -> Res {
    root.fill(&WHITE).map_err(err)?;
    let traj = &run.filtered;
    let t_max = traj.samples.last().map_or(1.0, |s| s.t).max(1e-3);
    let m = run.input_names.len();
    let panels = root.split_evenly((1 + m + usize::from(run.position_indices.len() == 1), 1));
    // h
    let hs: Vec<(f64, f64)> = traj.samples.iter().map(|s| (s.t, s.h_max)).collect();
    let ha: Vec<(f64, f64)> = traj.samples.iter().map(|s| (s.t, s.h_active)).collect();
    let hmax = hs.iter().map(|p| p.1).fold(1e-9, f64::max);
    let hmin = hs.iter().map(|p| p.1).fold(0.0, f64::min);
    let mut chart = time_panel(
        &panels[0],
        &format!(
            "{}: h = max_q h_q (min {:.2e})",
            run.name, run.metrics.min_h
        ),
        18,
        "h",
        t_max,
        (hmin - 0.05 * hmax)..(1.05 * hmax),
    )?;
    chart
        .draw_series(LineSeries::new(ha, RGBColor(255, 160, 0).stroke_width(1)))
        .map_err(err)?
        .label("h_j (active)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RGBColor(255, 160, 0)));
    chart
        .draw_series(LineSeries::new(hs, BLUE.stroke_width(2)))
        .map_err(err)?
        .label("h")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
    chart
        .draw_series(LineSeries::new(
            vec![(0.0, 0.0), (t_max, 0.0)],
            BLACK.stroke_width(1),
        ))
        .map_err(err)?;
    legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    // inputs
    for k in 0..m {
        let (lo, hi) = (
            run.input_lower.get(k).copied().unwrap_or(-1.0),
            run.input_upper.get(k).copied().unwrap_or(1.0),
        );
        let pad = 0.15 * (hi - lo);
        let mut chart = time_panel(
            &panels[1 + k],
            &format!("input {} (bounds dashed)", run.input_names[k]),
            16,
            run.input_names[k].as_str(),
            t_max,
            (lo - pad)..(hi + pad),
        )?;
        let uref: Vec<(f64, f64)> = traj
            .samples
            .iter()
            .map(|s| (s.t, s.u_ref[k].clamp(lo - pad, hi + pad)))
            .collect();
        let u: Vec<(f64, f64)> = traj.samples.iter().map(|s| (s.t, s.u[k])).collect();
        chart
            .draw_series(LineSeries::new(
                uref,
                RGBColor(200, 200, 200).stroke_width(1),
            ))
            .map_err(err)?
            .label("reference")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RGBColor(200, 200, 200)));
        chart
            .draw_series(LineSeries::new(u, RED.stroke_width(1)))
            .map_err(err)?
            .label("filtered")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
        dashed_levels(&mut chart, [lo, hi], t_max)?;
        legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    }
    // 1-D scenarios: the position against time with the walls (Fig. 6)
    if run.position_indices.len() == 1 {
        let (lo, hi) = run.world.bounds();
        let i = run.position_indices[0];
        let mut chart = time_panel(
            &panels[1 + m],
            "position (walls dashed)",
            16,
            "p [m]",
            t_max,
            (lo.x - 0.5)..(hi.x + 0.5),
        )?;
        if let Some(u) = &run.unfiltered {
            chart
                .draw_series(LineSeries::new(
                    u.samples.iter().map(|s| (s.t, s.x[i])),
                    RED.stroke_width(1),
                ))
                .map_err(err)?
                .label("unfiltered")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
        }
        chart
            .draw_series(LineSeries::new(
                traj.samples.iter().map(|s| (s.t, s.x[i])),
                BLUE.stroke_width(2),
            ))
            .map_err(err)?
            .label("filtered")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
        dashed_levels(&mut chart, [lo.x, hi.x], t_max)?;
        legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    }
    root.present().map_err(err)
}

fn snapshot_figure<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, run: &RunOutput) -> Res {
    let Some(s) = &run.snapshot else {
        return Ok(());
    };
    root.fill(&WHITE).map_err(err)?;
    let [x0, x1, y0, y1] = s.extent;
    let mut chart = plane_chart(
        &root,
        format!("{}: the sets C_q at t = {:.2} s", run.name, s.t),
        (x0, x1),
        (y0, y1),
    )?;
    let (dx, dy) = ((x1 - x0) / s.nx as f64, (y1 - y0) / s.ny as f64);
    let cells = (0..s.nx * s.ny).filter_map(|k| {
        let (i, j) = (k % s.nx, k / s.nx);
        let c = if s.h_active[k] >= 0.0 {
            RGBColor(70, 130, 220)
        } else if s.h_union[k] >= 0.0 {
            RGBColor(190, 215, 245)
        } else {
            return None;
        };
        let (a, b) = (x0 + i as f64 * dx, y0 + j as f64 * dy);
        Some(Rectangle::new([(a, b), (a + dx, b + dy)], c.filled()))
    });
    chart.draw_series(cells).map_err(err)?;
    draw_obstacles(&mut chart, &run.final_world, RGBColor(120, 120, 120))?;
    let r = run.final_world.robot_radius();
    let robot: Vec<(f64, f64)> = (0..40)
        .map(|k| {
            let a = k as f64 / 40.0 * std::f64::consts::TAU;
            (s.robot[0] + r * a.cos(), s.robot[1] + r * a.sin())
        })
        .collect();
    chart
        .draw_series(std::iter::once(Polygon::new(robot, RED.mix(0.6).filled())))
        .map_err(err)?
        .label("robot")
        .legend(|(x, y)| Circle::new((x + 10, y), 4, RED.filled()));
    chart
        .draw_series(std::iter::once(Cross::new(
            (s.q_active[0], s.q_active[1]),
            6,
            BLACK.stroke_width(2),
        )))
        .map_err(err)?
        .label("active q (dark: C_q, light: C at this v, theta)")
        .legend(|(x, y)| Cross::new((x + 10, y), 4, BLACK));
    legend(&mut chart, SeriesLabelPosition::LowerRight)?;
    root.present().map_err(err)
}

/// A figure kind: its name, whether a run has it, its size in pixels.
type FigureKind = (&'static str, fn(&RunOutput) -> bool, (u32, u32));

/// Draws every figure of a run into `dir` as SVG and PNG.
pub fn draw_all(dir: &Path, run: &RunOutput) -> Res {
    ensure_font()?;
    let figs: [FigureKind; 3] = [
        ("world", |r| r.position_indices.len() == 2, (800, 800)),
        ("timeseries", |_| true, (1000, 900)),
        ("snapshot", |r| r.snapshot.is_some(), (800, 800)),
    ];
    for (kind, wanted, size) in figs {
        if !wanted(run) {
            continue;
        }
        let svg = dir.join(format!("{}-{kind}.svg", run.name));
        let png = dir.join(format!("{}-{kind}.png", run.name));
        let draw = |kind: &str| -> Res {
            {
                let root = SVGBackend::new(&svg, size).into_drawing_area();
                match kind {
                    "world" => world_figure(root, run)?,
                    "timeseries" => series_figure(root, run)?,
                    _ => snapshot_figure(root, run)?,
                }
            }
            let root = BitMapBackend::new(&png, size).into_drawing_area();
            match kind {
                "world" => world_figure(root, run),
                "timeseries" => series_figure(root, run),
                _ => snapshot_figure(root, run),
            }
        };
        draw(kind)?;
    }
    Ok(())
}
