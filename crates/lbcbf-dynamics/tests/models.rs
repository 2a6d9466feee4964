//! Model tests: Jacobians against finite differences, translational
//! symmetry, the cart-pole against a direct solve of (24), the multirotor's
//! hover linearisation against the hand-derived matrices.

use lbcbf_dynamics::{
    CartPole, CartPoleParams, ControlAffine, DynamicsError, InvalidSetting, MultirotorParams,
    NonFinite, PlanarMultirotor, Rover, RoverParams, close, linearize, linearize_at_equilibrium,
};
use nalgebra::{Matrix2, SMatrix, SVector, Vector2};
use proptest::prelude::*;

/// Central finite-difference Jacobians of `f + g u`.
fn fd_jacobians<S: ControlAffine<N, M>, const N: usize, const M: usize>(
    m: &S,
    x: &SVector<f64, N>,
    u: &SVector<f64, M>,
) -> (SMatrix<f64, N, N>, SMatrix<f64, N, M>) {
    let h = 1e-6;
    let mut a = SMatrix::<f64, N, N>::zeros();
    for j in 0..N {
        let mut xp = *x;
        let mut xm = *x;
        xp[j] += h;
        xm[j] -= h;
        a.set_column(j, &((m.dynamics(&xp, u) - m.dynamics(&xm, u)) / (2.0 * h)));
    }
    let mut b = SMatrix::<f64, N, M>::zeros();
    for j in 0..M {
        let mut up = *u;
        let mut um = *u;
        up[j] += h;
        um[j] -= h;
        b.set_column(j, &((m.dynamics(x, &up) - m.dynamics(x, &um)) / (2.0 * h)));
    }
    (a, b)
}

fn assert_jacobians_match<S: ControlAffine<N, M>, const N: usize, const M: usize>(
    m: &S,
    x: &SVector<f64, N>,
    u: &SVector<f64, M>,
) {
    let lin = linearize(m, x, u).unwrap();
    let (a, b) = fd_jacobians(m, x, u);
    for (ad, fd) in lin.a.iter().zip(a.iter()) {
        assert!(
            close(*ad, *fd, 1e-6, 1e-6),
            "A: AD {ad} vs FD {fd} at {x:?}"
        );
    }
    for (ad, fd) in lin.b.iter().zip(b.iter()) {
        assert!(
            close(*ad, *fd, 1e-6, 1e-6),
            "B: AD {ad} vs FD {fd} at {x:?}"
        );
    }
}

use lbcbf_testkit::state;

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 64,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x0001_bcbf),
        ..ProptestConfig::default()
    })]

    #[test]
    fn multirotor_jacobians_match_finite_differences(x in state::<6>(3.0), u in state::<2>(2.0)) {
        assert_jacobians_match(&PlanarMultirotor::new(Default::default()).unwrap(), &x, &u);
    }

    #[test]
    fn cartpole_jacobians_match_finite_differences(x in state::<4>(3.0), u in state::<1>(2.0)) {
        assert_jacobians_match(&CartPole::new(Default::default()).unwrap(), &x, &u);
    }

    #[test]
    fn rover_jacobians_match_finite_differences(x in state::<4>(3.0), u in state::<2>(1.0)) {
        assert_jacobians_match(&Rover::new(RoverParams::SIMULATION).unwrap(), &x, &u);
    }

    #[test]
    fn dynamics_are_translationally_symmetric(
        x6 in state::<6>(5.0), x4 in state::<4>(5.0), q in state::<2>(50.0),
    ) {
        let mr = PlanarMultirotor::new(Default::default()).unwrap();
        let y6 = mr.embedding().translate(&x6, &q);
        prop_assert_eq!(mr.drift(&x6), mr.drift(&y6));
        prop_assert_eq!(mr.input_matrix(&x6), mr.input_matrix(&y6));
        let rv = Rover::new(RoverParams::HARDWARE).unwrap();
        let y4 = rv.embedding().translate(&x4, &q);
        prop_assert_eq!(rv.drift(&x4), rv.drift(&y4));
        prop_assert_eq!(rv.input_matrix(&x4), rv.input_matrix(&y4));
        let cp = CartPole::new(Default::default()).unwrap();
        let y4 = cp.embedding().translate(&x4, &q);
        prop_assert_eq!(y4[1], x4[1]);
        prop_assert_eq!(cp.drift(&x4), cp.drift(&y4));
        prop_assert_eq!(cp.input_matrix(&x4), cp.input_matrix(&y4));
    }

    /// The symbolic solve of (24) against a numerical solve of the 2x2
    /// mass-matrix system, at random states and inputs.
    #[test]
    fn cartpole_matches_direct_solve_of_eq_24(x in state::<4>(4.0), u in -2.0f64..2.0) {
        let p = CartPoleParams::default();
        let cp = CartPole::new(p).unwrap();
        let (s, c) = x[1].sin_cos();
        let mass = Matrix2::new(-c, -p.l, p.m1 + p.m2, p.m2 * p.l * c);
        let rhs = Vector2::new(-p.g * s, u + p.m2 * p.l * x[3] * x[3] * s);
        let acc = mass.lu().solve(&rhs).unwrap();
        let xdot = cp.dynamics(&x, &SVector::<f64, 1>::new(u));
        prop_assert_eq!(xdot[0], x[2]);
        prop_assert_eq!(xdot[1], x[3]);
        prop_assert!(close(xdot[2], acc[0], 1e-12, 1e-12), "{} vs {}", xdot[2], acc[0]);
        prop_assert!(close(xdot[3], acc[1], 1e-12, 1e-12), "{} vs {}", xdot[3], acc[1]);
    }
}

