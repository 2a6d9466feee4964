//! The built-in map of `cargo xtask navigate` without `--map`: a room a
//! user can run on before having a map_server map of their own.
//!
//! 8 m x 6 m at 5 cm (the walls' outer faces 8.1 m x 6.1 m), walls all round, an inner wall with a doorway, two
//! boxes and a pillar; unknown cells outside the walls (as a SLAM map has
//! them). The run goes from the lower left to the upper right, through
//! the doorway.

use lbcbf::map::{Cell, OccupancyGrid};

/// The map's cell size \[m\].
const RESOLUTION: f64 = 0.05;
/// Its size in cells (the walls' 8.1 m x 6.1 m, plus a ring of unknown
/// cells).
const WIDTH: usize = 164;
const HEIGHT: usize = 124;

/// The start `(x, y, theta)` and goal `(x, y)` on the built-in map.
pub(super) const START: [f64; 3] = [0.8, 0.8, 0.0];
pub(super) const GOAL: [f64; 2] = [7.0, 5.0];

/// The built-in room.
pub(super) fn room() -> Result<OccupancyGrid, String> {
    let mut cells = vec![Cell::Free; WIDTH * HEIGHT];
    // (x0, y0, x1, y1) in metres: filled with occupied cells
    let occupied = [
        // outer walls (10 cm thick)
        (0.0, 0.0, 8.1, 0.1),
        (0.0, 6.0, 8.1, 6.1),
        (0.0, 0.0, 0.1, 6.1),
        (8.0, 0.0, 8.1, 6.1),
        // the inner wall at x = 4 with a 1.2 m doorway
        (4.0, 0.1, 4.1, 2.4),
        (4.0, 3.6, 4.1, 6.0),
        // two boxes and a pillar
        (1.6, 2.6, 2.6, 3.4),
        (5.4, 1.0, 6.4, 1.6),
        (6.0, 3.6, 6.4, 4.0),
    ];
    for (k, c) in cells.iter_mut().enumerate() {
        let (i, j) = (k % WIDTH, k / WIDTH);
        // one ring of unknown cells outside the walls
        if i == 0 || j == 0 || i == WIDTH - 1 || j == HEIGHT - 1 {
            *c = Cell::Unknown;
            continue;
        }
        let (x, y) = (
            (i as f64 - 1.0 + 0.5) * RESOLUTION,
            (j as f64 - 1.0 + 0.5) * RESOLUTION,
        );
        if occupied
            .iter()
            .any(|&(x0, y0, x1, y1)| (x0..x1).contains(&x) && (y0..y1).contains(&y))
        {
            *c = Cell::Occupied;
        }
    }
    OccupancyGrid::new(WIDTH, HEIGHT, RESOLUTION, [-RESOLUTION, -RESOLUTION], cells)
        .map_err(|e| e.to_string())
}
