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

/// A BARN-like field: the centres of cylinders of radius 0.075 m on the
/// 0.15 m grid of a 3 m x 3 m square at the origin, each cell filled with
/// probability `fill` (seeded).
pub fn barn_like_field(seed: u64, fill: f64) -> Vec<[f64; 2]> {
    let mut r = rng(seed);
    let mut c = Vec::new();
    for i in 0..20 {
        for j in 0..20 {
            if uniform(&mut r) < fill {
                c.push([0.075 + 0.15 * i as f64, 0.075 + 0.15 * j as f64]);
            }
        }
    }
    c
}

/// One case of a BARN-like closed loop: the field's seed and fill, the
/// start's speed and heading, and the point pursued.
#[derive(Debug, Clone, Copy)]
pub struct BarnLikeCase {
    /// The field's seed ([`barn_like_field`]).
    pub seed: u64,
    /// The probability that a cell holds a cylinder.
    pub fill: f64,
    /// The start's speed \[m/s\].
    pub speed: f64,
    /// The start's heading \[rad\].
    pub heading: f64,
    /// The point pursued.
    pub carrot: nalgebra::Vector2<f64>,
}

/// BARN-like cases with a fill in `fill`, speeds in `[-0.2, 0.5)`, any
/// heading and a carrot in the field's square.
pub fn barn_like_case(
    fill: std::ops::Range<f64>,
) -> impl proptest::strategy::Strategy<Value = BarnLikeCase> {
    use proptest::strategy::Strategy;
    (
        0u64..1_000_000,
        fill,
        -0.2f64..0.5,
        -3.2f64..3.2,
        (0.0f64..3.0, 0.0f64..3.0),
    )
        .prop_map(|(seed, fill, speed, heading, c)| BarnLikeCase {
            seed,
            fill,
            speed,
            heading,
            carrot: nalgebra::Vector2::new(c.0, c.1),
        })
}

/// The BARN-like field's world: the cylinders of
/// [`barn_like_field`] as balls in the bounds `[-0.5, 3.5]^2`, open, with
/// the robot disk `radius` (0: the footprint's layers place the robot).
pub fn barn_like_world(cylinders: &[[f64; 2]], radius: f64) -> World {
    World::builder([-0.5, -0.5], [3.5, 3.5])
        .obstacles(cylinders.iter().map(|c| Obstacle::ball(*c, 0.075)))
        .robot_radius(radius)
        .boundary(lbcbf_geometry::Boundary::Open)
        .build()
        .expect("a BARN-like field fits its bounds")
}

/// The first of 400 seeded positions in the field's square with speed
/// `speed` and heading `heading` that `inside` accepts (a start in `C`).
pub fn barn_like_start(
    seed: u64,
    speed: f64,
    heading: f64,
    inside: impl Fn(&nalgebra::Vector4<f64>) -> bool,
) -> Option<nalgebra::Vector4<f64>> {
    let mut r = rng(seed ^ 0x5eed);
    (0..400).find_map(|_| {
        let p = (3.0 * uniform(&mut r), 3.0 * uniform(&mut r));
        let x = nalgebra::Vector4::new(p.0, p.1, speed, heading);
        inside(&x).then_some(x)
    })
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
