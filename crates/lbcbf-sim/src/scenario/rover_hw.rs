//! The rover hardware scenario in simulation (paper V-D, Fig. 9).

use std::time::Instant;

use lbcbf_dynamics::Rover;
use lbcbf_filter::{FilterSettings, LinearAlpha, SwitchingFilter, TimingSettings};
use lbcbf_geometry::{Obstacle, RandomDiskWorld, World};
use lbcbf_lyapunov::RoverClf;
use nalgebra::{Vector2, Vector4};

use super::families::{
    FamilySettings, HARDWARE_BOUND_REUSE, HARDWARE_MISMATCH, HARDWARE_RATE_HZ, HARDWARE_SLEW,
    lookahead_horizon,
};
use super::run::{Parts, RunOutput, ScenarioOptions, run_parts};
use crate::closed_loop::{LoopMode, LoopSettings, Mismatch, PositionNoise};
use crate::error::SimError;
use crate::integrator::Dopri5Settings;
use crate::references::RoverOperator;

/// How the obstacles move (as if pushed around under motion capture).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObstacleMotion {
    /// Radius of each obstacle's circular drift \[m\]. Default `0.15`.
    pub amplitude: f64,
    /// Period of the drift \[s\]. Default `20`.
    pub period: f64,
    /// Motion-capture update period \[s\]. Default `0.1` (10 Hz).
    pub update_period: f64,
    /// An obstacle is not moved while the robot is closer than this to its
    /// new position \[m\] (people move obstacles away from the robot).
    /// Default `0.8`.
    pub keep_away: f64,
    /// The obstacles' speed bound \[m/s\]: each update moves an obstacle
    /// towards its drift position by at most `max_speed * update_period`
    /// (after a pause near the robot it catches up at this speed). The
    /// filter may be told it ([`HardwareTiming::obstacle_speed`]). Default `0.1`
    /// (the drift alone is `2 pi amplitude / period`, 0.047 m/s).
    pub max_speed: f64,
}

impl Default for ObstacleMotion {
    fn default() -> Self {
        Self {
            amplitude: 0.15,
            period: 20.0,
            update_period: 0.1,
            keep_away: 0.8,
            max_speed: 0.1,
        }
    }
}

/// The rover hardware filter, whose map the obstacle motion updates.
pub type RoverHwFilter = SwitchingFilter<Rover, RoverClf, 4, 2, LinearAlpha>;

impl ObstacleMotion {
    /// The loop hook that moves `world`'s obstacles (the disks of a
    /// [`RandomDiskWorld`]) on their drifts, one mocap update per call
    /// (`LoopSettings::hook_period = update_period`): each update moves an
    /// obstacle towards its drift position by at most `max_speed *
    /// update_period`, unless the robot is within `keep_away` of the new
    /// position, and updates the filter's map (`W(q)` incrementally) and
    /// its map time (the obstacles were observed, moved or not). The
    /// rover-hw scenario's and its campaign's obstacles move this way.
    pub fn hook(
        self,
        world: &World,
    ) -> impl FnMut(
        f64,
        &Vector2<f64>,
        &mut World,
        Option<&mut RoverHwFilter>,
    ) -> Result<Option<f64>, SimError>
    + use<> {
        let motion = self;
        let base: Vec<[f64; 2]> = world.obstacles().iter().map(|o| o.center).collect();
        let mut now: Vec<Vector2<f64>> = base.iter().map(|&c| Vector2::from(c)).collect();
        let step_max = motion.max_speed * motion.update_period;
        let radius = RandomDiskWorld::default().radius;
        let (lo, hi) = world.bounds();
        move |t: f64, p: &Vector2<f64>, w: &mut World, f: Option<&mut RoverHwFilter>| {
            let Some(f) = f else { return Ok(None) };
            // the obstacles are observed at this tick, moved or not
            f.set_map_time(t)?;
            let mut spent = 0.0;
            let mut moved = false;
            for (k, (c, cur)) in base.iter().zip(now.iter_mut()).enumerate() {
                let phase =
                    std::f64::consts::TAU * (t / motion.period + k as f64 / base.len() as f64);
                let target = Vector2::new(
                    (c[0] + motion.amplitude * phase.cos())
                        .clamp(lo.x + radius + 1e-6, hi.x - radius - 1e-6),
                    (c[1] + motion.amplitude * phase.sin())
                        .clamp(lo.y + radius + 1e-6, hi.y - radius - 1e-6),
                );
                let to = target - *cur;
                let nc = if to.norm() > step_max {
                    *cur + to * (step_max / to.norm())
                } else {
                    target
                };
                if (nc - p).norm() < motion.keep_away || nc == *cur {
                    continue;
                }
                *cur = nc;
                let ob = Obstacle::ball([nc.x, nc.y], radius);
                let t0 = Instant::now();
                f.map_mut().set_obstacle(k, &ob)?;
                spent += t0.elapsed().as_nanos() as f64;
                *w = w.with_obstacle(k, ob)?;
                moved = true;
            }
            Ok(moved.then_some(spent))
        }
    }
}

