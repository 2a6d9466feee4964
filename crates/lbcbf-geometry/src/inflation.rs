//! Inflating obstacles by the robot radius: the configuration-space obstacle.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::obstacle::{Obstacle, ObstacleShape, convex_hull};

/// How an obstacle `O` is grown by the robot disk `B_r`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Inflation {
    /// The true Minkowski sum `O ⊕ B_r` (rounded polygon, bigger ball): the
    /// least conservative safe choice. The default.
    #[default]
    Exact,
    /// The paper's (22): `O` grown by `r` in the infinity norm,
    /// `O ⊕ {|e|_inf <= r}` (a polygon; a square grows into a bigger square).
    /// A ball grows into the square of half-width `radius + r` that contains
    /// it. Conservative: it contains `O ⊕ B_r`.
    InfNormBox,
}

/// A configuration-space obstacle: the set of robot *centres* in collision,
/// as a convex set in the world frame.
#[derive(Debug, Clone, PartialEq)]
pub enum InflatedShape {
    /// A convex polygon (counter-clockwise vertices).
    Polygon {
        /// The vertices.
        vertices: Vec<Vector2<f64>>,
    },
    /// A convex polygon grown by a disk of radius `radius`.
    RoundedPolygon {
        /// The vertices of the core polygon.
        vertices: Vec<Vector2<f64>>,
        /// The rounding radius.
        radius: f64,
    },
    /// A disk.
    Ball {
        /// Its centre.
        center: Vector2<f64>,
        /// Its radius.
        radius: f64,
    },
    /// The half-plane `{p : n . p >= offset}` (a wall; `n` a unit vector).
    HalfPlane {
        /// The unit normal pointing into the obstacle.
        normal: Vector2<f64>,
        /// The offset.
        offset: f64,
    },
}

impl InflatedShape {
    /// The support point `argmax_{p in K} d . p`.
    #[inline]
    pub fn support(&self, d: Vector2<f64>) -> Vector2<f64> {
        match self {
            InflatedShape::Polygon { vertices } => polygon_support(vertices, d),
            InflatedShape::RoundedPolygon { vertices, radius } => {
                let n = d.norm();
                let dir = if n > 0.0 { d / n } else { Vector2::zeros() };
                polygon_support(vertices, d) + *radius * dir
            }
            InflatedShape::Ball { center, radius } => {
                let n = d.norm();
                let dir = if n > 0.0 { d / n } else { Vector2::zeros() };
                center + *radius * dir
            }
            InflatedShape::HalfPlane { .. } => Vector2::repeat(f64::INFINITY),
        }
    }

    /// The axis-aligned bounding box `(min, max)` (infinite for half-planes).
    pub fn aabb(&self) -> (Vector2<f64>, Vector2<f64>) {
        match self {
            InflatedShape::Polygon { vertices } => vertex_aabb(vertices, 0.0),
            InflatedShape::RoundedPolygon { vertices, radius } => vertex_aabb(vertices, *radius),
            InflatedShape::Ball { center, radius } => {
                (center.add_scalar(-radius), center.add_scalar(*radius))
            }
            InflatedShape::HalfPlane { normal, offset } => {
                let mut lo = Vector2::repeat(f64::NEG_INFINITY);
                let mut hi = Vector2::repeat(f64::INFINITY);
                // axis-aligned walls have a finite side
                if normal.y == 0.0 && normal.x > 0.0 {
                    lo.x = offset / normal.x;
                } else if normal.y == 0.0 && normal.x < 0.0 {
                    hi.x = offset / normal.x;
                } else if normal.x == 0.0 && normal.y > 0.0 {
                    lo.y = offset / normal.y;
                } else if normal.x == 0.0 && normal.y < 0.0 {
                    hi.y = offset / normal.y;
                }
                (lo, hi)
            }
        }
    }
}

#[inline]
fn polygon_support(vertices: &[Vector2<f64>], d: Vector2<f64>) -> Vector2<f64> {
    let mut best = vertices[0];
    let mut best_v = d.dot(&best);
    for v in &vertices[1..] {
        let s = d.dot(v);
        if s > best_v {
            best_v = s;
            best = *v;
        }
    }
    best
}

fn vertex_aabb(vertices: &[Vector2<f64>], pad: f64) -> (Vector2<f64>, Vector2<f64>) {
    let mut lo = Vector2::repeat(f64::INFINITY);
    let mut hi = Vector2::repeat(f64::NEG_INFINITY);
    for v in vertices {
        lo = lo.inf(v);
        hi = hi.sup(v);
    }
    (lo.add_scalar(-pad), hi.add_scalar(pad))
}

/// The configuration-space obstacle of `obstacle` for a robot disk of
/// radius `r >= 0` under `inflation`.
pub fn inflate(obstacle: &Obstacle, r: f64, inflation: Inflation) -> InflatedShape {
    let c = Vector2::new(obstacle.center[0], obstacle.center[1]);
    match (&obstacle.shape, inflation) {
        (ObstacleShape::Ball { radius }, Inflation::Exact) => InflatedShape::Ball {
            center: c,
            radius: radius + r,
        },
        (ObstacleShape::Ball { radius }, Inflation::InfNormBox) => {
            let h = radius + r;
            InflatedShape::Polygon {
                vertices: vec![
                    c + Vector2::new(-h, -h),
                    c + Vector2::new(h, -h),
                    c + Vector2::new(h, h),
                    c + Vector2::new(-h, h),
                ],
            }
        }
        (_, Inflation::Exact) => {
            let vertices = obstacle.world_vertices().unwrap_or_default();
            if r > 0.0 {
                InflatedShape::RoundedPolygon {
                    vertices,
                    radius: r,
                }
            } else {
                InflatedShape::Polygon { vertices }
            }
        }
        (_, Inflation::InfNormBox) => {
            let vs = obstacle.world_vertices().unwrap_or_default();
            let mut pts = Vec::with_capacity(4 * vs.len());
            for v in &vs {
                for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                    pts.push([v.x + sx * r, v.y + sy * r]);
                }
            }
            InflatedShape::Polygon {
                vertices: convex_hull(&pts)
                    .into_iter()
                    .map(|p| Vector2::new(p[0], p[1]))
                    .collect(),
            }
        }
    }
}
