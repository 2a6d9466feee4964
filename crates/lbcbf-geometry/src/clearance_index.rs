//! Exact point clearances in a world, with the obstacles bucketed.

use nalgebra::Vector2;
use parry2d_f64::math::{Pose, Vector};
use parry2d_f64::query;
use parry2d_f64::shape::{Ball, SharedShape};

use crate::world::{Boundary, World};

/// The distance from a point to the nearest obstacle or wall of a world
/// (no robot radius; `0` inside an obstacle, negative beyond a wall),
/// exact (parry), with the obstacles bucketed on a uniform grid so that a
/// query measures only the obstacles near it.
///
/// A query searches rings of buckets outwards and stops when the ring's
/// distance exceeds the best found: the answer is the same as measuring
/// every obstacle.
#[derive(Debug, Clone)]
pub struct ClearanceIndex {
    /// The world's bounds (the walls).
    lo: Vector2<f64>,
    hi: Vector2<f64>,
    boundary: Boundary,
    /// The buckets' bounds: the world's and every obstacle's AABB.
    b_lo: Vector2<f64>,
    b_hi: Vector2<f64>,
    cell: f64,
    nx: usize,
    ny: usize,
    /// Per bucket, the obstacles whose AABB meets it.
    buckets: Vec<Vec<u32>>,
    shapes: Vec<(Pose, SharedShape)>,
    point: Ball,
}

impl ClearanceIndex {
    /// The index of `world`'s obstacles on buckets of side `cell`
    /// (metres; clamped so that the bucket grid has at most 2^20 buckets).
    pub fn new(world: &World, cell: f64) -> Self {
        let (lo, hi) = world.bounds();
        let (mut b_lo, mut b_hi) = (lo, hi);
        for o in world.obstacles() {
            let (a, b) = o.aabb();
            b_lo = b_lo.inf(&a);
            b_hi = b_hi.sup(&b);
        }
        let span = b_hi - b_lo;
        let mut cell = if cell > 0.0 && cell.is_finite() {
            cell
        } else {
            1.0
        };
        let limit = (1usize << 20) as f64;
        let count = |c: f64| ((span.x / c).ceil().max(1.0)) * ((span.y / c).ceil().max(1.0));
        while count(cell) > limit {
            cell *= 2.0;
        }
        let nx = (span.x / cell).ceil().max(1.0) as usize;
        let ny = (span.y / cell).ceil().max(1.0) as usize;
        let mut buckets = vec![Vec::new(); nx * ny];
        let clamp = |v: f64, n: usize| (v.floor().max(0.0) as usize).min(n - 1);
        for (k, o) in world.obstacles().iter().enumerate() {
            let (a, b) = o.aabb();
            let (i0, i1) = (
                clamp((a.x - b_lo.x) / cell, nx),
                clamp((b.x - b_lo.x) / cell, nx),
            );
            let (j0, j1) = (
                clamp((a.y - b_lo.y) / cell, ny),
                clamp((b.y - b_lo.y) / cell, ny),
            );
            for j in j0..=j1 {
                for i in i0..=i1 {
                    buckets[j * nx + i].push(k as u32);
                }
            }
        }
        Self {
            lo,
            hi,
            boundary: world.boundary(),
            b_lo,
            b_hi,
            cell,
            nx,
            ny,
            buckets,
            shapes: world.obstacles().iter().map(|o| o.to_parry()).collect(),
            point: Ball::new(0.0),
        }
    }

    /// The distance from `p` to the walls (`inf` for an open boundary).
    fn walls(&self, p: &Vector2<f64>) -> f64 {
        let dx = (p.x - self.lo.x).min(self.hi.x - p.x);
        let dy = (p.y - self.lo.y).min(self.hi.y - p.y);
        match self.boundary {
            Boundary::Walls => dx.min(dy),
            Boundary::WallsX => dx,
            Boundary::Open => f64::INFINITY,
        }
    }

    /// The clearance of the point `p`: its distance to the nearest obstacle
    /// (`0` inside one) or wall (negative beyond one).
    pub fn clearance(&self, p: &Vector2<f64>) -> f64 {
        let mut best = self.walls(p);
        if self.shapes.is_empty() || !(p.x.is_finite() && p.y.is_finite()) {
            return best;
        }
        let pose = Pose::from_translation(Vector::new(p.x, p.y));
        let measure = |k: u32| {
            let (opose, shape) = &self.shapes[k as usize];
            query::distance(&pose, &self.point, opose, shape.as_ref())
                .map(|d| d.distance)
                .unwrap_or(0.0)
        };
        let inside =
            p.x >= self.b_lo.x && p.x <= self.b_hi.x && p.y >= self.b_lo.y && p.y <= self.b_hi.y;
        if !inside {
            // beyond every obstacle's bucket: measure them all
            for k in 0..self.shapes.len() {
                best = best.min(measure(k as u32));
            }
            return best;
        }
        let ci = (((p.x - self.b_lo.x) / self.cell).floor() as isize).min(self.nx as isize - 1);
        let cj = (((p.y - self.b_lo.y) / self.cell).floor() as isize).min(self.ny as isize - 1);
        let (nx, ny) = (self.nx as isize, self.ny as isize);
        for ring in 0..=nx.max(ny) {
            // every obstacle not met so far lies only in buckets beyond the
            // previous ring, at least this far from p (p is in bucket (ci, cj))
            let reach = (ring as f64 - 1.0).max(0.0) * self.cell;
            if reach > best {
                break;
            }
            for j in (cj - ring)..=(cj + ring) {
                for i in (ci - ring)..=(ci + ring) {
                    let on_ring = (j - cj).abs() == ring || (i - ci).abs() == ring;
                    if !on_ring || i < 0 || j < 0 || i >= nx || j >= ny {
                        continue;
                    }
                    for &k in &self.buckets[(j * nx + i) as usize] {
                        best = best.min(measure(k));
                    }
                }
            }
        }
        best
    }
}
