//! CLF tests: the CARE against known solutions, gradients against finite
//! differences, positivity, the position bounds, the translation structure.

use lbcbf_dynamics::{CartPole, ControlAffine, MultirotorParams, PlanarMultirotor, close};
use lbcbf_lyapunov::{
    CareSettings, Clf, InvalidSetting, LyapunovError, NonFinite, QuadraticClf, RoverClf,
    RoverClfParams, solve_care,
};
use lbcbf_testkit::{cartpole_clf, multirotor_clf};
use nalgebra::{Matrix1, Matrix2, SMatrix, SVector, Vector2, Vector4};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

/// The reference case: the multirotor at hover with `Q = I6`, `R = I2`.
#[test]
fn care_matches_multirotor_oracle() {
    let m = PlanarMultirotor::new(Default::default()).unwrap();
    let (clf, care) = QuadraticClf::from_lqr(
        &m,
        &SMatrix::<f64, 6, 6>::identity(),
        &SMatrix::<f64, 2, 2>::identity(),
        &CareSettings::default(),
    )
    .unwrap();
    let s = clf.s();
    let oracle = [
        ((0, 0), 2.487082874919344),
        ((0, 1), 2.592790613358535),
        ((0, 4), 2.8867835560725),
        ((1, 1), 5.005093354699388),
        ((4, 4), 11.45238428150831),
        ((4, 5), 3.666759649805298),
        ((5, 5), 2.041264228316682),
        ((2, 2), 1.553773974030037),
        ((2, 3), 0.7071067811865475),
        ((3, 3), 1.09868411346781),
    ];
    let mut max_dev: f64 = 0.0;
    for ((i, j), v) in oracle {
        max_dev = max_dev
            .max((s[(i, j)] - v).abs())
            .max((s[(j, i)] - v).abs());
    }
    // zeros between the x-block {0, 1, 4, 5} and the y-block {2, 3}
    for i in [0, 1, 4, 5] {
        for j in [2, 3] {
            max_dev = max_dev.max(s[(i, j)].abs()).max(s[(j, i)].abs());
        }
    }
    println!(
        "CARE multirotor: max deviation from oracle {max_dev:e}, residual {:e}, sign iterations {}, Newton steps {}",
        care.residual, care.sign_iterations, care.newton_steps
    );
    assert!(max_dev <= 1e-10, "max deviation {max_dev}");
    assert!(care.residual < 1e-12, "residual {}", care.residual);
    assert!(care.closed_loop_eigenvalues.iter().all(|e| e.re < 0.0));
    assert_eq!(care.closed_loop_eigenvalues.len(), 6);
}

/// Scalar CARE `2 a s - s^2 b^2 / r + q = 0`: `s = r (a + sqrt(a^2 + b^2 q / r)) / b^2`.
#[test]
fn care_matches_scalar_closed_form() {
    for (a, b, q, r) in [
        (1.0, 1.0, 1.0, 1.0),
        (-2.0, 0.5, 3.0, 0.1),
        (10.0, 2.0, 1e-2, 5.0),
    ] {
        let sol = solve_care(
            &Matrix1::new(a),
            &Matrix1::new(b),
            &Matrix1::new(q),
            &Matrix1::new(r),
            &CareSettings::default(),
        )
        .unwrap();
        let expected = r * (a + (a * a + b * b * q / r).sqrt()) / (b * b);
        assert!(
            close(sol.s[(0, 0)], expected, 1e-12, 1e-12),
            "{} vs {expected}",
            sol.s[(0, 0)]
        );
        assert!(close(sol.k[(0, 0)], b * expected / r, 1e-12, 1e-12));
    }
}

