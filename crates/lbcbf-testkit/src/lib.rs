//! Shared fixtures of the lbcbf test suites: the rover hardware filter on a
//! small arena or a random disk world, and the LQR CLFs of the multirotor
//! and the cart-pole, built one way for every test.
//!
//! Not published; the crates' own tests and the workspace tests depend on
//! it as a dev-dependency.
#![warn(missing_docs)]

use lbcbf_dynamics::{CartPole, PlanarMultirotor, Rover, RoverParams};
use lbcbf_filter::{
    FilterBuilder, FilterError, FilterSettings, LinearAlpha, QpBackend, Selection, SwitchingFilter,
};
use lbcbf_geometry::{Obstacle, RandomDiskWorld, World};
use lbcbf_lyapunov::{CareSettings, QuadraticClf, RoverClf, RoverClfParams};
use nalgebra::SMatrix;
use rand::{RngExt, SeedableRng};
pub use rand_chacha::ChaCha8Rng;

/// The rover hardware filter type.
pub type RoverFilter = SwitchingFilter<Rover, RoverClf, 4, 2>;

/// The rover hardware CLF level `b` of the fixtures.
pub const ROVER_HW_B: f64 = 0.1;

/// The fixtures' grid spacing \[m\] (coarser than the scenario's 0.02 so
/// that tests build their maps in milliseconds).
pub const ROVER_HW_SPACING: f64 = 0.05;

/// The rover hardware model and its CLF (26) (`a_m = 0.18`).
pub fn rover_hw_model() -> (Rover, RoverClf) {
    let params = RoverParams::HARDWARE;
    let model = Rover::new(params).expect("hardware parameters are valid");
    let clf = RoverClf::new(RoverClfParams {
        a_m: params.a_m,
        ..Default::default()
    })
    .expect("the default CLF weights are valid");
    (model, clf)
}

/// A 3 m x 3 m arena with two disks of radius 0.25 and the robot radius
/// 0.25.
pub fn rover_hw_arena() -> World {
    World::builder([0.0, 0.0], [3.0, 3.0])
        .obstacle(Obstacle::ball([1.5, 1.5], 0.25))
        .obstacle(Obstacle::ball([2.3, 0.7], 0.25))
        .robot_radius(0.25)
        .build()
        .expect("the arena is valid")
}

/// Random disk world `seed` of the rover hardware family.
pub fn rover_hw_disks(seed: u64) -> World {
    RandomDiskWorld::default()
        .generate(seed)
        .expect("the random disk generator succeeds")
}

/// The rover hardware filter on `world` (`b = 0.1`, `gamma = 1`, grid
/// [`ROVER_HW_SPACING`]) with the switching interval, selection rule and
/// QP backend given.
pub fn rover_hw_filter(
    world: &World,
    delta_t: f64,
    selection: Selection,
    backend: QpBackend,
) -> RoverFilter {
    rover_hw_filter_with(
        world,
        FilterSettings {
            alpha: LinearAlpha { gamma: 1.0 },
            delta_t,
            selection,
            backend,
            ..Default::default()
        },
    )
    .expect("the rover hardware fixture builds")
}

/// The rover hardware filter on `world` (`b = 0.1`, grid
/// [`ROVER_HW_SPACING`]) with any filter settings (the builder's error for
/// invalid ones).
pub fn rover_hw_filter_with(
    world: &World,
    settings: FilterSettings,
) -> Result<RoverFilter, FilterError> {
    let (model, clf) = rover_hw_model();
    FilterBuilder::new(model, clf)
        .spacing(ROVER_HW_SPACING)
        .b(ROVER_HW_B)
        .settings(settings)
        .build(world)
}

/// The tests' one seeded generator (ChaCha8: the same stream on every
/// machine).
pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// A uniform in `[0, 1)` from `rng`.
pub fn uniform(rng: &mut ChaCha8Rng) -> f64 {
    rng.random()
}

/// A proptest strategy for states: `N` entries uniform in `[-scale, scale)`.
pub fn state<const N: usize>(
    scale: f64,
) -> impl proptest::strategy::Strategy<Value = nalgebra::SVector<f64, N>> {
    use proptest::strategy::Strategy;
    proptest::collection::vec(-scale..scale, N)
        .prop_map(|v| nalgebra::SVector::from_column_slice(&v))
}

/// The planar multirotor's LQR CLF with `Q = q_scale I`, `R = r_scale I`
/// (the paper's Table I: both 10).
pub fn multirotor_clf(q_scale: f64, r_scale: f64) -> QuadraticClf<6> {
    let m = PlanarMultirotor::new(Default::default()).expect("default parameters are valid");
    QuadraticClf::from_lqr(
        &m,
        &(SMatrix::<f64, 6, 6>::identity() * q_scale),
        &(SMatrix::<f64, 2, 2>::identity() * r_scale),
        &CareSettings::default(),
    )
    .expect("the multirotor is stabilisable")
    .0
}

/// The cart-pole's LQR CLF with `Q = I`, `R = 1`.
pub fn cartpole_clf() -> QuadraticClf<4> {
    let m = CartPole::new(Default::default()).expect("default parameters are valid");
    QuadraticClf::from_lqr(
        &m,
        &SMatrix::<f64, 4, 4>::identity(),
        &SMatrix::<f64, 1, 1>::identity(),
        &CareSettings::default(),
    )
    .expect("the cart-pole is stabilisable")
    .0
}

/// One classical Runge–Kutta 4 step of `dt` of the model itself under the
/// held input `u` (the plant of the closed-loop tests).
pub fn rk4_held<S, const N: usize, const M: usize>(
    model: &S,
    x: &nalgebra::SVector<f64, N>,
    u: &nalgebra::SVector<f64, M>,
    dt: f64,
) -> nalgebra::SVector<f64, N>
where
    S: lbcbf_dynamics::ControlAffine<N, M>,
{
    let rhs = |y: &nalgebra::SVector<f64, N>| model.dynamics(y, u);
    let k1 = rhs(x);
    let k2 = rhs(&(x + k1 * (dt / 2.0)));
    let k3 = rhs(&(x + k2 * (dt / 2.0)));
    let k4 = rhs(&(x + k3 * dt));
    x + (k1 + 2.0 * k2 + 2.0 * k3 + k4) * (dt / 6.0)
}
