//! Reference controllers: the paper's aggressive references (23), the
//! rover's path tracking, and the "aggressive operators".

use lbcbf_filter::Controller;
use nalgebra::{SMatrix, SVector, Vector1, Vector2};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::planner::GridPlanner;

fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    (a + std::f64::consts::PI).rem_euclid(t) - std::f64::consts::PI
}

/// The multirotor's bang-bang reference (paper (23)): A* from the current
/// position to the goal, and the input by the direction of the first path
/// segment: up `[2, 2]`, down `[0, 0]`, right `[2, 0]`, left `[0, 2]`
/// (scaled by `thrust_max / 2`), held for `hold` seconds (`Delta_t`,
/// default `0.1`); hover `u_eq` within `goal_radius` of the goal.
#[derive(Debug, Clone)]
pub struct MultirotorBangBang {
    planner: GridPlanner,
    goal: Vector2<f64>,
    /// Hover within this distance of the goal \[m\].
    pub goal_radius: f64,
    /// The hold `Delta_t` \[s\].
    pub hold: f64,
    /// `f_max` (inputs in `[0, f_max]^2`).
    pub thrust_max: f64,
    held: Option<(f64, Vector2<f64>)>,
}

impl MultirotorBangBang {
    /// The reference for `goal` on `planner` (4-connected).
    pub fn new(planner: GridPlanner, goal: Vector2<f64>, thrust_max: f64) -> Self {
        Self {
            planner,
            goal,
            goal_radius: 0.5,
            hold: 0.1,
            thrust_max,
            held: None,
        }
    }
}

impl Controller<6, 2> for MultirotorBangBang {
    fn control(&mut self, t: f64, x: &SVector<f64, 6>) -> SVector<f64, 2> {
        if let Some((t0, u)) = self.held
            && t < t0 + self.hold - 1e-9
        {
            return u;
        }
        let p = Vector2::new(x[0], x[2]);
        let f = self.thrust_max;
        let u = if (p - self.goal).norm() <= self.goal_radius {
            Vector2::new(0.5 * f, 0.5 * f)
        } else {
            match self.planner.plan(&p, &self.goal) {
                Ok(path) if path.len() >= 2 => {
                    let d = path[1] - path[0];
                    if d.y.abs() >= d.x.abs() {
                        if d.y > 0.0 {
                            Vector2::new(f, f)
                        } else {
                            Vector2::new(0.0, 0.0)
                        }
                    } else if d.x > 0.0 {
                        Vector2::new(f, 0.0)
                    } else {
                        Vector2::new(0.0, f)
                    }
                }
                // at the goal cell, or no path: hover
                _ => Vector2::new(0.5 * f, 0.5 * f),
            }
        };
        self.held = Some((t, u));
        u
    }
}

/// Proportional tracking of an A* path for the rover (paper V-C): a
/// lookahead point on the path, a heading gain and a speed gain. Aggressive
/// on purpose (high `v_max`): without the filter it cuts corners.
#[derive(Debug, Clone)]
pub struct RoverPathTracker {
    path: PathProgress,
    /// Lookahead distance \[m\]. Default `0.5`.
    pub lookahead: f64,
    /// Desired cruise speed \[m/s\]. Default `1.5`.
    pub v_max: f64,
    /// Speed gain \[1/s\]. Default `2.0`.
    pub k_v: f64,
    /// Heading gain \[1/s\]. Default `3.0`.
    pub k_theta: f64,
    /// Stop within this distance of the goal \[m\]. Default `0.3`.
    pub goal_radius: f64,
}

impl RoverPathTracker {
    /// Tracks `path` (from the start to the goal), densified to points
    /// `0.05 m` apart.
    pub fn new(path: Vec<Vector2<f64>>) -> Self {
        Self {
            path: PathProgress::new(&path),
            lookahead: 0.5,
            v_max: 1.5,
            k_v: 2.0,
            k_theta: 3.0,
            goal_radius: 0.3,
        }
    }
}

