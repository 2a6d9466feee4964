//! The core `{V <= rho}` around the equilibrium, where interval bounds of
//! `min_u Vdot` cannot go below `0`: a local argument with the LQR input
//! and the closed-loop Hessian.

use lbcbf_dynamics::{ControlAffine, Real};
use nalgebra::{DMatrix, SMatrix, SVector};

use super::bounds::{apply, ball_distance2, intersect};
use crate::care::CareSolution;
use crate::decompose::max_eigenvalue;
use crate::dual::Dual;
use crate::interval::Interval;
use crate::quadratic::QuadraticClf;

/// Boxes the core test may examine for one level `rho`.
const CORE_BOXES: usize = 4096;

/// The core level: the largest `rho <= b` (found by halving, then bisection
/// in `log rho`) where the LQR input `u_eq - K x` stays in `U` on
/// `{V <= rho}` and the closed-loop Hessian is negative definite on it.
pub fn core_level<S, const N: usize, const M: usize>(
    model: &S,
    clf: &QuadraticClf<N>,
    care: &CareSolution<N, M>,
    b: f64,
) -> Option<f64>
where
    S: ControlAffine<N, M>,
{
    let s_inv = clf.s().try_inverse()?;
    let u_eq = model.equilibrium_input();
    let (lo, hi) = model.input_set().bounds()?;
    let k = care.k;
    // LQR input in U: sqrt(2 rho K_j S^-1 K_j^T) <= margin_j
    let mut rho = b;
    for j in 0..M {
        let kj = k.row(j);
        let q = (kj * s_inv * kj.transpose())[(0, 0)];
        let margin = (u_eq[j] - lo[j]).min(hi[j] - u_eq[j]);
        if q > 0.0 {
            rho = rho.min(margin * margin / (2.0 * q));
        }
    }
    let l = clf.s().cholesky()?.l();
    let tinv = l.transpose().try_inverse()?;
    let ok = |rho: f64| hessian_negative_on_level(model, &l, &tinv, &k, &u_eq, rho);
    if ok(rho) {
        return Some(rho);
    }
    let mut bad = rho;
    let mut good = rho;
    loop {
        good *= 0.25;
        if good < 1e-14 {
            return None;
        }
        if ok(good) {
            break;
        }
        bad = good;
    }
    for _ in 0..10 {
        let mid = (good * bad).sqrt();
        if ok(mid) {
            good = mid;
        } else {
            bad = mid;
        }
    }
    Some(good)
}

/// Whether the Hessian of the closed loop `Phi = dV . (f + g (u_eq - K x))`
/// is negative definite at every point of `{V <= rho}`, in the coordinates
/// `y = L^T x` (`S = L L^T`, `V = 1/2 |y|^2`: the level set is a ball): the
/// ball's bounding box is split (up to [`CORE_BOXES`] boxes) until every box
/// that meets the ball has an interval Hessian `[H]` (in `y`) with
/// `lambda_max(mid H) + lambda_max(rad H) < 0` (the symmetric parts of `[H]`
/// intersected). Definiteness in `y` and in `x` are the same (congruence).
fn hessian_negative_on_level<S, const N: usize, const M: usize>(
    model: &S,
    l: &SMatrix<f64, N, N>,
    tinv: &SMatrix<f64, N, N>,
    k: &SMatrix<f64, M, N>,
    u_eq: &SVector<f64, M>,
    rho: f64,
) -> bool
where
    S: ControlAffine<N, M>,
{
    type D2<const N: usize> = Dual<Dual<Interval, N>, N>;
    let w = (2.0 * rho).sqrt();
    let mut stack: Vec<([f64; N], [f64; N])> = vec![([-w; N], [w; N])];
    let mut boxes = 0;
    while let Some((lo, hi)) = stack.pop() {
        boxes += 1;
        if boxes > CORE_BOXES {
            return false;
        }
        if 0.5 * ball_distance2(&lo, &hi) * (1.0 - 1e-12) > rho {
            continue;
        }
        let y = SVector::<D2<N>, N>::from_fn(|i, _| {
            Dual::variable(Dual::variable(Interval::new(lo[i], hi[i]), i), i)
        });
        let x = apply(tinv, &y);
        let dv = apply(l, &y);
        let mut u = SVector::<D2<N>, M>::from_fn(|j, _| D2::<N>::from_f64(u_eq[j]));
        for j in 0..M {
            for i in 0..N {
                u[j] = u[j] - D2::<N>::from_f64(k[(j, i)]) * x[i];
            }
        }
        let xdot = model.dynamics(&x, &u);
        let mut phi = D2::<N>::from_f64(0.0);
        for i in 0..N {
            phi = phi + dv[i] * xdot[i];
        }
        let h = |a: usize, c: usize| intersect(phi.d[a].d[c], phi.d[c].d[a]);
        let mid = DMatrix::from_fn(N, N, |a, c| h(a, c).mid());
        let rad = DMatrix::from_fn(N, N, |a, c| {
            let v = h(a, c);
            (v.hi() - v.mid()).max(v.mid() - v.lo())
        });
        // a box whose bound cannot be computed is split, never accepted
        let lmax = max_eigenvalue(&mid);
        let rmax = max_eigenvalue(&rad);
        let slack = 1e-10 * (1.0 + mid.norm());
        if lmax + rmax * (1.0 + 1e-9) + slack < 0.0 {
            continue;
        }
        if (0..N).all(|i| hi[i] - lo[i] < 1e-9 * w) {
            return false;
        }
        // split the widest side
        let s = (0..N)
            .max_by(|&a, &c| (hi[a] - lo[a]).total_cmp(&(hi[c] - lo[c])))
            .unwrap_or(0);
        let m = 0.5 * (lo[s] + hi[s]);
        let (mut h1, mut l2) = (hi, lo);
        h1[s] = m;
        l2[s] = m;
        stack.push((lo, h1));
        stack.push((l2, hi));
    }
    true
}