/// The timing of a rover hardware run: the true one of the simulated
/// robot, and what the filter is told.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HardwareTiming {
    /// The controller rate \[Hz\]. Default [`HARDWARE_RATE_HZ`].
    pub rate_hz: f64,
    /// The robot's true command delay and actuator lag. Default
    /// [`HARDWARE_MISMATCH`].
    pub truth: Mismatch,
    /// What the filter is told (its predictor and hold tightening), `None`
    /// for the continuous-time filter of the paper (no prediction, no
    /// tightening: the "before" of `docs/experiments.md`). Default
    /// `Some(truth)`.
    pub told: Option<Mismatch>,
    /// Standard deviation of the position noise on the measured state
    /// \[m\] (`0`: none). Default `0`.
    pub noise_std: f64,
    /// The filter's slew limit ([`TimingSettings::slew`]; only with
    /// `told`). Default [`HARDWARE_SLEW`].
    pub slew: f64,
    /// The obstacles' speed bound the filter is told
    /// ([`FilterSettings::obstacle_speed`], m/s; the truth is
    /// [`ObstacleMotion::max_speed`]). Default: the truth, the default
    /// [`ObstacleMotion::max_speed`] (`0` is the paper's assumption that
    /// obstacles do not move between updates, which the run breaks by at
    /// most one update's motion).
    pub obstacle_speed: f64,
    /// Whether the filter runs the braking look-ahead over
    /// [`lookahead_horizon`] ([`TimingSettings::lookahead`]; only with
    /// `told`, and for the rover sampled). Default `true`.
    pub lookahead: bool,
}

impl Default for HardwareTiming {
    fn default() -> Self {
        Self {
            rate_hz: HARDWARE_RATE_HZ,
            truth: HARDWARE_MISMATCH,
            told: Some(HARDWARE_MISMATCH),
            noise_std: 0.0,
            slew: HARDWARE_SLEW,
            obstacle_speed: ObstacleMotion::default().max_speed,
            lookahead: true,
        }
    }
}

impl HardwareTiming {
    /// The filter's timing settings.
    pub fn filter_timing(&self) -> TimingSettings {
        match self.told {
            Some(m) => TimingSettings {
                slew: self.slew,
                bound_reuse: HARDWARE_BOUND_REUSE,
                lookahead: if self.lookahead {
                    lookahead_horizon(1.0 / self.rate_hz, m.actuator_lag)
                } else {
                    0.0
                },
                ..TimingSettings::sampled(self.rate_hz, m.command_delay, m.actuator_lag)
            },
            None => TimingSettings::CONTINUOUS,
        }
    }
}

