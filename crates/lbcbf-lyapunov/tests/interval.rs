//! Interval enclosures by containment: for random boxes and random points
//! inside them, the point value lies in the interval value (elementary
//! functions, the models' f and g, the CLFs' V and dV/dx).

use lbcbf_dynamics::{CartPole, ControlAffine, PlanarMultirotor, Real, Rover, RoverParams};
use lbcbf_lyapunov::{CareSettings, Clf, Dual, Interval, QuadraticClf, RoverClf};
use nalgebra::{SMatrix, SVector};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

/// A box (per coordinate: centre, half-width) and a point in it (fractions).
fn boxed<const N: usize>(
    scale: f64,
) -> impl Strategy<Value = (SVector<Interval, N>, SVector<f64, N>)> {
    (
        proptest::collection::vec((-scale..scale, 0.0f64..1.0, 0.0f64..1.0), N),
        any::<bool>(),
    )
        .prop_map(move |(v, degenerate)| {
            let b = SVector::<Interval, N>::from_fn(|i, _| {
                let (c, w, _) = v[i];
                let w = if degenerate { 0.0 } else { w * scale * 0.5 };
                Interval::new(c - w, c + w)
            });
            let p = SVector::<f64, N>::from_fn(|i, _| {
                let (_, _, f) = v[i];
                b[i].lo() + f * (b[i].hi() - b[i].lo())
            });
            (b, p)
        })
}

fn assert_in(i: Interval, v: f64, what: &str) -> Result<(), TestCaseError> {
    prop_assert!(i.contains(v), "{what}: {v} not in [{}, {}]", i.lo(), i.hi());
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 256,
        rng_seed: RngSeed::Fixed(0x0006_0001),
        ..ProptestConfig::default()
    })]

    #[test]
    fn elementary_functions_enclose_point_values((b, p) in boxed::<2>(20.0)) {
        let (x, y) = (b[0], b[1]);
        let (px, py) = (p[0], p[1]);
        assert_in(x + y, px + py, "add")?;
        assert_in(x - y, px - py, "sub")?;
        assert_in(x * y, px * py, "mul")?;
        if !y.contains(0.0) {
            assert_in(x / y, px / py, "div")?;
        }
        assert_in(-x, -px, "neg")?;
        assert_in(Real::sin(x), px.sin(), "sin")?;
        assert_in(Real::cos(x), px.cos(), "cos")?;
        assert_in(Real::abs(x), px.abs(), "abs")?;
        assert_in(x.sqr(), px * px, "sqr")?;
        assert_in(Real::sqrt(Real::abs(x)), px.abs().sqrt(), "sqrt")?;
        assert_in(Real::sin(x) * Real::cos(y) + x.sqr() / (Real::abs(y) + Interval::point(1.0)), px.sin() * py.cos() + px * px / (py.abs() + 1.0), "composite")?;
    }

    #[test]
    fn models_enclose_point_values((b6, p6) in boxed::<6>(4.0), (b4, p4) in boxed::<4>(4.0), (bu, pu) in boxed::<2>(2.0)) {
        let mr = PlanarMultirotor::new(Default::default()).unwrap();
        let (fi, fp) = (mr.dynamics(&b6, &bu), mr.dynamics(&p6, &pu));
        for i in 0..6 { assert_in(fi[i], fp[i], "multirotor xdot")?; }
        let cp = CartPole::new(Default::default()).unwrap();
        let (fi, fp) = (cp.drift(&b4), cp.drift(&p4));
        let (gi, gp) = (cp.input_matrix(&b4), cp.input_matrix(&p4));
        for i in 0..4 { assert_in(fi[i], fp[i], "cartpole f")?; assert_in(gi[i], gp[i], "cartpole g")?; }
        let rv = Rover::new(RoverParams::SIMULATION).unwrap();
        let (fi, fp) = (rv.dynamics(&b4, &bu), rv.dynamics(&p4, &pu));
        for i in 0..4 { assert_in(fi[i], fp[i], "rover xdot")?; }
    }

    #[test]
    fn clfs_enclose_point_values((b6, p6) in boxed::<6>(3.0), (b4, p4) in boxed::<4>(3.0)) {
        let m = PlanarMultirotor::new(Default::default()).unwrap();
        let (clf, _) = QuadraticClf::from_lqr(&m, &SMatrix::identity(), &SMatrix::identity(), &CareSettings::default()).unwrap();
        assert_in(clf.value(&b6), clf.value(&p6), "quadratic V")?;
        let (gi, gp) = (clf.gradient(&b6), clf.gradient(&p6));
        for i in 0..6 { assert_in(gi[i], gp[i], "quadratic dV")?; }
        let rv = RoverClf::new(Default::default()).unwrap();
        assert_in(rv.value(&b4), rv.value(&p4), "rover V")?;
        let (gi, gp) = (rv.gradient(&b4), rv.gradient(&p4));
        for i in 0..4 { assert_in(gi[i], gp[i], "rover dV")?; }
    }

    /// Interval duals enclose the second derivatives of the rover's V
    /// (through `v |v|`, whose derivative `2 |v|` and second derivative
    /// `2 sgn v` need the Clarke set `[-1, 1]` of `|.|` at 0), and a scaled
    /// dual equals the product by the constant.
    #[test]
    fn interval_duals_enclose_the_rover_hessian((b4, p4) in boxed::<4>(1.0), k in -3.0f64..3.0) {
        let rv = RoverClf::new(Default::default()).unwrap();
        let xd = SVector::<Dual<Interval, 4>, 4>::from_fn(|i, _| Dual::variable(b4[i], i));
        let gd = rv.gradient(&xd);
        let xp = SVector::<Dual<f64, 4>, 4>::from_fn(|i, _| Dual::variable(p4[i], i));
        let gp = rv.gradient(&xp);
        for i in 0..4 {
            assert_in(gd[i].v, gp[i].v, "dV")?;
            for j in 0..4 {
                assert_in(gd[i].d[j], gp[i].d[j], "d2V")?;
            }
            let s = gd[i].scale(k);
            assert_in(s.v, gp[i].v * k, "scaled dV")?;
        }
    }
}