impl Controller<4, 2> for RoverPathTracker {
    fn control(&mut self, _t: f64, x: &SVector<f64, 4>) -> SVector<f64, 2> {
        let p = Vector2::new(x[0], x[1]);
        let (v, th) = (x[2], x[3]);
        let Some((target, goal)) = self.path.target(&p, self.lookahead) else {
            return Vector2::new(-self.k_v * v, 0.0);
        };
        let d = target - p;
        let e = wrap(d.y.atan2(d.x) - th);
        let to_goal = (goal - p).norm();
        // slow down to turn (in place beyond 60 degrees of heading error)
        let v_d = if to_goal <= self.goal_radius {
            0.0
        } else {
            self.v_max * (1.0 - e.abs() / std::f64::consts::FRAC_PI_3).max(0.0) * to_goal.min(1.0)
        };
        Vector2::new(self.k_v * (v_d - v), self.k_theta * e)
    }
}

/// Pure pursuit for the rover (the BARN challenge's naive nominal): a
/// carrot `lookahead` along the path beyond the nearest point within the
/// next `2 lookahead` (progress only forward), the heading error `e` to it, and
/// `u = (clip(k_v (v_ref - v), +-a_m), clip(k_theta e, +-omega_m))` with
/// `v_ref = v_max max(min_speed_fraction, cos e)`. It never stops: at the
/// path's end the carrot is the goal.
#[derive(Debug, Clone)]
pub struct PurePursuit {
    path: PathProgress,
    carrot: Option<Vector2<f64>>,
    /// Lookahead distance \[m\]. Default `0.8`.
    pub lookahead: f64,
    /// Cruise speed \[m/s\]. Default `2`.
    pub v_max: f64,
    /// The least speed, as a fraction of `v_max`, whatever the heading
    /// error. Default `0.2`.
    pub min_speed_fraction: f64,
    /// Speed gain \[1/s\]. Default `3`.
    pub k_v: f64,
    /// Heading gain \[1/s\]. Default `3`.
    pub k_theta: f64,
    /// The acceleration bound `a_m` \[m/s^2\].
    pub a_m: f64,
    /// The turn-rate bound `omega_m` \[rad/s\].
    pub omega_m: f64,
}

impl PurePursuit {
    /// Pursues `path` (start to goal, densified to points `0.05 m` apart)
    /// within the rover's bounds `a_m`, `omega_m`.
    pub fn new(path: &[Vector2<f64>], a_m: f64, omega_m: f64) -> Self {
        Self {
            path: PathProgress::new(path),
            carrot: None,
            lookahead: 0.8,
            v_max: 2.0,
            min_speed_fraction: 0.2,
            k_v: 3.0,
            k_theta: 3.0,
            a_m,
            omega_m,
        }
    }

    /// The carrot of the last call (none before the first, or for an
    /// empty path).
    pub fn carrot(&self) -> Option<Vector2<f64>> {
        self.carrot
    }
}

impl Controller<4, 2> for PurePursuit {
    fn control(&mut self, _t: f64, x: &SVector<f64, 4>) -> SVector<f64, 2> {
        let p = Vector2::new(x[0], x[1]);
        let Some(target) = self.path.carrot(&p, self.lookahead) else {
            return Vector2::new((-self.k_v * x[2]).clamp(-self.a_m, self.a_m), 0.0);
        };
        self.carrot = Some(target);
        let d = target - p;
        let e = wrap(d.y.atan2(d.x) - x[3]);
        let v_ref = self.v_max * e.cos().max(self.min_speed_fraction);
        Vector2::new(
            (self.k_v * (v_ref - x[2])).clamp(-self.a_m, self.a_m),
            (self.k_theta * e).clamp(-self.omega_m, self.omega_m),
        )
    }
}

/// A path densified to points `0.05 m` apart, followed with monotone
/// progress (pure pursuit's target).
#[derive(Debug, Clone)]
struct PathProgress {
    points: Vec<Vector2<f64>>,
    progress: usize,
}

impl PathProgress {
    fn new(path: &[Vector2<f64>]) -> Self {
        let mut points = Vec::new();
        for w in path.windows(2) {
            let n = ((w[1] - w[0]).norm() / 0.05).ceil().max(1.0) as usize;
            for k in 0..n {
                points.push(w[0] + (w[1] - w[0]) * (k as f64 / n as f64));
            }
        }
        if let Some(last) = path.last() {
            points.push(*last);
        }
        Self {
            points,
            progress: 0,
        }
    }