#[test]
fn multirotor_hover_linearisation_matches_hand_derivation() {
    let m = PlanarMultirotor::new(MultirotorParams::default()).unwrap();
    assert_eq!(m.equilibrium_input(), Vector2::new(1.0, 1.0));
    let lin = linearize_at_equilibrium(&m).unwrap();
    // x = [px, vx, py, vy, theta, omega]
    let mut a = SMatrix::<f64, 6, 6>::zeros();
    a[(0, 1)] = 1.0;
    a[(1, 4)] = 2.0; // (f1 + f2) cos(0) at hover
    a[(2, 3)] = 1.0;
    a[(4, 5)] = 1.0;
    let mut b = SMatrix::<f64, 6, 2>::zeros();
    b[(3, 0)] = 1.0;
    b[(3, 1)] = 1.0;
    b[(5, 0)] = 1.0;
    b[(5, 1)] = -1.0;
    assert_eq!(lin.a, a);
    assert_eq!(lin.b, b);
}

#[test]
fn equilibria_are_equilibria() {
    let mr = PlanarMultirotor::new(Default::default()).unwrap();
    assert_eq!(
        mr.dynamics(&SVector::zeros(), &mr.equilibrium_input())
            .norm(),
        0.0
    );
    let cp = CartPole::new(Default::default()).unwrap();
    assert_eq!(
        cp.dynamics(&SVector::zeros(), &cp.equilibrium_input())
            .norm(),
        0.0
    );
    let rv = Rover::new(Default::default()).unwrap();
    assert_eq!(
        rv.dynamics(&SVector::zeros(), &rv.equilibrium_input())
            .norm(),
        0.0
    );
}

#[test]
fn only_the_rover_brakes_and_it_stops_within_the_hold() {
    let rv = Rover::new(RoverParams::HARDWARE).unwrap();
    let a_m = RoverParams::HARDWARE.a_m;
    let at = |v: f64, period: f64| {
        rv.braking_input(&SVector::from([0.3, -0.2, v, 1.0]), period)
            .unwrap()
    };
    // full braking against the motion, no turn, inside U
    assert_eq!(at(0.2, 0.02), Vector2::new(-a_m, 0.0));
    assert_eq!(at(-0.2, 0.02), Vector2::new(a_m, 0.0));
    assert_eq!(at(0.2, 0.0), Vector2::new(-a_m, 0.0));
    assert_eq!(at(0.0, 0.02), Vector2::zeros());
    // a speed the hold would take past rest stops at rest
    assert!((0.001 + at(0.001, 0.02)[0] * 0.02).abs() <= 1e-15);
    assert!(rv.input_set().contains(&at(5.0, 0.02), 0.0));
    assert!(
        rv.braking_input(&SVector::from([0.0, 0.0, f64::NAN, 0.0]), 0.02)
            .is_none()
    );
    let mr = PlanarMultirotor::new(Default::default()).unwrap();
    assert!(mr.braking_input(&SVector::zeros(), 0.01).is_none());
    let cp = CartPole::new(Default::default()).unwrap();
    assert!(cp.braking_input(&SVector::zeros(), 0.01).is_none());
}

#[test]
fn input_sets_follow_table_1() {
    let mr = PlanarMultirotor::new(Default::default()).unwrap();
    let (lo, hi) = mr.input_set().bounds().unwrap();
    assert_eq!((*lo, *hi), (Vector2::new(0.0, 0.0), Vector2::new(2.0, 2.0)));
    let rv = Rover::new(RoverParams::HARDWARE).unwrap();
    let (lo, hi) = rv.input_set().bounds().unwrap();
    assert_eq!(
        (*lo, *hi),
        (Vector2::new(-0.18, -1.4), Vector2::new(0.18, 1.4))
    );
    let cp = CartPole::new(Default::default()).unwrap();
    assert_eq!(cp.input_set().bounds().unwrap().1[0], 2.0);
}

#[test]
fn bad_parameters_are_typed_errors() {
    let e = CartPole::new(CartPoleParams {
        m1: -0.3,
        ..Default::default()
    })
    .unwrap_err();
    assert_eq!(
        e,
        DynamicsError::InvalidSetting(InvalidSetting::new("m1", -0.3, "> 0, finite"))
    );
    let e = CartPole::new(CartPoleParams {
        l: f64::NAN,
        ..Default::default()
    })
    .unwrap_err();
    assert!(matches!(
        e,
        DynamicsError::InvalidSetting(InvalidSetting { name: "l", .. })
    ));
    let e = Rover::new(RoverParams {
        a_m: 0.0,
        omega_m: 1.0,
    })
    .unwrap_err();
    assert_eq!(
        e,
        DynamicsError::InvalidSetting(InvalidSetting::new("a_m", 0.0, "> 0, finite"))
    );
    let e = PlanarMultirotor::new(MultirotorParams {
        gravity: 5.0,
        ..Default::default()
    })
    .unwrap_err();
    assert!(matches!(
        e,
        DynamicsError::EquilibriumOutsideInputSet { .. }
    ));
    let e = linearize(
        &Rover::new(Default::default()).unwrap(),
        &SVector::<f64, 4>::new(0.0, f64::INFINITY, 0.0, 0.0),
        &Vector2::zeros(),
    )
    .unwrap_err();
    assert!(matches!(
        e,
        DynamicsError::NonFinite(NonFinite {
            what: "state",
            index: 1,
            ..
        })
    ));
}
