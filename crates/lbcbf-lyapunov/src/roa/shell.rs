//! The shell `{rho <= V <= b}`: best-first branch and bound over boxes in
//! the coordinates `y = L^T x` (`S = L L^T`), where `V = 1/2 |y|^2` and the
//! sublevel sets are balls. `x = L^{-T} y` is linear, so the model's linear
//! structure survives the interval evaluation (a parametrisation of the
//! shell by radius and direction was tried: its normalisation `P / |P|`
//! made every term nonlinear and the multirotor needed far more boxes).

use std::time::Instant;

use lbcbf_dynamics::{ControlAffine, Real};
use lbcbf_validate::Validate;
use nalgebra::{SMatrix, SVector};

use super::bounds::{apply, first_order_bound, gap, intersect, require_box_input, vdot_split};
use super::core::core_level;
use super::falsify::min_vdot;
use super::search::{Node, Outcome, best_first};
use super::settings::{Certificate, RoaSettings};
use crate::care::CareSolution;
use crate::clf::Clf;
use crate::decompose::min_eigenvalue;
use crate::dual::Dual;
use crate::error::LyapunovError;
use crate::interval::Interval;
use crate::quadratic::QuadraticClf;

/// The first-order results at a box's centre: the enclosures of `c_j` over
/// the box, and `A`, `c` with their gradients at the centre.
struct Centre<const N: usize, const M: usize> {
    cs: SVector<Interval, M>,
    a: Dual<Interval, N>,
    c: SVector<Dual<Interval, N>, M>,
}

/// The problem in `y` coordinates.
struct Shell<'a, S, const N: usize, const M: usize> {
    model: &'a S,
    clf: &'a QuadraticClf<N>,
    /// `L` (lower, `S = L L^T`): `dV/dx = S x = L y`.
    l: SMatrix<f64, N, N>,
    /// `L^{-T}`: `x = L^{-T} y`.
    tinv: SMatrix<f64, N, N>,
    m: SVector<f64, M>,
    r: SVector<f64, M>,
    b: f64,
    rho: f64,
    root_w: f64,
    min_relative_width: f64,
}

