//! The simulated LiDAR of a navigate run: the people walk, a 360-beam scan
//! with range noise sees them, and the returns the map does not explain go
//! to the filter's scan layer.

use std::cell::RefCell;

use lbcbf::map::{DistanceField, Lidar, LidarSettings, OccupancyGrid};
use nalgebra::Vector2;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::people::People;

/// The scanner, the people it sees and its noise.
pub(super) struct Scanner<'a> {
    grid: &'a OccupancyGrid,
    field: &'a DistanceField,
    people: &'a RefCell<People>,
    lidar: Lidar,
    /// The hit disks' radius: three range deviations and half a cell.
    rho: f64,
    noise: Noise,
    /// Scans taken.
    pub(super) scans: usize,
}

impl<'a> Scanner<'a> {
    /// The default LiDAR over `grid`, seeing `people`, its noise seeded by
    /// `seed`.
    pub(super) fn new(
        grid: &'a OccupancyGrid,
        field: &'a DistanceField,
        people: &'a RefCell<People>,
        seed: u64,
    ) -> Result<Self, String> {
        let settings = LidarSettings::default();
        let lidar = Lidar::new(settings).map_err(|e| e.to_string())?;
        Ok(Self {
            grid,
            field,
            people,
            lidar,
            rho: 3.0 * settings.range_std + 0.5 * grid.resolution(),
            noise: Noise(ChaCha8Rng::seed_from_u64(seed.wrapping_add(0x5EED))),
            scans: 0,
        })
    }

    /// The LiDAR's settings.
    pub(super) fn settings(&self) -> LidarSettings {
        *self.lidar.settings()
    }

    /// The hit disks' radius \[m\].
    pub(super) fn rho(&self) -> f64 {
        self.rho
    }

    /// Moves the people to time `t` and scans from `p`: the returns the map
    /// does not explain (those it explains are in its field already).
    pub(super) fn hits(&mut self, t: f64, p: &Vector2<f64>) -> Vec<Vector2<f64>> {
        let grid = self.grid;
        self.people.borrow_mut().step(grid, self.field, t, p);
        let disks = self.people.borrow().disks();
        let noise = &mut self.noise;
        self.lidar
            .scan(grid, true, p, 0.0, &disks, &mut || noise.normal());
        self.scans += 1;
        let reach = self.rho + grid.resolution();
        self.lidar
            .hits()
            .iter()
            .copied()
            .filter(|h| grid.clearance(h, reach, true) > reach)
            .collect()
    }
}

/// The range noise's generator (seeded ChaCha8).
struct Noise(ChaCha8Rng);

impl Noise {
    /// A uniform in `(0, 1]` (the logarithm below needs it positive).
    fn uniform(&mut self) -> f64 {
        1.0 - self.0.random::<f64>()
    }

    /// A standard normal, clipped at 3 sigma (the hit disks' radius bounds
    /// it).
    fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()).clamp(-3.0, 3.0)
    }
}