/// Double integrator with `Q = diag(q1, q2)`, `R = r`: closed form
/// `S = [[sqrt(q1) sqrt(2 sqrt(q1 r) + q2 ) ... ]]` checked through the
/// Riccati identities `s12 = sqrt(q1 r)`, `s22 = sqrt(r (2 s12 + q2))`,
/// `s11 = s12 s22 / r`.
#[test]
fn care_matches_double_integrator_closed_form() {
    let (q1, q2, r) = (4.0, 0.5, 2.0);
    let sol = solve_care(
        &Matrix2::new(0.0, 1.0, 0.0, 0.0),
        &Vector2::new(0.0, 1.0),
        &Matrix2::new(q1, 0.0, 0.0, q2),
        &Matrix1::new(r),
        &CareSettings::default(),
    )
    .unwrap();
    let s12 = (q1 * r).sqrt();
    let s22 = (r * (2.0 * s12 + q2)).sqrt();
    let s11 = s12 * s22 / r;
    assert!(close(sol.s[(0, 0)], s11, 1e-12, 1e-12));
    assert!(close(sol.s[(0, 1)], s12, 1e-12, 1e-12));
    assert!(close(sol.s[(1, 1)], s22, 1e-12, 1e-12));
}

#[test]
fn care_rejects_bad_input() {
    let set = CareSettings::default();
    let a = Matrix2::new(1.0, 0.0, 0.0, -1.0);
    let b = Vector2::new(0.0, 1.0); // the unstable mode is uncontrollable
    let e = solve_care(&a, &b, &Matrix2::identity(), &Matrix1::new(1.0), &set).unwrap_err();
    assert!(matches!(e, LyapunovError::NotStabilizable { .. }), "{e:?}");

    let a = Matrix2::new(0.0, 1.0, 0.0, 0.0);
    let q_bad = Matrix2::new(1.0, 0.0, 0.0, -1.0);
    let e = solve_care(&a, &b, &q_bad, &Matrix1::new(1.0), &set).unwrap_err();
    assert!(
        matches!(e, LyapunovError::NotPositiveDefinite { what: "Q", .. }),
        "{e:?}"
    );

    let q_asym = Matrix2::new(1.0, 0.5, 0.0, 1.0);
    let e = solve_care(&a, &b, &q_asym, &Matrix1::new(1.0), &set).unwrap_err();
    assert!(
        matches!(e, LyapunovError::NotSymmetric { what: "Q", .. }),
        "{e:?}"
    );

    let e = solve_care(&a, &b, &Matrix2::identity(), &Matrix1::new(0.0), &set).unwrap_err();
    assert!(
        matches!(e, LyapunovError::NotPositiveDefinite { what: "R", .. }),
        "{e:?}"
    );

    let a_nan = Matrix2::new(0.0, f64::NAN, 0.0, 0.0);
    let e = solve_care(&a_nan, &b, &Matrix2::identity(), &Matrix1::new(1.0), &set).unwrap_err();
    assert!(
        matches!(
            e,
            LyapunovError::NonFinite(NonFinite {
                what: "A",
                index: 2,
                ..
            })
        ),
        "{e:?}"
    );
}

/// Found by the `constructors` fuzz target: a finite but extreme weight
/// (`Q[0][0] = f64::MAX`) with an extreme model (`torque_gain = 1e12`) made
/// the closed loop's eigenvalue iteration run for ever. It returns now, with
/// a solution that passes every check or a typed error.
#[test]
fn care_returns_on_extreme_but_finite_weights() {
    let model = PlanarMultirotor::new(MultirotorParams {
        gravity: 6.225,
        torque_gain: 1e12,
        thrust_max: 26.975,
    })
    .unwrap();
    let mut q = SMatrix::<f64, 6, 6>::from_diagonal(&SVector::from([
        7.0, 7.03, 7.723, 7.7032, 7.0399, 7.0597,
    ]));
    let r = Matrix2::new(7.1488, 0.0, 0.0, 7.7032);
    for big in [f64::MAX, 1e300, 1e200] {
        q[(0, 0)] = big;
        match QuadraticClf::from_lqr(&model, &q, &r, &CareSettings::default()) {
            Ok((clf, care)) => {
                assert!(care.residual.is_finite() && clf.s().iter().all(|v| v.is_finite()));
                assert!(care.closed_loop_eigenvalues.iter().all(|e| e.re < 0.0));
            }
            Err(e) => assert!(
                matches!(
                    e,
                    LyapunovError::CareDidNotConverge { .. }
                        | LyapunovError::NotStabilizable { .. }
                        | LyapunovError::NotPositiveDefinite { .. }
                ),
                "{e:?}"
            ),
        }
    }
}

