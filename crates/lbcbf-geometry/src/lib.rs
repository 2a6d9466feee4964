//! Obstacles, worlds and the robot disk for the `lbcbf` safety filter.
//!
//! # The objects
//!
//! The forbidden set `X_obs` of the paper constrains positions only: the
//! robot, a disk `B_r` of radius `r` centred at `p = E^T x`, collides with
//! an obstacle `O` iff `p in O ⊕ B_r`. The margin `W(q)` (16) needs, for the
//! CLF's position bound `Vmin(dp) >= phi(|T dp|)`, the **metric distance**
//!
//! ```text
//! dist_T(q, O ⊕ B_r) = min { |T (p - q)| : p in O ⊕ B_r }
//! ```
//!
//! so that `inf_{p in O ⊕ B_r} phi(|T (p - q)|) = phi(dist_T(q, O ⊕ B_r))`.
//! In `T`-space (`y = T p`) this is a Euclidean distance to `T (O ⊕ B_r)`:
//! a polygon (closed form), a disk or rounded polygon when `T` is conformal
//! (closed form), otherwise a polygon plus an ellipse (GJK over support maps).
//!
//! # What is here
//!
//! - [`Obstacle`]: squares, rectangles, balls, convex polygons with a pose
//!   (parry2d shapes for exact distances).
//! - [`World`]: bounds, walls, obstacles, the robot radius, start, goal;
//!   JSON load/save; [`World::clearance`] / [`World::in_collision`] is the
//!   collision ground truth (parry).
//! - [`Inflation`]: `Exact` (`O ⊕ B_r`) or the paper's `InfNormBox` (22).
//! - [`Metric`], [`MetricObstacle`]: metric distances to inflated obstacles.
//! - [`RandomGridWorld`], [`RandomDiskWorld`]: seeded random worlds like the
//!   paper's, regenerated until a path exists.
#![warn(missing_docs)]

mod clearance_index;
mod error;
mod gjk;
mod inflation;
mod metric;
mod obstacle;
mod random_world;
mod world;
mod world_builder;

pub use clearance_index::ClearanceIndex;
pub use error::GeometryError;
pub use gjk::{GjkSettings, gjk_distance};
pub use inflation::{InflatedShape, Inflation, inflate};
pub use lbcbf_validate::{InvalidSetting, Validate};
pub use metric::{Metric, MetricObstacle, point_polygon_distance};
pub use obstacle::{Obstacle, ObstacleShape};
pub use random_world::{RandomDiskWorld, RandomGridWorld, path_exists};
pub use world::{Boundary, World, WorldData};
pub use world_builder::WorldBuilder;