#[test]
fn trig_extrema_and_degenerate_cases() {
    let s = Real::sin(Interval::new(1.0, 2.0));
    assert_eq!(s.hi(), 1.0);
    let c = Real::cos(Interval::new(3.0, 3.3));
    assert_eq!(c.lo(), -1.0);
    let c = Real::cos(Interval::new(-0.1, 0.1));
    assert_eq!(c.hi(), 1.0);
    assert_eq!(Real::sin(Interval::new(0.0, 7.0)), Interval::new(-1.0, 1.0));
    let d = Interval::point(1.0) / Interval::new(-1.0, 1.0);
    assert!(d.lo().is_infinite() && d.hi().is_infinite());
    assert_eq!(
        Interval::point(0.0) * Interval::new(-1e300, 1e300),
        Interval::point(0.0)
    );
}

/// Exact results are not widened where that is free to tell, so exact zeros
/// never become subnormals (each subnormal operand costs a microcode assist:
/// the cart-pole certificate ran 8.9 s with them, 0.8 s without), and the
/// results that do underflow are still enclosed.
#[test]
fn exact_zeros_stay_exact_and_underflow_is_enclosed() {
    let zero = Interval::point(0.0);
    let x = Interval::new(0.3, 0.7);
    assert_eq!(zero + zero, zero);
    let d = x - x;
    assert!(d.lo() < -0.39 && d.hi() > 0.39 && d.contains(0.0));
    let p = Interval::new(0.0, 1.0) * Interval::new(2.0, 3.0);
    assert_eq!(p.lo(), 0.0);
    let n = Interval::new(-2.0, 0.0) * Interval::new(1.0, 3.0);
    assert_eq!(n.hi(), 0.0);
    assert_eq!(zero.sqr(), zero);
    assert_eq!(Real::sqrt(zero), zero);
    assert_eq!(Interval::new(0.0, 1.0).scale(3.0).lo(), 0.0);
    let a = Interval::point(0.25);
    assert_eq!((a - a), zero);
    // subnormal sums are exact
    let t = Interval::point(1e-310);
    assert_eq!((t + t).lo(), 2e-310);
    assert_eq!((t + t).hi(), 2e-310);
    // a product that underflows to 0 (exact 1e-400 > 0) is still enclosed
    let u = Interval::point(1e-200) * Interval::point(1e-200);
    assert!(u.lo() <= 0.0 && u.hi() > 0.0, "[{}, {}]", u.lo(), u.hi());
    // the models on boxes through zero (with point coordinates) give no
    // subnormal bounds
    let cp = CartPole::new(Default::default()).unwrap();
    let b = SVector::<Interval, 4>::new(
        Interval::new(-0.1, 0.1),
        Interval::point(0.0),
        Interval::new(0.0, 0.2),
        Interval::point(0.0),
    );
    let (f, g) = (cp.drift(&b), cp.input_matrix(&b));
    for v in f.iter().chain(g.iter()) {
        for e in [v.lo(), v.hi()] {
            assert!(
                e == 0.0 || e.is_normal() || e.is_infinite(),
                "{e:e} in {v:?}"
            );
        }
    }
}
