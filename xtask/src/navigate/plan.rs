//! The route: A* over the map's free cells, keeping the robot radius plus
//! a clearance from every obstacle cell.

use lbcbf::map::{DistanceField, OccupancyGrid};
use nalgebra::Vector2;
use pathfinding::prelude::astar;

/// A* over the free cells (8-connected; a cell is free when its centre is
/// at least `keep` from every obstacle cell), with a cost that prefers
/// clearance. Returns the cell centres from `start` to `goal`.
pub(super) fn plan(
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
