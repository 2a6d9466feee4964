#![allow(dead_code)] // shared by several bench targets, each using a part
//! The four scenario filters of design.md, built as the experiments build
//! them, and states sampled along their closed-loop trajectories.

use lbcbf::dynamics::{CartPole, PlanarMultirotor, Rover, RoverParams};
use lbcbf::filter::{FilterSettings, LinearAlpha, QpBackend, SwitchingFilter};
use lbcbf::geometry::{Boundary, Inflation, RandomDiskWorld, RandomGridWorld, World};
use lbcbf::grid::{GridAlignment, MarginMap, MarginSettings};
use lbcbf::lyapunov::{QuadraticClf, RoverClf, RoverClfParams};
use lbcbf::sim::scenario::{self, ScenarioOptions};
use nalgebra::{SMatrix, SVector};

pub fn settings(gamma: f64, delta_t: f64, backend: QpBackend) -> FilterSettings<LinearAlpha> {
    FilterSettings {
        alpha: LinearAlpha { gamma },
        delta_t,
        backend,
        ..Default::default()
    }
}

pub struct Multirotor {
    pub world: World,
    pub clf: QuadraticClf<6>,
    pub margin: MarginSettings,
}

pub fn multirotor() -> Multirotor {
    let m = PlanarMultirotor::new(Default::default()).unwrap();
    let (clf, _) = QuadraticClf::from_lqr(
        &m,
        &(SMatrix::identity() * 10.0),
        &(SMatrix::identity() * 10.0),
        &Default::default(),
    )
    .unwrap();
    Multirotor {
        world: RandomGridWorld::multirotor().generate(1).unwrap(),
        clf,
        margin: MarginSettings {
            b: 6.0,
            inflation: Inflation::InfNormBox,
            ..Default::default()
        },
    }
}

pub fn multirotor_filter(
    backend: QpBackend,
) -> SwitchingFilter<PlanarMultirotor, QuadraticClf<6>, 6, 2> {
    let s = multirotor();
    let map = MarginMap::build(&s.world, &s.clf, 0.5, s.margin).unwrap();
    SwitchingFilter::new(
        PlanarMultirotor::new(Default::default()).unwrap(),
        s.clf,
        map,
        settings(10.0, 0.0, backend),
    )
    .unwrap()
}

pub fn cartpole_parts() -> (World, QuadraticClf<4>, MarginSettings) {
    let m = CartPole::new(Default::default()).unwrap();
    let (clf, _) = QuadraticClf::from_lqr(
        &m,
        &SMatrix::identity(),
        &SMatrix::identity(),
        &Default::default(),
    )
    .unwrap();
    let world = World::new(
        [-3.0, -1.0],
        [3.0, 1.0],
        vec![],
        0.0,
        None,
        None,
        Boundary::WallsX,
    )
    .unwrap();
    (
        world,
        clf,
        MarginSettings {
            b: 0.5,
            ..Default::default()
        },
    )
}

pub fn cartpole_filter(backend: QpBackend) -> SwitchingFilter<CartPole, QuadraticClf<4>, 4, 1> {
    let (world, clf, margin) = cartpole_parts();
    let map = MarginMap::build(&world, &clf, 0.01, margin).unwrap();
    SwitchingFilter::new(
        CartPole::new(Default::default()).unwrap(),
        clf,
        map,
        settings(2.0, 0.0, backend),
    )
    .unwrap()
}

pub fn rover_parts() -> (World, RoverClf, MarginSettings) {
    let clf = RoverClf::new(RoverClfParams::default()).unwrap();
    let margin = MarginSettings {
        b: f64::INFINITY,
        inflation: Inflation::InfNormBox,
        alignment: GridAlignment::Nodes,
        ..Default::default()
    };
    (RandomGridWorld::rover().generate(101).unwrap(), clf, margin)
}

pub fn rover_filter(backend: QpBackend) -> SwitchingFilter<Rover, RoverClf, 4, 2> {
    let (world, clf, margin) = rover_parts();
    let map = MarginMap::build(&world, &clf, 0.25, margin).unwrap();
    SwitchingFilter::new(
        Rover::new(RoverParams::SIMULATION).unwrap(),
        clf,
        map,
        settings(1.5, 0.0, backend),
    )
    .unwrap()
}

pub fn rover_hw_parts() -> (World, RoverClf, MarginSettings) {
    let clf = RoverClf::new(RoverClfParams {
        a_m: 0.18,
        ..Default::default()
    })
    .unwrap();
    let margin = MarginSettings {
        b: 0.1,
        epsilon: scenario::SAMPLED_DATA_EPSILON,
        ..Default::default()
    };
    (
        RandomDiskWorld::default().generate(200).unwrap(),
        clf,
        margin,
    )
}

pub fn rover_hw_filter(backend: QpBackend) -> SwitchingFilter<Rover, RoverClf, 4, 2> {
    let (world, clf, margin) = rover_hw_parts();
    let map = MarginMap::build(&world, &clf, 0.02, margin).unwrap();
    SwitchingFilter::new(
        Rover::new(RoverParams::HARDWARE).unwrap(),
        clf,
        map,
        settings(1.0, 0.0, backend),
    )
    .unwrap()
}

/// States along the (quick) closed-loop trajectory of a scenario.
pub fn trajectory_states<const N: usize>(name: &str) -> Vec<SVector<f64, N>> {
    let opts = ScenarioOptions {
        seed: 0,
        quick: true,
    };
    let run = match name {
        "multirotor" => scenario::multirotor(1, 6.0, &opts),
        "cartpole" => scenario::cartpole(0.5, &opts),
        "rover" => scenario::rover(1, &opts),
        _ => scenario::rover_hw(&opts),
    }
    .unwrap();
    run.filtered
        .samples
        .iter()
        .step_by((run.filtered.samples.len() / 200).max(1))
        .map(|s| SVector::from_column_slice(&s.x))
        .collect()
}
