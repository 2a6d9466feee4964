//! The figure of a BARN run: a grid of worlds, each with its cylinders,
//! BARN's path and the trajectory of every (nominal, cover) run.

use std::path::Path;

use plotters::prelude::*;

use super::episode::WorldResult;
use super::summary::Summary;
use super::{BarnWorld, WorldsFile, barn_path};
use crate::figures::{ensure_font, err};

/// Worlds shown (evenly spaced among those run).
const SHOWN: usize = 12;
const COLUMNS: usize = 6;
/// One colour per run, in the order run.
const COLOURS: [RGBColor; 4] = [
    RGBColor(214, 39, 40),
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
];

/// Draws the figure into `path` (PNG).
pub fn draw(
    path: &Path,
    file: &WorldsFile,
    worlds: &[&BarnWorld],
    runs: &[(Summary, Vec<WorldResult>)],
) -> Result<(), String> {
    if worlds.is_empty() {
        return Ok(());
    }
    ensure_font()?;
    let shown: Vec<usize> = if worlds.len() <= SHOWN {
        (0..worlds.len()).collect()
    } else {
        (0..SHOWN)
            .map(|k| k * (worlds.len() - 1) / (SHOWN - 1))
            .collect()
    };
    let rows = shown.len().div_ceil(COLUMNS);
    let (panel_w, panel_h) = (260u32, 560u32);
    let root = BitMapBackend::new(
        path,
        (
            panel_w * COLUMNS as u32,
            panel_h * rows as u32 + 40 * runs.len() as u32,
        ),
    )
    .into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let (legend, grid) = root.split_vertically(40 * runs.len() as u32);
    for (k, (s, _)) in runs.iter().enumerate() {
        let c = COLOURS[k % COLOURS.len()];
        legend
            .draw(&Text::new(
                format!(
                    "{}, {}: {} of {} reached",
                    s.nominal, s.cover, s.reached, s.worlds
                ),
                (20, 10 + 40 * k as i32),
                ("sans-serif", 22).into_font().color(&c),
            ))
            .map_err(err)?;
    }
    let panels = grid.split_evenly((rows, COLUMNS));
    let r = file.cylinder_radius;
    for (panel, &wi) in panels.iter().zip(&shown) {
        let w = worlds[wi];
        let mut chart = ChartBuilder::on(panel)
            .caption(format!("world {}", w.index), ("sans-serif", 18))
            .margin(6)
            .build_cartesian_2d(-4.7f64..0.2f64, -0.2f64..14.0f64)
            .map_err(err)?;
        chart
            .draw_series(w.cylinders.iter().map(|c| {
                Polygon::new(
                    (0..16)
                        .map(|k| {
                            let a = std::f64::consts::TAU * k as f64 / 16.0;
                            (c[0] + r * a.cos(), c[1] + r * a.sin())
                        })
                        .collect::<Vec<_>>(),
                    BLACK.filled(),
                )
            }))
            .map_err(err)?;
        let knots: Vec<(f64, f64)> = barn_path(file, w).iter().map(|p| (p.x, p.y)).collect();
        chart
            .draw_series(LineSeries::new(
                knots,
                RGBColor(170, 170, 170).stroke_width(2),
            ))
            .map_err(err)?;
        for (k, (_, results)) in runs.iter().enumerate() {
            let Some(res) = results.iter().find(|x| x.index == w.index) else {
                continue;
            };
            let c = COLOURS[k % COLOURS.len()];
            chart
                .draw_series(LineSeries::new(
                    res.trace.iter().map(|p| (p[0], p[1])),
                    c.stroke_width(2),
                ))
                .map_err(err)?;
            if let Some(end) = res.trace.last() {
                let mark = if res.reached {
                    c.filled()
                } else {
                    c.stroke_width(2)
                };
                chart
                    .draw_series(std::iter::once(Circle::new((end[0], end[1]), 5, mark)))
                    .map_err(err)?;
            }
        }
    }
    root.present().map_err(err)
}