#[test]
fn rover_clf_rejects_bad_parameters() {
    let e = RoverClf::new(RoverClfParams {
        mu_theta: -1.0,
        ..Default::default()
    })
    .unwrap_err();
    assert_eq!(
        e,
        LyapunovError::InvalidSetting(InvalidSetting::new("mu_theta", -1.0, "> 0, finite"))
    );
}

#[test]
fn clfs_vanish_only_at_the_origin() {
    let mr = multirotor_clf(10.0, 10.0);
    assert_eq!(mr.value(&SVector::<f64, 6>::zeros()), 0.0);
    let rv = RoverClf::new(Default::default()).unwrap();
    assert_eq!(rv.value(&Vector4::<f64>::zeros()), 0.0);
}

fn fd_gradient<C: Clf<N>, const N: usize>(clf: &C, x: &SVector<f64, N>) -> SVector<f64, N> {
    let h = 1e-6;
    SVector::from_fn(|i, _| {
        let mut xp = *x;
        let mut xm = *x;
        xp[i] += h;
        xm[i] -= h;
        (clf.value(&xp) - clf.value(&xm)) / (2.0 * h)
    })
}

use lbcbf_testkit::state;

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 128,
        rng_seed: RngSeed::Fixed(0x0001_bcbf_0002),
        ..ProptestConfig::default()
    })]

    #[test]
    fn quadratic_gradient_matches_finite_differences(x in state::<6>(3.0)) {
        let clf = multirotor_clf(1.0, 1.0);
        let (g, fd) = (clf.gradient(&x), fd_gradient(&clf, &x));
        for i in 0..6 {
            prop_assert!(close(g[i], fd[i], 1e-6, 1e-7), "{} vs {}", g[i], fd[i]);
        }
    }

    #[test]
    fn value_and_gradient_equal_the_separate_calls(x6 in state::<6>(3.0), x4 in state::<4>(3.0)) {
        let clf = multirotor_clf(10.0, 10.0);
        let (v, g) = clf.value_and_gradient(&x6);
        prop_assert!(close(v, clf.value(&x6), 1e-13, 1e-14), "{v} vs {}", clf.value(&x6));
        prop_assert_eq!(g, clf.gradient(&x6));
        let rover = RoverClf::new(RoverClfParams::default()).unwrap();
        prop_assert_eq!(rover.value_and_gradient(&x4), (rover.value(&x4), rover.gradient(&x4)));
        let (z, v) = rover.lifted_point_and_value(&x4);
        prop_assert!((z - rover.lifted_point(&x4)).amax() <= 1e-14 * (1.0 + z.amax()));
        prop_assert!(close(v, rover.value(&x4), 1e-13, 1e-14), "{v} vs {}", rover.value(&x4));
    }

    #[test]
    fn rover_gradient_matches_finite_differences(x in state::<4>(3.0), a_m in 0.1f64..2.0) {
        let clf = RoverClf::new(RoverClfParams { a_m, ..Default::default() }).unwrap();
        let (g, fd) = (clf.gradient(&x), fd_gradient(&clf, &x));
        for i in 0..4 {
            prop_assert!(close(g[i], fd[i], 1e-5, 1e-6), "{i}: {} vs {}", g[i], fd[i]);
        }
    }

    /// With a target heading `psi` the gradient still matches finite
    /// differences, and `V` is the paper's CLF in the frame rotated by
    /// `psi`: `V_psi(x) = V_0(R(-psi) p, v, theta - psi)`.
    #[test]
    fn rover_heading_target_is_the_rotated_clf(
        x in state::<4>(3.0), a_m in 0.1f64..2.0, psi in -4.0f64..4.0, mu_theta in 1e-3f64..0.5,
    ) {
        let params = RoverClfParams { a_m, mu_theta, ..Default::default() };
        let clf = RoverClf::new(RoverClfParams { heading: psi, ..params }).unwrap();
        let (g, fd) = (clf.gradient(&x), fd_gradient(&clf, &x));
        for i in 0..4 {
            prop_assert!(close(g[i], fd[i], 1e-5, 1e-6), "{i}: {} vs {}", g[i], fd[i]);
        }
        let paper = RoverClf::new(params).unwrap();
        let (s, c) = psi.sin_cos();
        let rotated = Vector4::new(c * x[0] + s * x[1], -s * x[0] + c * x[1], x[2], x[3] - psi);
        prop_assert!(close(clf.value(&x), paper.value(&rotated), 1e-12, 1e-12));
        let (z, v) = clf.lifted_point_and_value(&x);
        prop_assert!(close(v, clf.value(&x), 1e-12, 1e-12));
        prop_assert!((z - clf.lifted_point(&x)).norm() < 1e-12);
    }

    #[test]
    fn clfs_are_positive_away_from_the_origin(x6 in state::<6>(5.0), x4 in state::<4>(3.0)) {
        prop_assume!(x6.norm() > 1e-3 && x4.norm() > 1e-3);
        prop_assert!(multirotor_clf(10.0, 10.0).value(&x6) > 0.0);
        prop_assert!(cartpole_clf().value(&x4) > 0.0);
        prop_assert!(RoverClf::new(Default::default()).unwrap().value(&x4) > 0.0);
    }

    /// `1/2 dp^T S~ dp <= V(x)` whenever `position(x) = dp`, with equality at
    /// the minimiser `x_r = -S_rr^{-1} S_rp dp`.
    #[test]
    fn schur_bound_is_a_tight_lower_bound(x in state::<6>(5.0), xc in state::<4>(3.0)) {
        let clf = multirotor_clf(10.0, 10.0);
        let dp = clf.embedding().position_f64(&x);
        let bound = clf.position_bound().eval(&dp);
        prop_assert!(bound <= clf.value(&x) * (1.0 + 1e-12) + 1e-12);
        let st = clf.s_tilde();
        prop_assert!(close(bound, 0.5 * dp.dot(&(st * dp)), 1e-12, 1e-10));
        // minimiser over the rest {1, 3, 4, 5}
        let s = clf.s();
        let rest = [1usize, 3, 4, 5];
        let srr = SMatrix::<f64, 4, 4>::from_fn(|i, j| s[(rest[i], rest[j])]);
        let srp = SMatrix::<f64, 4, 2>::from_fn(|i, j| s[(rest[i], [0usize, 2][j])]);
        let xr = -srr.try_inverse().unwrap() * srp * dp;
        let mut xs = SVector::<f64, 6>::zeros();
        xs[0] = dp[0];
        xs[2] = dp[1];
        for (k, &i) in rest.iter().enumerate() { xs[i] = xr[k]; }
        prop_assert!(close(clf.value(&xs), bound, 1e-10, 1e-9));

        // cart-pole: n_q = 1
        let cp = cartpole_clf();
        let dp = cp.embedding().position_f64(&xc);
        prop_assert!(cp.position_bound().eval(&dp) <= cp.value(&xc) * (1.0 + 1e-12) + 1e-12);
    }

    /// `Vbar(|p|) <= V(x)` (the corrected (27)), and the gap is exactly
    /// `mu_theta (1 - cos theta*)` at the optimal speed and heading.
    #[test]
    fn rover_vbar_is_a_tight_lower_bound(
        x in state::<4>(4.0), a_m in 0.1f64..2.0, mu_v in 0.1f64..3.0, angle in -3.1f64..3.1,
        radius in 0.0f64..6.0,
    ) {
        let clf = RoverClf::new(RoverClfParams { a_m, mu_v, mu_theta: 1e-3, heading: 0.0 }).unwrap();
        let p = Vector2::new(x[0], x[1]);
        prop_assert!(clf.v_bar(&p) <= clf.value(&x) + 1e-12);
        // tightness: position at distance `radius` in direction `angle`; drive
        // the braking point back by sigma* = max(0, |p| - mu_v a_m), heading
        // along p with v < 0.
        let p = radius * Vector2::new(angle.cos(), angle.sin());
        let sigma = (radius - mu_v * a_m).max(0.0);
        let v = -(2.0 * a_m * sigma).sqrt();
        let xs = Vector4::new(p[0], p[1], v, angle);
        let gap = clf.value(&xs) - clf.v_bar(&p);
        prop_assert!(close(gap, 1e-3 * (1.0 - angle.cos()), 1e-10, 1e-8), "gap {gap}");
    }

    /// `V(x - E q) = V(x) - q . z(x) + 1/2 q^T P q`, the structure behind the
    /// fast argmax.
    #[test]
    fn translation_structure_holds(x6 in state::<6>(3.0), x4 in state::<4>(3.0), q in state::<2>(10.0)) {
        let mr = multirotor_clf(10.0, 10.0);
        let lhs = mr.value_at(&x6, &q);
        let rhs = mr.value(&x6) - q.dot(&mr.lifted_point(&x6)) + 0.5 * q.dot(&(mr.translation_form() * q));
        prop_assert!(close(lhs, rhs, 1e-9, 1e-11), "{lhs} vs {rhs}");
        let rv = RoverClf::new(RoverClfParams { a_m: 0.18, ..Default::default() }).unwrap();
        let lhs = rv.value_at(&x4, &q);
        let rhs = rv.value(&x4) - q.dot(&rv.lifted_point(&x4)) + 0.5 * q.dot(&(rv.translation_form() * q));
        prop_assert!(close(lhs, rhs, 1e-9, 1e-11), "{lhs} vs {rhs}");
        let cp = cartpole_clf();
        let q1 = Vector2::new(q[0], 0.0);
        let lhs = cp.value_at(&x4, &q1);
        let rhs = cp.value(&x4) - q1.dot(&cp.lifted_point(&x4)) + 0.5 * q1.dot(&(cp.translation_form() * q1));
        prop_assert!(close(lhs, rhs, 1e-9, 1e-11), "{lhs} vs {rhs}");
    }
}

