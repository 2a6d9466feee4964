//! A builder for [`World`]: named fields instead of seven positional ones.

use crate::error::GeometryError;
use crate::obstacle::Obstacle;
use crate::world::{Boundary, World, WorldData};

/// Builds a [`World`] field by field; [`WorldBuilder::build`] validates
/// everything as [`World::new`] does.
///
/// Defaults: no obstacles, robot radius `0`, no start or goal, all four
/// sides walls ([`Boundary::Walls`]).
///
/// ```
/// use lbcbf_geometry::{Obstacle, World};
/// let world = World::builder([0.0, 0.0], [10.0, 10.0])
///     .obstacle(Obstacle::square([5.0, 5.0], 1.0))
///     .robot_radius(0.3)
///     .start([1.0, 1.0])
///     .goal([9.0, 9.0])
///     .build()
///     .unwrap();
/// assert_eq!(world.obstacles().len(), 1);
/// assert!(World::builder([0.0, 0.0], [1.0, 1.0]).robot_radius(-1.0).build().is_err());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct WorldBuilder {
    data: WorldData,
}

impl WorldBuilder {
    /// A world on the bounds `[bounds_min, bounds_max]`.
    pub fn new(bounds_min: [f64; 2], bounds_max: [f64; 2]) -> Self {
        Self {
            data: WorldData {
                bounds_min,
                bounds_max,
                boundary: Boundary::Walls,
                obstacles: Vec::new(),
                robot_radius: 0.0,
                start: None,
                goal: None,
            },
        }
    }

    /// Adds one obstacle.
    pub fn obstacle(mut self, obstacle: Obstacle) -> Self {
        self.data.obstacles.push(obstacle);
        self
    }

    /// Adds obstacles.
    pub fn obstacles(mut self, obstacles: impl IntoIterator<Item = Obstacle>) -> Self {
        self.data.obstacles.extend(obstacles);
        self
    }

    /// The robot disk's radius `r >= 0` \[m\].
    pub fn robot_radius(mut self, r: f64) -> Self {
        self.data.robot_radius = r;
        self
    }

    /// The start position.
    pub fn start(mut self, p: [f64; 2]) -> Self {
        self.data.start = Some(p);
        self
    }

    /// The goal position.
    pub fn goal(mut self, p: [f64; 2]) -> Self {
        self.data.goal = Some(p);
        self
    }

    /// Which sides of the bounds are walls.
    pub fn boundary(mut self, boundary: Boundary) -> Self {
        self.data.boundary = boundary;
        self
    }

    /// Validates and builds the world (the errors of [`World::new`]).
    pub fn build(self) -> Result<World, GeometryError> {
        World::try_from(self.data)
    }
}

impl World {
    /// A [`WorldBuilder`] on the bounds `[bounds_min, bounds_max]`.
    pub fn builder(bounds_min: [f64; 2], bounds_max: [f64; 2]) -> WorldBuilder {
        WorldBuilder::new(bounds_min, bounds_max)
    }
}