/// The rover hardware scenario ([`FamilySettings::ROVER_HW`],
/// [`HARDWARE_MISMATCH`], [`HARDWARE_RATE_HZ`]): a 3 m x 3 m arena with 5 disk obstacles of
/// radius 0.25 that move (10 Hz updates, each an incremental `W(q)`
/// update), `r = 0.25`, `a_m = 0.18`, `omega_m = 1.4`, `b = 0.1`,
/// `gamma = 1`, grid 0.02 (about 22,000 points), `delta_t = 0.01 s`, a
/// 100 Hz sampled-data controller with a 20 ms command delay and a 50 ms
/// actuator lag, an aggressive operator driving at the obstacles.
pub fn rover_hw(opts: &ScenarioOptions) -> Result<RunOutput, SimError> {
    rover_hw_with(
        opts,
        ObstacleMotion::default(),
        &opts.hardware.unwrap_or_default(),
    )
}

/// [`rover_hw`] with the obstacle motion and the timing given.
pub fn rover_hw_with(
    opts: &ScenarioOptions,
    motion: ObstacleMotion,
    timing: &HardwareTiming,
) -> Result<RunOutput, SimError> {
    let (rate_hz, mismatch) = (timing.rate_hz, timing.truth);
    let family = FamilySettings::ROVER_HW;
    let (model, clf) = super::families::rover_hw_model()?;
    let params = *model.params();
    let world = RandomDiskWorld::default().generate(opts.seed * 1000 + 200)?;
    let start = world.start().unwrap_or_default();
    let centers: Vec<Vector2<f64>> = world
        .obstacles()
        .iter()
        .map(|o| Vector2::from(o.center))
        .collect();
    let reference = RoverOperator::new(
        centers.clone(),
        params.a_m,
        params.omega_m,
        opts.seed.wrapping_add(29),
    );
    // the filter is told the timing (predictor and hold tightening, see
    // docs/method.md); the obstacles move every mocap tick: the family's argmax index is the
    // branch and bound, cheap to update (the hull would be repaired after
    // each of the 5 moves)
    let loop_settings = LoopSettings {
        mode: LoopMode::SampledData { rate_hz },
        horizon: if opts.quick { 5.0 } else { 60.0 },
        // sampled data: no forced acceptance (the right-hand side is smooth between ticks)
        integrator: Dopri5Settings {
            h_floor: 0.0,
            ..opts.integrator()
        },
        mismatch,
        goal_radius: None,
        hook_period: Some(motion.update_period),
        position_noise: (timing.noise_std > 0.0).then_some(PositionNoise {
            std: timing.noise_std,
            seed: opts.seed.wrapping_add(31),
        }),
        ..Default::default()
    };
    let settings = family.record(serde_json::json!({
        "model": "ground rover (25), hardware parameters", "clf": "(26)",
        "obstacles": "5 disks r = 0.25, moving",
        "robot_radius": world.robot_radius(), "rate_hz": rate_hz,
        "command_delay": mismatch.command_delay, "actuator_lag": mismatch.actuator_lag,
        "told_delay": timing.told.map(|m| m.command_delay),
        "told_lag": timing.told.map(|m| m.actuator_lag),
        "noise_std": timing.noise_std, "slew": timing.told.map(|_| timing.slew),
        "obstacle_drift_amplitude": motion.amplitude, "obstacle_drift_period": motion.period,
        "mocap_rate_hz": 1.0 / motion.update_period, "keep_away": motion.keep_away,
        "obstacle_max_speed": motion.max_speed, "told_obstacle_speed": timing.obstacle_speed,
        "horizon": loop_settings.horizon, "world_seed": opts.seed * 1000 + 200,
        "mode": "sampled_data",
    }));
    let mut hook = motion.hook(&world);
    run_parts(
        Parts {
            name: "rover-hw".to_string(),
            scenario: "rover-hw",
            model,
            clf,
            world,
            d: family.grid,
            margin: family.margin(),
            filter: FilterSettings {
                timing: timing.filter_timing(),
                obstacle_speed: timing.obstacle_speed,
                map_interval: motion.update_period,
                fallback: opts.fallback,
                ..family.filter()
            },
            reference,
            unfiltered_reference: None,
            x0: Vector4::new(start.x, start.y, 0.0, std::f64::consts::FRAC_PI_4),
            loop_settings,
            state_names: ["px", "py", "v", "theta"],
            input_names: ["a", "omega"],
            speed: |x| x[2].abs(),
            settings,
        },
        Some(&mut hook),
    )
}
