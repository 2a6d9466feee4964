//! The exact distance field of an occupancy grid's obstacle cells.

use image::{GrayImage, Luma};
use imageproc::distance_transform::euclidean_squared_distance_transform;
use nalgebra::Vector2;

use crate::error::MapError;
use crate::occupancy::OccupancyGrid;

/// The Euclidean distance from points to the union of the obstacle cells
/// (closed squares), exact at every point of the half-cell lattice
/// `origin + (a, b) resolution / 2`.
///
/// For such a point `q` and a square `[x0, x1] x [y0, y1]` with corners on
/// the lattice, the nearest point of the square,
/// `(clamp(q.x, x0, x1), clamp(q.y, y0, y1))`, is a lattice point too; and
/// the lattice points inside the obstacle squares are exactly those marked
/// below. So the distance to the union is the distance to the nearest
/// marked lattice point: imageproc's exact Euclidean distance transform
/// (Felzenszwalb–Huttenlocher, linear time) over the `(2 width + 1) x
/// (2 height + 1)` lattice.
#[derive(Debug, Clone)]
pub struct DistanceField {
    origin: Vector2<f64>,
    half: f64,
    nx: usize,
    ny: usize,
    /// Squared distances in lattice units, `a + b nx`.
    d2: Vec<f64>,
}

impl DistanceField {
    /// The field of `grid`'s obstacle cells (occupied, and unknown when
    /// `unknown_is_obstacle`).
    pub fn new(grid: &OccupancyGrid, unknown_is_obstacle: bool) -> Result<Self, MapError> {
        let (w, h) = (grid.width(), grid.height());
        let (nx, ny) = (2 * w + 1, 2 * h + 1);
        let too_big = |v: usize| MapError::InvalidSetting {
            name: "map size",
            value: v as f64,
            expected: "a lattice of at most u32::MAX points per side",
        };
        let wx = u32::try_from(nx).map_err(|_| too_big(nx))?;
        let wy = u32::try_from(ny).map_err(|_| too_big(ny))?;
        let mut img = GrayImage::new(wx, wy);
        let mut any = false;
        for j in 0..h {
            for i in 0..w {
                if grid.blocked(i, j, unknown_is_obstacle) {
                    any = true;
                    for b in 2 * j..=2 * j + 2 {
                        for a in 2 * i..=2 * i + 2 {
                            img.put_pixel(a as u32, b as u32, Luma([255]));
                        }
                    }
                }
            }
        }
        let d2 = if any {
            euclidean_squared_distance_transform(&img).into_raw()
        } else {
            vec![f64::INFINITY; nx * ny]
        };
        Ok(Self {
            origin: grid.origin(),
            half: 0.5 * grid.resolution(),
            nx,
            ny,
            d2,
        })
    }

    /// The distance \[m\] at `q`, which must be a lattice point (within
    /// `1e-6` of a half cell); points outside the map are at distance `0`
    /// (outside is unknown space). `None` off the lattice.
    pub fn at(&self, q: &Vector2<f64>) -> Option<f64> {
        let rel = (q - self.origin) / self.half;
        let (a, b) = (rel.x.round(), rel.y.round());
        if (rel.x - a).abs() > 1e-6 || (rel.y - b).abs() > 1e-6 {
            return None;
        }
        if a < 0.0 || b < 0.0 || a >= self.nx as f64 || b >= self.ny as f64 {
            return Some(0.0);
        }
        let k = b as usize * self.nx + a as usize;
        Some(self.d2[k].sqrt() * self.half)
    }
}