    /// The target (the first point at least `lookahead` ahead of the last
    /// target, seen from `p`) and the goal; `None` for an empty path.
    fn target(&mut self, p: &Vector2<f64>, lookahead: f64) -> Option<(Vector2<f64>, Vector2<f64>)> {
        let goal = *self.points.last()?;
        while self.progress + 1 < self.points.len()
            && (self.points[self.progress] - p).norm() < lookahead
        {
            self.progress += 1;
        }
        Some((self.points[self.progress], goal))
    }

    /// The point `lookahead` along the path beyond the nearest one among
    /// the next `2 lookahead` of it (progress only forward, past a bend
    /// the robot cut); `None` for an empty path.
    fn carrot(&mut self, p: &Vector2<f64>, lookahead: f64) -> Option<Vector2<f64>> {
        let last = self.points.len().checked_sub(1)?;
        let look = (lookahead / 0.05).ceil() as usize;
        let end = (self.progress + 2 * look).min(last);
        let mut nearest = self.progress;
        for (i, q) in self
            .points
            .iter()
            .enumerate()
            .take(end + 1)
            .skip(self.progress)
        {
            if (q - p).norm() < (self.points[nearest] - p).norm() {
                nearest = i;
            }
        }
        self.progress = nearest;
        Some(self.points[(nearest + look).min(last)])
    }

    /// The point `lookahead` along the path beyond the nearest one (found
    /// with monotone progress) and the goal; `None` for an empty path. It
    /// never waits for the robot to come within `lookahead` of it.
    fn ahead(&mut self, p: &Vector2<f64>, lookahead: f64) -> Option<(Vector2<f64>, Vector2<f64>)> {
        let goal = *self.points.last()?;
        while self.progress + 1 < self.points.len()
            && (self.points[self.progress + 1] - p).norm()
                <= (self.points[self.progress] - p).norm()
        {
            self.progress += 1;
        }
        let k = (self.progress + (lookahead / 0.05).ceil() as usize).min(self.points.len() - 1);
        Some((self.points[k], goal))
    }
}

/// Path tracking for the planar multirotor: the LQR of the CLF around a
/// moving set point, `u = u_eq - K (x - x_ref)` clipped to `[0, f_max]^2`,
/// with `x_ref` at the point `lookahead` along the path beyond the nearest
/// one and a reference velocity of `v_max` towards it (zero within
/// `goal_radius` of the goal). Without the filter it cuts corners.
#[derive(Debug, Clone)]
pub struct MultirotorPathTracker {
    path: PathProgress,
    k: SMatrix<f64, 2, 6>,
    u_eq: Vector2<f64>,
    /// `f_max` (inputs in `[0, f_max]^2`).
    pub thrust_max: f64,
    /// Lookahead distance \[m\]. Default `0.5`.
    pub lookahead: f64,
    /// Cruise speed \[m/s\]. Default `0.5`.
    pub v_max: f64,
    /// Hover at the goal within this distance \[m\]. Default `0.1`.
    pub goal_radius: f64,
}

impl MultirotorPathTracker {
    /// Tracks `path` with the LQR gain `k` (`du = -K dx`) around the hover
    /// input `u_eq`, inputs in `[0, thrust_max]^2`.
    pub fn new(
        path: Vec<Vector2<f64>>,
        k: SMatrix<f64, 2, 6>,
        u_eq: Vector2<f64>,
        thrust_max: f64,
    ) -> Self {
        Self {
            path: PathProgress::new(&path),
            k,
            u_eq,
            thrust_max,
            lookahead: 0.5,
            v_max: 0.5,
            goal_radius: 0.1,
        }
    }
}

