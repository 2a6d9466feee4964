//! The rover in BARN-like clutter (unit cylinders on a 0.15 m grid) at the
//! Jackal's limits, told its 50 Hz hold: the default fallback keeps `h >= 0`
//! between samples, and the step is rarely infeasible, where a rover at
//! rest at the edge of `C` once fell back every step and left `C`.

mod barn_world_278;

use lbcbf_dynamics::{Rover, RoverParams};
use lbcbf_filter::{
    FilterBuilder, FilterSettings, FilterStatus, LinearAlpha, SwitchingFilter, TimingSettings,
};
use lbcbf_geometry::{Boundary, Obstacle, World};
use lbcbf_lyapunov::{RoverClf, RoverClfParams};
use nalgebra::{Vector2, Vector4};
use proptest::prelude::*;

const PERIOD: f64 = 0.02;
const SUBSTEPS: usize = 10;
/// The Jackal's limits and top speed.
const JACKAL: RoverParams = RoverParams::JACKAL;
const V_MAX: f64 = 2.0;
/// The disk covering the Jackal's 0.508 m x 0.430 m footprint.
const RADIUS: f64 = 0.333;

type Jackal = SwitchingFilter<Rover, RoverClf, 4, 2, LinearAlpha>;

fn jackal(world: &World) -> (Rover, Jackal) {
    let model = Rover::new(JACKAL).unwrap();
    let clf = RoverClf::new(RoverClfParams {
        a_m: JACKAL.a_m,
        mu_v: 0.1,
        ..Default::default()
    })
    .unwrap();
    let settings = FilterSettings {
        alpha: LinearAlpha { gamma: 1.0 },
        timing: TimingSettings::sampled(1.0 / PERIOD, 0.0, 0.0),
        ..Default::default()
    };
    let filter = FilterBuilder::new(model.clone(), clf)
        .spacing(0.05)
        .b(10.0)
        .settings(settings)
        .build(world)
        .unwrap();
    (model, filter)
}

/// Pure pursuit of `carrot` at up to the top speed.
fn pursue(x: &Vector4<f64>, carrot: &Vector2<f64>) -> Vector2<f64> {
    let to = carrot - Vector2::new(x[0], x[1]);
    let e = (to.y.atan2(to.x) - x[3] + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
        - std::f64::consts::PI;
    let v_ref = V_MAX * e.cos().max(0.2);
    Vector2::new(
        (3.0 * (v_ref - x[2])).clamp(-JACKAL.a_m, JACKAL.a_m),
        (3.0 * e).clamp(-JACKAL.omega_m, JACKAL.omega_m),
    )
}

/// What a closed loop saw: the least `max_q h_q` over every substep, and
/// the steps that fell back.
#[derive(Debug)]
struct Loop {
    min_h: f64,
    fallbacks: usize,
    steps: usize,
}

/// The filter pursuing `carrot` from `x` for `seconds`, the plant the
/// model itself (RK4, `SUBSTEPS` per hold).
fn drive(
    model: &Rover,
    f: &mut Jackal,
    mut x: Vector4<f64>,
    carrot: Vector2<f64>,
    seconds: f64,
) -> Loop {
    let mut run = Loop {
        min_h: f64::INFINITY,
        fallbacks: 0,
        steps: 0,
    };
    let dt = PERIOD / SUBSTEPS as f64;
    for k in 0..(seconds / PERIOD).round() as usize {
        let out = f.step(k as f64 * PERIOD, &x, &pursue(&x, &carrot)).unwrap();
        run.steps += 1;
        run.fallbacks += usize::from(out.status == FilterStatus::Fallback);
        let u = out.u;
        for _ in 0..SUBSTEPS {
            x = lbcbf_testkit::rk4_held(model, &x, &u, dt);
            run.min_h = run.min_h.min(f.h_max(&x).unwrap().h);
        }
    }
    run
}

/// BARN's world 278 from a state of a kinematic run of pure pursuit along
/// BARN's path, 58 s in: the rover creeps at the edge of `C`, its carrot
/// behind a gap the covering disk does not pass. Four seconds later the
/// step was infeasible (no input of `U` certified at rest), and falling
/// back by `hdot` ascent drove it out of `C` (`h` -8e-4) at 80 fallbacks a
/// second; the held row over the braking box certifies an input there,
/// and the fallback can brake.
#[test]
fn world_278_at_the_edge_of_c_stays_in_it() {
    let world = World::builder([-4.7, -0.2], [0.2, 14.0])
        .obstacles(
            barn_world_278::CYLINDERS
                .iter()
                .map(|c| Obstacle::ball(*c, barn_world_278::CYLINDER_RADIUS)),
        )
        .robot_radius(RADIUS)
        .boundary(Boundary::Open)
        .build()
        .unwrap();
    let (model, mut f) = jackal(&world);
    let x = Vector4::new(
        -3.747014075544093,
        5.7925535549890155,
        0.021881299290846812,
        1.3210499288704467,
    );
    assert!(f.h_max(&x).unwrap().h >= 0.0);
    let run = drive(&model, &mut f, x, Vector2::new(-3.975, 6.5), 20.0);
    assert!(run.min_h >= 0.0, "{run:?}");
    assert!(
        run.fallbacks * 100 <= run.steps,
        "the step falls back in more than 1 % of the steps: {run:?}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 48,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x0001_bcbf),
        ..ProptestConfig::default()
    })]

    /// From a state in `C` of a random field, pure pursuit of a point
    /// across it for 6 s: `h >= 0` at every substep, and fallbacks rare.
    #[test]
    fn barn_like_fields_keep_h_nonnegative(case in lbcbf_testkit::barn_like_case(0.05..0.25)) {
        let cylinders = lbcbf_testkit::barn_like_field(case.seed, case.fill);
        let world = lbcbf_testkit::barn_like_world(&cylinders, RADIUS);
        let (model, mut f) = jackal(&world);
        let start = lbcbf_testkit::barn_like_start(case.seed, case.speed, case.heading, |x| {
            f.h_max(x).unwrap().h >= 1e-3
        });
        prop_assume!(start.is_some());
        let x = start.unwrap_or_default();
        let run = drive(&model, &mut f, x, case.carrot, 6.0);
        prop_assert!(run.min_h >= 0.0, "{:?}", run);
        prop_assert!(run.fallbacks * 20 <= run.steps, "{:?}", run);
    }
}
