//! The exact small-QP solver against clarabel on random and degenerate
//! instances (m = 1, 2, 3; boxes and general polygons; infeasible rows).

use lbcbf_dynamics::InputPolytope;
use lbcbf_filter::{ExactQp, ExactQpSettings, solve_cbf_clarabel};
use nalgebra::{SVector, Vector1, Vector2, Vector3};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

fn check<const M: usize>(
    u_set: &InputPolytope<M>,
    u_ref: &SVector<f64, M>,
    c: &SVector<f64, M>,
    d: f64,
) -> Result<(), TestCaseError> {
    let qp = ExactQp::new(u_set, ExactQpSettings::default()).unwrap();
    let ours = qp.solve_cbf(u_ref, c, d);
    let oracle = solve_cbf_clarabel(u_set, u_ref, c, d);
    prop_assert!(ours.u.iter().all(|v| v.is_finite()));
    prop_assert!(u_set.contains(&ours.u, 1e-12), "outside U: {:?}", ours.u);
    if ours.feasible != oracle.feasible {
        // borderline (d close to max_U c . u) or a clarabel status failure:
        // check our verdict on its own certificate
        let cmax = qp.maximize(c);
        if ours.feasible {
            prop_assert!(
                c.dot(&ours.u) >= d - 1e-9 * (1.0 + d.abs()),
                "claimed feasible: {ours:?}"
            );
        } else {
            prop_assert!(
                cmax < d + 1e-9 * (1.0 + d.abs()),
                "feasible U-point missed: max {cmax} d {d}"
            );
        }
        return Ok(());
    }
    if ours.feasible {
        prop_assert!(
            c.dot(&ours.u) >= d - 1e-9 * (1.0 + d.abs()),
            "CBF row violated"
        );
        prop_assert!(
            (ours.u - oracle.u).norm() <= 1e-6,
            "ours {:?} clarabel {:?}",
            ours.u,
            oracle.u
        );
    } else {
        // both maximise c . u over U; the tie-break (closest to u_ref) agrees
        // the near-maximiser face: within 1e-9 of the range of c . u over U
        let cmax = qp.maximize(c);
        let cmin = -qp.maximize(&-c);
        prop_assert!(cmax - c.dot(&ours.u) <= 1e-9 * (cmax - cmin) + 1e-12 * (1.0 + cmax.abs()));
        // the near-maximiser face is ill-conditioned when c is nearly
        // parallel to a face of U (clarabel solves to ~1e-8): then require
        // ours to be no farther from u_ref than the oracle's, up to 1e-4
        let (d_ours, d_oracle) = ((ours.u - u_ref).norm(), (oracle.u - u_ref).norm());
        prop_assert!(
            (ours.u - oracle.u).norm() <= 1e-5 || d_ours <= d_oracle + 1e-4,
            "fallback ours {:?} clarabel {:?}",
            ours.u,
            oracle.u
        );
    }
    Ok(())
}

fn boxed<const M: usize>(lo: f64, hi: f64) -> InputPolytope<M> {
    InputPolytope::new_box(SVector::repeat(lo), SVector::repeat(hi)).unwrap()
}