#[test]
fn cartpole_lqr_is_stabilising() {
    let m = CartPole::new(Default::default()).unwrap();
    let (_, care) = QuadraticClf::from_lqr(
        &m,
        &SMatrix::<f64, 4, 4>::identity(),
        &SMatrix::<f64, 1, 1>::identity(),
        &CareSettings::default(),
    )
    .unwrap();
    assert!(care.residual < 1e-12, "{}", care.residual);
    assert!(care.closed_loop_eigenvalues.iter().all(|e| e.re < 0.0));
    let _ = m.name();
}

/// A CARE of 12 states (six decoupled double integrators, `Q = I`,
/// `R = I`) against its closed form: each block is
/// `S = [[sqrt(3), 1], [1, sqrt(3)]]`, `K = [1, sqrt(3)]`. This is the size
/// where one would reach for another dense linear-algebra crate; nalgebra
/// solves it offline.
#[test]
fn care_of_twelve_states_matches_the_closed_form() {
    use nalgebra::SMatrix;
    let mut a = SMatrix::<f64, 12, 12>::zeros();
    let mut b = SMatrix::<f64, 12, 6>::zeros();
    for k in 0..6 {
        a[(2 * k, 2 * k + 1)] = 1.0;
        b[(2 * k + 1, k)] = 1.0;
    }
    let t0 = std::time::Instant::now();
    let sol = solve_care(
        &a,
        &b,
        &SMatrix::<f64, 12, 12>::identity(),
        &SMatrix::<f64, 6, 6>::identity(),
        &CareSettings::default(),
    )
    .unwrap();
    println!(
        "12-state CARE: {:?} (residual {:.1e})",
        t0.elapsed(),
        sol.residual
    );
    let r3 = 3f64.sqrt();
    for i in 0..12 {
        for j in 0..12 {
            let (bi, bj) = (i / 2, j / 2);
            let expected = if bi != bj {
                0.0
            } else if i == j {
                r3
            } else {
                1.0
            };
            assert!(
                (sol.s[(i, j)] - expected).abs() < 1e-9,
                "S[{i},{j}] = {} vs {expected}",
                sol.s[(i, j)]
            );
        }
    }
    for k in 0..6 {
        assert!((sol.k[(k, 2 * k)] - 1.0).abs() < 1e-9);
        assert!((sol.k[(k, 2 * k + 1)] - r3).abs() < 1e-9);
    }
}