impl Controller<6, 2> for MultirotorPathTracker {
    fn control(&mut self, _t: f64, x: &SVector<f64, 6>) -> SVector<f64, 2> {
        let p = Vector2::new(x[0], x[2]);
        let Some((target, goal)) = self.path.ahead(&p, self.lookahead) else {
            return self.u_eq;
        };
        let d = target - p;
        let v = if (goal - p).norm() <= self.goal_radius || d.norm() == 0.0 {
            Vector2::zeros()
        } else {
            d * (self.v_max / d.norm())
        };
        let x_ref = SVector::<f64, 6>::from([target.x, v.x, target.y, v.y, 0.0, 0.0]);
        let u = self.u_eq - self.k * (x - x_ref);
        u.map(|f| f.clamp(0.0, self.thrust_max))
    }
}

/// An aggressive human operator of the cart-pole (paper V-B): full force
/// `±f_m`, switching at seeded random times, pushing towards the nearer wall
/// with probability `p_wall`.
#[derive(Debug, Clone)]
pub struct CartPoleOperator {
    rng: ChaCha8Rng,
    /// The force bound `f_m` \[N\].
    pub f_m: f64,
    /// Probability of pushing towards the nearer wall. Default `0.75`.
    pub p_wall: f64,
    /// Hold range \[s\]. Default `0.3 .. 1.5`.
    pub hold: (f64, f64),
    next: f64,
    current: f64,
}

impl CartPoleOperator {
    /// A seeded operator.
    pub fn new(f_m: f64, seed: u64) -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(seed),
            f_m,
            p_wall: 0.75,
            hold: (0.3, 1.5),
            next: 0.0,
            current: f_m,
        }
    }
}

impl Controller<4, 1> for CartPoleOperator {
    fn control(&mut self, t: f64, x: &SVector<f64, 4>) -> SVector<f64, 1> {
        if t >= self.next {
            let toward_wall = if x[0] >= 0.0 { 1.0 } else { -1.0 };
            let s = if self.rng.random::<f64>() < self.p_wall {
                toward_wall
            } else {
                -toward_wall
            };
            self.current = s * self.f_m;
            self.next = t + self.rng.random_range(self.hold.0..self.hold.1);
        }
        Vector1::new(self.current)
    }
}

/// An aggressive operator of the rover (paper V-D): full acceleration towards
/// the nearest obstacle up to `v_max`, with seeded random full-rate turns.
#[derive(Debug, Clone)]
pub struct RoverOperator {
    rng: ChaCha8Rng,
    targets: Vec<Vector2<f64>>,
    /// `a_m` \[m/s^2\].
    pub a_m: f64,
    /// `omega_m` \[rad/s\].
    pub omega_m: f64,
    /// Speed the operator asks for \[m/s\]. Default `0.4`.
    pub v_max: f64,
    turn_until: f64,
    next_turn: f64,
    turn: f64,
}

impl RoverOperator {
    /// A seeded operator aiming at `targets` (the obstacle centres).
    pub fn new(targets: Vec<Vector2<f64>>, a_m: f64, omega_m: f64, seed: u64) -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(seed),
            targets,
            a_m,
            omega_m,
            v_max: 0.4,
            turn_until: 0.0,
            next_turn: 2.0,
            turn: 0.0,
        }
    }

    /// Updates the obstacle centres (they move).
    pub fn set_targets(&mut self, targets: Vec<Vector2<f64>>) {
        self.targets = targets;
    }
}

impl Controller<4, 2> for RoverOperator {
    fn control(&mut self, t: f64, x: &SVector<f64, 4>) -> SVector<f64, 2> {
        let p = Vector2::new(x[0], x[1]);
        if t >= self.next_turn {
            self.turn = if self.rng.random::<bool>() {
                self.omega_m
            } else {
                -self.omega_m
            };
            self.turn_until = t + self.rng.random_range(0.4..1.2);
            self.next_turn = t + self.rng.random_range(2.0..5.0);
        }
        let a = (4.0 * (self.v_max - x[2])).clamp(-self.a_m, self.a_m);
        if t < self.turn_until {
            return Vector2::new(a, self.turn);
        }
        let omega = self
            .targets
            .iter()
            .min_by(|a, b| (*a - p).norm().total_cmp(&(*b - p).norm()))
            .map_or(0.0, |c| {
                let d = c - p;
                (3.0 * wrap(d.y.atan2(d.x) - x[3])).clamp(-self.omega_m, self.omega_m)
            });
        Vector2::new(a, omega)
    }
}