fn vec_of<const M: usize>(scale: f64) -> impl Strategy<Value = SVector<f64, M>> {
    proptest::collection::vec(-scale..scale, M).prop_map(|v| SVector::from_column_slice(&v))
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 200,
        rng_seed: RngSeed::Fixed(0x0004_0001),
        ..ProptestConfig::default()
    })]

    #[test]
    fn exact_equals_clarabel_m1(u_ref in vec_of::<1>(4.0), c in vec_of::<1>(3.0), d in -5.0f64..5.0) {
        check(&boxed::<1>(-2.0, 2.0), &u_ref, &c, d)?;
    }

    #[test]
    fn exact_equals_clarabel_m2(u_ref in vec_of::<2>(4.0), c in vec_of::<2>(3.0), d in -5.0f64..5.0) {
        check(&boxed::<2>(0.0, 2.0), &u_ref, &c, d)?;
    }

    #[test]
    fn exact_equals_clarabel_m3(u_ref in vec_of::<3>(4.0), c in vec_of::<3>(3.0), d in -5.0f64..5.0) {
        check(&boxed::<3>(-1.0, 1.5), &u_ref, &c, d)?;
    }

    /// A general polygon U (random halfspaces around the origin).
    /// The box path (breakpoint search on the multiplier) equals the
    /// active-set enumeration on the same box given as general half-spaces.
    #[test]
    fn box_path_equals_active_set_enumeration(u_ref in vec_of::<3>(4.0), c in vec_of::<3>(3.0), d in -5.0f64..5.0, lo in -2.0f64..0.0, w in 0.1f64..3.0) {
        let boxed = InputPolytope::new_box(SVector::<f64, 3>::repeat(lo), SVector::repeat(lo + w)).unwrap();
        let general = InputPolytope::new(boxed.normals().to_vec(), boxed.offsets().to_vec()).unwrap();
        prop_assert!(general.bounds().is_none());
        let a = ExactQp::new(&boxed, ExactQpSettings::default()).unwrap().solve_cbf(&u_ref, &c, d);
        let b = ExactQp::new(&general, ExactQpSettings::default()).unwrap().solve_cbf(&u_ref, &c, d);
        prop_assert_eq!(a.feasible, b.feasible);
        prop_assert!((a.u - b.u).amax() <= 1e-9 * (1.0 + u_ref.amax()), "box {:?} general {:?}", a.u, b.u);
    }

    #[test]
    fn exact_equals_clarabel_polygon(
        angles in proptest::collection::vec(0.0f64..std::f64::consts::TAU, 3..8),
        radii in proptest::collection::vec(0.5f64..2.0, 8),
        u_ref in vec_of::<2>(4.0), c in vec_of::<2>(3.0), d in -5.0f64..5.0,
    ) {
        let mut angles = angles;
        angles.sort_by(f64::total_cmp);
        // keep the polygon bounded: add the four axis half-planes at radius 3
        let mut normals: Vec<Vector2<f64>> = angles.iter().map(|a| Vector2::new(a.cos(), a.sin())).collect();
        let mut offsets: Vec<f64> = radii[..normals.len()].to_vec();
        for (n, o) in [(Vector2::new(1.0, 0.0), 3.0), (Vector2::new(-1.0, 0.0), 3.0), (Vector2::new(0.0, 1.0), 3.0), (Vector2::new(0.0, -1.0), 3.0)] {
            normals.push(n);
            offsets.push(o);
        }
        let u_set = InputPolytope::new(normals, offsets).unwrap();
        check(&u_set, &u_ref, &c, d)?;
    }

    /// Degenerate: the CBF row parallel to a face of the box, `u_ref` on a
    /// corner, the row through a vertex.
    #[test]
    fn exact_equals_clarabel_degenerate(k in 0usize..2, sign in prop_oneof![Just(1.0), Just(-1.0)], level in -0.5f64..2.5, corner in 0usize..4, u_ref_off in vec_of::<2>(3.0)) {
        let u_set = boxed::<2>(0.0, 2.0);
        let mut c = Vector2::zeros();
        c[k] = sign;
        let corners = [Vector2::new(0.0, 0.0), Vector2::new(2.0, 0.0), Vector2::new(2.0, 2.0), Vector2::new(0.0, 2.0)];
        // parallel to a face, u_ref off the box
        check(&u_set, &u_ref_off, &c, sign * level)?;
        // u_ref exactly on a corner
        check(&u_set, &corners[corner], &c, sign * level)?;
        // the row through a vertex, diagonal normal
        let cd = Vector2::new(1.0, 1.0);
        check(&u_set, &u_ref_off, &cd, cd.dot(&corners[corner]))?;
    }
}

#[test]
fn zero_row_and_unit_cases() {
    let u_set = boxed::<2>(0.0, 2.0);
    let qp = ExactQp::new(&u_set, ExactQpSettings::default()).unwrap();
    // zero row, satisfied: plain projection onto U
    let s = qp.solve_cbf(&Vector2::new(3.0, -1.0), &Vector2::zeros(), -1.0);
    assert!(s.feasible);
    assert_eq!(s.u, Vector2::new(2.0, 0.0));
    // zero row, violated: infeasible, still inside U
    let s = qp.solve_cbf(&Vector2::new(1.0, 1.0), &Vector2::zeros(), 1.0);
    assert!(!s.feasible);
    assert_eq!(s.u, Vector2::new(1.0, 1.0));
    // feasible reference is returned untouched (bitwise)
    let u_ref = Vector2::new(0.3, 1.7);
    assert_eq!(qp.solve_cbf(&u_ref, &Vector2::new(1.0, 0.0), 0.1).u, u_ref);
    // a closed form: project (1, 1) onto u1 + u2 >= 3 -> (1.5, 1.5)
    let s = qp.solve_cbf(&Vector2::new(1.0, 1.0), &Vector2::new(1.0, 1.0), 3.0);
    assert!((s.u - Vector2::new(1.5, 1.5)).norm() < 1e-14);
    // infeasible: u1 + u2 >= 5 over [0, 2]^2 -> the maximiser (2, 2)
    let s = qp.solve_cbf(&Vector2::new(0.0, 0.0), &Vector2::new(1.0, 1.0), 5.0);
    assert!(!s.feasible);
    assert!((s.u - Vector2::new(2.0, 2.0)).norm() < 1e-8, "{:?}", s.u);
    // a vanishing row: every input is (nearly) a maximiser, so u stays near u_ref
    let s = qp.solve_cbf(&Vector2::new(0.5, 1.5), &Vector2::new(1e-13, 0.0), 1.0);
    assert!(!s.feasible);
    assert!((s.u - Vector2::new(0.5, 1.5)).norm() < 1e-6, "{:?}", s.u);
    assert_eq!(qp.vertices().len(), 4);
    let q1 = ExactQp::new(&boxed::<1>(-2.0, 2.0), ExactQpSettings::default()).unwrap();
    assert_eq!(
        q1.solve_cbf(&Vector1::new(5.0), &Vector1::new(-1.0), 1.0).u,
        Vector1::new(-1.0)
    );
    let q3 = ExactQp::new(&boxed::<3>(-1.0, 1.0), ExactQpSettings::default()).unwrap();
    assert_eq!(q3.vertices().len(), 8);
    let s = q3.solve_cbf(&Vector3::zeros(), &Vector3::new(0.0, 0.0, 1.0), 0.5);
    assert!((s.u - Vector3::new(0.0, 0.0, 0.5)).norm() < 1e-15);
}
