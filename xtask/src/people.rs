//! People walking on a map (obstacles the map does not hold): each walks at
//! a constant speed to seeded random free waypoints along free straight
//! lines; a step that would bring one within `keep_away` of the robot is
//! not taken (people do not walk into a robot), and after a second of
//! waiting the person picks another waypoint.

use lbcbf::map::{Disk, DistanceField, OccupancyGrid};
use nalgebra::Vector2;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The walkers and their log (positions at every update, for the
/// collision check after the run).
#[derive(Debug, Clone)]
pub struct People {
    pub radius: f64,
    pub speed: f64,
    pub keep_away: f64,
    pos: Vec<Vector2<f64>>,
    goal: Vec<Vector2<f64>>,
    /// How long each has waited for the robot \[s\].
    waited: Vec<f64>,
    rng: ChaCha8Rng,
    last_t: f64,
    pub log: Vec<(f64, Vec<Vector2<f64>>)>,
}

impl People {
    /// `n` people placed at seeded random free points at least `clear`
    /// from obstacle cells and `away` from `avoid` (the robot's start).
    pub fn new(
        grid: &OccupancyGrid,
        field: &DistanceField,
        n: usize,
        seed: u64,
        avoid: &Vector2<f64>,
    ) -> Self {
        let mut p = Self {
            radius: 0.25,
            speed: 0.5,
            keep_away: 1.0,
            pos: Vec::new(),
            goal: Vec::new(),
            waited: Vec::new(),
            rng: ChaCha8Rng::seed_from_u64(seed),
            last_t: 0.0,
            log: Vec::new(),
        };
        for _ in 0..n {
            let start = p.free_point(grid, field, Some((avoid, 1.5)));
            p.pos.push(start);
            let goal = p.waypoint(grid, field, &start);
            p.goal.push(goal);
            p.waited.push(0.0);
        }
        p.log.push((0.0, p.pos.clone()));
        p
    }

    /// A uniform in `[0, 1)` (seeded ChaCha8).
    fn uniform(&mut self) -> f64 {
        self.rng.random()
    }

    fn free_point(
        &mut self,
        grid: &OccupancyGrid,
        field: &DistanceField,
        avoid: Option<(&Vector2<f64>, f64)>,
    ) -> Vector2<f64> {
        let (o, hi) = (grid.origin(), grid.upper());
        let res = grid.resolution();
        for _ in 0..100_000 {
            let i = (self.uniform() * grid.width() as f64) as usize;
            let j = (self.uniform() * grid.height() as f64) as usize;
            let q = o + Vector2::new(i as f64 + 0.5, j as f64 + 0.5) * res;
            let far = avoid.is_none_or(|(a, d)| (q - a).norm() > d);
            if q.x < hi.x && q.y < hi.y && far && field.at(&q).unwrap_or(0.0) > self.radius + 0.1 {
                return q;
            }
        }
        o
    }

    /// A free point reachable from `from` along a free straight line.
    fn waypoint(
        &mut self,
        grid: &OccupancyGrid,
        field: &DistanceField,
        from: &Vector2<f64>,
    ) -> Vector2<f64> {
        for _ in 0..200 {
            let q = self.free_point(grid, field, None);
            let n = ((q - from).norm() / (0.5 * grid.resolution())).ceil() as usize;
            let clear = (0..=n).all(|k| {
                let s = from + (q - from) * (k as f64 / n.max(1) as f64);
                // the line's points are not on the half-cell lattice: the
                // grid's own brute force
                grid.clearance(&s, self.radius + 0.1, true) > self.radius + 0.05
            });
            if clear {
                return q;
            }
        }
        *from
    }

    /// Advances to time `t` with the robot at `robot`; logs the positions.
    pub fn step(
        &mut self,
        grid: &OccupancyGrid,
        field: &DistanceField,
        t: f64,
        robot: &Vector2<f64>,
    ) {
        let dt = (t - self.last_t).max(0.0);
        self.last_t = t;
        for k in 0..self.pos.len() {
            let to = self.goal[k] - self.pos[k];
            let dist = to.norm();
            if dist < 1e-3 {
                let from = self.pos[k];
                self.goal[k] = self.waypoint(grid, field, &from);
                continue;
            }
            let next = self.pos[k] + to * ((self.speed * dt).min(dist) / dist);
            if (next - robot).norm() >= self.keep_away
                || (next - robot).norm() > (self.pos[k] - robot).norm()
            {
                self.pos[k] = next;
                self.waited[k] = 0.0;
            } else {
                // blocked by the robot: after a second, walk somewhere else
                self.waited[k] += dt;
                if self.waited[k] > 1.0 {
                    let from = self.pos[k];
                    self.goal[k] = self.waypoint(grid, field, &from);
                    self.waited[k] = 0.0;
                }
            }
        }
        self.log.push((t, self.pos.clone()));
    }

    /// The disks now.
    pub fn disks(&self) -> Vec<Disk> {
        self.pos
            .iter()
            .map(|&centre| Disk {
                centre,
                radius: self.radius,
            })
            .collect()
    }

    /// The people's positions logged last at or before `t`.
    pub fn at(&self, t: f64) -> &[Vector2<f64>] {
        let k = self.log.partition_point(|(s, _)| *s <= t);
        &self.log[k.saturating_sub(1)].1
    }
}