impl<S, const N: usize, const M: usize> Shell<'_, S, N, M>
where
    S: ControlAffine<N, M> + Sync,
{
    /// `(A, c)` of `Vdot = A + c . (u - m)` at `y` (any scalar), `m` the
    /// centre of `U`: the drift and the centre input are summed before any
    /// bounding, so their cancellation (gravity against the hover thrust)
    /// survives the interval evaluation.
    #[inline]
    fn vdot_parts<T: Real>(&self, y: &SVector<T, N>) -> (T, SVector<T, M>) {
        let x = apply(&self.tinv, y);
        let dv = apply(&self.l, y);
        vdot_split(
            &dv,
            &self.model.drift(&x),
            &self.model.input_matrix(&x),
            &self.m,
        )
    }

    /// The upper bound of `min_u Vdot` over the box (natural extension
    /// intersected with the centred form) and the smear `|d bound / d y_k|
    /// width_k` of each side (which side to split).
    fn bound(&self, lo: &[f64; N], hi: &[f64; N]) -> (f64, [f64; N], Centre<N, M>) {
        let yd = SVector::<Dual<Interval, N>, N>::from_fn(|i, _| {
            Dual::variable(Interval::new(lo[i], hi[i]), i)
        });
        let over = self.vdot_parts(&yd);
        // value and gradient at the centre (the gradient serves bound2)
        let cen_d = SVector::<Dual<Interval, N>, N>::from_fn(|i, _| {
            Dual::variable(Interval::point(0.5 * (lo[i] + hi[i])), i)
        });
        let (a, c) = self.vdot_parts(&cen_d);
        let (ub, smear, cs) = first_order_bound(lo, hi, &over, &(a.v, c.map(|c| c.v)), &self.r);
        (ub, smear, Centre { cs, a, c })
    }

    /// The second-order (Taylor) upper bound of `min_u Vdot` over the box,
    /// given the signs of the `c_j` there (`cs`, first-order enclosures):
    /// where `c_j` keeps its sign `sigma_j`, `-r_j |c_j| = -r_j sigma_j c_j`
    /// is smooth and joins `F = A - sum r_j sigma_j c_j`; where it may
    /// vanish, `-r_j |c_j| <= 0`. Then
    /// `F(y) = F(m) + grad F(m) . d + 1/2 d^T H(xi) d` with the interval
    /// Hessian over the box (`d = y - m`, `|d_k| <= h_k`).
    fn bound2(&self, lo: &[f64; N], hi: &[f64; N], centre: &Centre<N, M>) -> f64 {
        type D2<const N: usize> = Dual<Dual<Interval, N>, N>;
        let sigma = centre.cs.map(|c| {
            if c.lo() > 0.0 {
                1.0
            } else if c.hi() < 0.0 {
                -1.0
            } else {
                0.0
            }
        });
        fn combine<T: Real, const M: usize>(a: T, c: &SVector<T, M>, w: &SVector<f64, M>) -> T {
            let mut f = a;
            for j in 0..M {
                if w[j] != 0.0 {
                    f = f - c[j].scale(w[j]);
                }
            }
            f
        }
        let w = SVector::<f64, M>::from_fn(|j, _| self.r[j] * sigma[j]);
        let h: [f64; N] = core::array::from_fn(|k| 0.5 * (hi[k] - lo[k]));
        let fc = combine(centre.a, &centre.c, &w);
        // the bound is at least F(m) + sum |grad_k| h_k: skip the Hessian
        // when that alone cannot certify
        let mut first = fc.v;
        for (g, hk) in fc.d.iter().zip(h) {
            first = first + Interval::point(g.lo().abs().max(g.hi().abs())) * Interval::point(hk);
        }
        if first.hi() > 0.0 {
            return f64::INFINITY;
        }
        // Hessian over the box
        let yb = SVector::<D2<N>, N>::from_fn(|i, _| {
            Dual::variable(Dual::variable(Interval::new(lo[i], hi[i]), i), i)
        });
        let (ab, cb) = self.vdot_parts(&yb);
        let fb = combine(ab, &cb, &w);
        let mut ub = fc.v;
        for k in 0..N {
            let g = fc.d[k];
            ub = ub + Interval::point(g.lo().abs().max(g.hi().abs())) * Interval::point(h[k]);
            for l in 0..N {
                let hkl = intersect(fb.d[k].d[l], fb.d[l].d[k]);
                let term = if k == l {
                    Interval::point(0.5 * hkl.hi().max(0.0)) * Interval::point(h[k] * h[k])
                } else {
                    Interval::point(0.5 * hkl.lo().abs().max(hkl.hi().abs()))
                        * Interval::point(h[k])
                        * Interval::point(h[l])
                };
                ub = ub + term;
            }
        }
        ub.hi()
    }

    fn process(&self, node: Node<N>) -> Outcome<N> {
        let (lo, hi) = (node.lo, node.hi);
        // V = 1/2 |y|^2 over the box, exactly (outward-rounded)
        let (mut near, mut far) = (Interval::point(0.0), Interval::point(0.0));
        for i in 0..N {
            near = near + Interval::point(gap(lo[i], hi[i])).sqr();
            far = far + Interval::point(lo[i].abs().max(hi[i].abs())).sqr();
        }
        if 0.5 * near.lo() > self.b || 0.5 * far.hi() < self.rho {
            return Outcome::Pruned;
        }
        let (ub, smear, centre) = self.bound(&lo, &hi);
        if ub <= 0.0 {
            return Outcome::Certified(ub);
        }
        let ub2 = self.bound2(&lo, &hi, &centre);
        if ub2 <= 0.0 {
            return Outcome::Certified(ub2);
        }
        let ub = ub.min(ub2);
        let yc = SVector::<f64, N>::from_fn(|i, _| 0.5 * (lo[i] + hi[i]));
        let vc = 0.5 * yc.norm_squared();
        if vc <= self.b && vc >= self.rho {
            let xc = self.tinv * yc;
            let fc = min_vdot(self.model, self.clf, &xc);
            if fc > 1e-12 {
                return Outcome::Counterexample(xc, fc, self.clf.value(&xc));
            }
        }
        let k = (0..N)
            .max_by(|&a, &c| smear[a].total_cmp(&smear[c]))
            .unwrap_or(0);
        if (hi[k] - lo[k]) / (2.0 * self.root_w) < self.min_relative_width {
            return Outcome::Unresolved;
        }
        Node::split(lo, hi, k, ub)
    }
}

/// Certifies `F(b) <= 0` for the quadratic CLF `clf` (with its LQR
/// solution `care`) of `model` with a box input set; see the module docs.
/// Boxes are evaluated in parallel (rayon) in rounds of the worst bounds.
pub fn certify_quadratic<S, const N: usize, const M: usize>(
    model: &S,
    clf: &QuadraticClf<N>,
    care: &CareSolution<N, M>,
    b: f64,
    settings: &RoaSettings,
) -> Result<Certificate, LyapunovError>
where
    S: ControlAffine<N, M> + Sync,
{
    settings.validate()?;
    lbcbf_validate::positive("b", b)?;
    let start = Instant::now();
    let Some(rho) = core_level(model, clf, care, b) else {
        return Ok(Certificate::Inconclusive {
            b,
            unresolved: 1,
            boxes: 0,
            elapsed: start.elapsed().as_secs_f64(),
        });
    };
    let not_pd = LyapunovError::NotPositiveDefinite {
        what: "S",
        min_eigenvalue: min_eigenvalue(&nalgebra::DMatrix::from_fn(N, N, |i, j| clf.s()[(i, j)])),
    };
    let l = clf.s().cholesky().ok_or(not_pd.clone())?.l();
    let tinv = l.transpose().try_inverse().ok_or(not_pd)?;
    let (m, r) = require_box_input(model)?;
    let root_w = (2.0 * b).sqrt() * (1.0 + 1e-15);
    let shell = Shell {
        model,
        clf,
        l,
        tinv,
        m,
        r,
        b,
        rho,
        root_w,
        min_relative_width: settings.min_relative_width,
    };
    let root = Node {
        ub: f64::INFINITY,
        lo: [-root_w; N],
        hi: [root_w; N],
    };
    Ok(best_first(root, settings, start, (b, rho), |n| {
        shell.process(n)
    }))
}
