//! The region-of-attraction certificate (paper (20), Assumption 2): branch
//! and bound on
//!
//! ```text
//! F(b) = max_{V(x) <= b} min_{u in U} dV/dx (f(x) + g(x) u)  <=  0
//! ```
//!
//! for a quadratic CLF and a box `U`, where `min_u` of the linear function
//! `A(x) + c(x) . u` is separable: `sum_j c_j m_j - |c_j| r_j` (`m`, `r` the
//! centre and radius of `U`).
//!
//! - **Shell** `{rho <= V <= b}`: best-first branch and bound over boxes with
//!   rigorous interval bounds ([`Interval`]): the natural extension
//!   intersected with the centred (mean-value) form from interval gradients
//!   ([`Dual`] over intervals). A box is certified when the upper bound of
//!   `min_u Vdot` is `<= 0`, pruned when it lies outside `{V <= b}` or inside
//!   the core, split along its widest side otherwise. A box centre with
//!   `min_u Vdot > 0` is a counterexample.
//! - **Core** `{V <= rho}` (where `min_u Vdot = 0` at the origin, so interval
//!   bounds never go below 0): the LQR input `u = u_eq - K x` stays in `U`
//!   (closed form over the ellipsoid), and the closed-loop `Phi(x) = Vdot(x,
//!   u_eq - K x)` has `Phi(0) = 0`, `grad Phi(0) = 0`, so
//!   `Phi(x) = 1/2 x^T H(xi) x` with `xi` on the segment `[0, x]`; every
//!   matrix of the interval Hessian over the core's bounding box is negative
//!   definite (checked by `lambda_max(mid H) + ||rad H||_F < 0`), hence
//!   `Phi <= 0` on the core. `rho` is the largest level (halving from `b`)
//!   for which both hold.

use std::collections::BinaryHeap;
use std::time::Instant;

use lbcbf_dynamics::{ControlAffine, Real};
use nalgebra::{DMatrix, SMatrix, SVector};

use crate::care::CareSolution;
use crate::clf::Clf;
use crate::dual::Dual;
use crate::error::LyapunovError;
use crate::interval::Interval;
use crate::quadratic::QuadraticClf;

/// Settings of [`certify_quadratic`], with documented defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoaSettings {
    /// Boxes examined before giving up (`Inconclusive`). Default `20_000_000`.
    pub max_boxes: usize,
    /// Wall-clock budget \[s\]. Default `300`.
    pub time_budget: f64,
    /// Boxes are not split below this fraction of the root width (they stay
    /// unresolved). Default `1e-9`.
    pub min_relative_width: f64,
}

impl Default for RoaSettings {
    fn default() -> Self {
        Self {
            max_boxes: 20_000_000,
            time_budget: 300.0,
            min_relative_width: 1e-9,
        }
    }
}

/// The outcome of a certification (a value, not an error).
#[derive(Debug, Clone, PartialEq)]
pub enum Certificate {
    /// `F(b) <= 0` is proven: `{V <= b}` is a valid CLF domain.
    Certified {
        /// The certified level `b`.
        b: f64,
        /// The core level handled by the local argument.
        rho: f64,
        /// Boxes examined.
        boxes: usize,
        /// The largest upper bound of `min_u Vdot` over the certified boxes (`<= 0`).
        max_upper_bound: f64,
        /// Wall-clock time \[s\].
        elapsed: f64,
    },
    /// A state with `V(x) <= b` where `min_u Vdot(x) > 0`.
    Counterexample {
        /// The witness state.
        x: Vec<f64>,
        /// `min_u Vdot(x) > 0`.
        value: f64,
        /// `V(x)`.
        v: f64,
    },
    /// Neither within the budget.
    Inconclusive {
        /// The level tried.
        b: f64,
        /// Boxes left unresolved.
        unresolved: usize,
        /// Boxes examined.
        boxes: usize,
        /// Wall-clock time \[s\].
        elapsed: f64,
    },
}

struct Node<const N: usize> {
    ub: f64,
    lo: [f64; N],
    hi: [f64; N],
}

impl<const N: usize> PartialEq for Node<N> {
    fn eq(&self, o: &Self) -> bool {
        self.ub == o.ub
    }
}
impl<const N: usize> Eq for Node<N> {}
impl<const N: usize> PartialOrd for Node<N> {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl<const N: usize> Ord for Node<N> {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.ub.total_cmp(&o.ub)
    }
}

/// `min_{u in U} Vdot(x, u)` at a point (box `U` given by centre `m`, radius `r`).
pub fn min_vdot<S, C, const N: usize, const M: usize>(
    model: &S,
    clf: &C,
    x: &SVector<f64, N>,
) -> f64
where
    S: ControlAffine<N, M>,
    C: Clf<N>,
{
    let (m, r) = box_of(model);
    let dv = clf.gradient(x);
    let a = dv.dot(&model.drift(x));
    let c = model.input_matrix(x).transpose() * dv;
    a + (0..M).map(|j| c[j] * m[j] - c[j].abs() * r[j]).sum::<f64>()
}

fn box_of<S: ControlAffine<N, M>, const N: usize, const M: usize>(
    model: &S,
) -> (SVector<f64, M>, SVector<f64, M>) {
    match model.input_set().bounds() {
        Some((lo, hi)) => ((lo + hi) * 0.5, (hi - lo) * 0.5),
        None => (SVector::zeros(), SVector::zeros()),
    }
}

/// Upper bound of `sup_{c in C} (c m - |c| r)` (concave in `c`).
fn sup_phi(c: Interval, m: f64, r: f64) -> f64 {
    let phi = |v: f64| {
        let p =
            Interval::point(v) * Interval::point(m) - Interval::point(v.abs()) * Interval::point(r);
        p.hi()
    };
    let mut s = phi(c.lo()).max(phi(c.hi()));
    if c.contains(0.0) {
        s = s.max(0.0);
    }
    s
}

fn intersect(a: Interval, b: Interval) -> Interval {
    let (lo, hi) = (a.lo().max(b.lo()), a.hi().min(b.hi()));
    if lo <= hi { Interval::new(lo, hi) } else { a }
}

/// The upper bound of `min_u Vdot` over the box `[lo, hi]`.
fn box_upper_bound<S, const N: usize, const M: usize>(
    model: &S,
    clf: &QuadraticClf<N>,
    lo: &[f64; N],
    hi: &[f64; N],
    m: &SVector<f64, M>,
    r: &SVector<f64, M>,
) -> f64
where
    S: ControlAffine<N, M>,
{
    // natural extension
    let xi = SVector::<Interval, N>::from_fn(|i, _| Interval::new(lo[i], hi[i]));
    let dv = clf.gradient(&xi);
    let f = model.drift(&xi);
    let g = model.input_matrix(&xi);
    let mut a_nat = Interval::point(0.0);
    for i in 0..N {
        a_nat = a_nat + dv[i] * f[i];
    }
    // centred form from interval gradients
    let cen = SVector::<f64, N>::from_fn(|i, _| 0.5 * (lo[i] + hi[i]));
    let xd = SVector::<Dual<Interval, N>, N>::from_fn(|i, _| Dual::variable(xi[i], i));
    let xc = SVector::<Interval, N>::from_fn(|i, _| Interval::point(cen[i]));
    let (dvd, fd, gd) = (clf.gradient(&xd), model.drift(&xd), model.input_matrix(&xd));
    let (dvc, fc, gc) = (clf.gradient(&xc), model.drift(&xc), model.input_matrix(&xc));
    let centred = |val_c: Interval, der: &[Interval; N]| {
        let mut s = val_c;
        for k in 0..N {
            s = s + der[k] * (xi[k] - Interval::point(cen[k]));
        }
        s
    };
    let mut ad = Dual::<Interval, N>::from_f64(0.0);
    let mut ac = Interval::point(0.0);
    for i in 0..N {
        ad = ad + dvd[i] * fd[i];
        ac = ac + dvc[i] * fc[i];
    }
    let a = intersect(a_nat, centred(ac, &ad.d));
    let mut ub = a.hi();
    for j in 0..M {
        let (mut c_nat, mut cd, mut cc) = (
            Interval::point(0.0),
            Dual::<Interval, N>::from_f64(0.0),
            Interval::point(0.0),
        );
        for i in 0..N {
            c_nat = c_nat + dv[i] * g[(i, j)];
            cd = cd + dvd[i] * gd[(i, j)];
            cc = cc + dvc[i] * gc[(i, j)];
        }
        let c = intersect(c_nat, centred(cc, &cd.d));
        ub += sup_phi(c, m[j], r[j]);
    }
    ub
}

/// The core level: the largest `rho <= b` (halving) where the LQR input
/// stays in `U` on `{V <= rho}` and the closed-loop interval Hessian is
/// negative definite on the core's bounding box.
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
    let half = |rho: f64| SVector::<f64, N>::from_fn(|i, _| (2.0 * rho * s_inv[(i, i)]).sqrt());
    for _ in 0..60 {
        let w = half(rho);
        // interval Hessian of Phi(x) = dV(x) . (f(x) + g(x) (u_eq - K x))
        type D2<const N: usize> = Dual<Dual<Interval, N>, N>;
        let x = SVector::<D2<N>, N>::from_fn(|i, _| {
            let iv = Interval::new(-w[i], w[i]);
            Dual::variable(Dual::variable(iv, i), i)
        });
        let dv = clf.gradient(&x);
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
        let h = SMatrix::<Interval, N, N>::from_fn(|a, c| phi.d[a].d[c]);
        let mid = DMatrix::from_fn(N, N, |a, c| 0.5 * (h[(a, c)].mid() + h[(c, a)].mid()));
        let rad = (0..N * N)
            .map(|e| {
                let (a, c) = (e % N, e / N);
                let x = h[(a, c)];
                (x.hi() - mid[(a, c)]).max(mid[(a, c)] - x.lo())
            })
            .map(|v| v * v)
            .sum::<f64>()
            .sqrt();
        let lmax = mid.symmetric_eigenvalues().max();
        if lmax + rad * (1.0 + 1e-9) + 1e-12 < 0.0 {
            return Some(rho);
        }
        rho *= 0.5;
        if rho < 1e-14 {
            break;
        }
    }
    None
}

/// Certifies `F(b) <= 0` for the quadratic CLF `clf` (with its LQR
/// solution `care`) of `model` with a box input set; see the module docs.
pub fn certify_quadratic<S, const N: usize, const M: usize>(
    model: &S,
    clf: &QuadraticClf<N>,
    care: &CareSolution<N, M>,
    b: f64,
    settings: &RoaSettings,
) -> Result<Certificate, LyapunovError>
where
    S: ControlAffine<N, M>,
{
    if !(b > 0.0 && b.is_finite()) {
        return Err(LyapunovError::InvalidSetting {
            name: "b",
            value: b,
            expected: "0 < b < inf",
        });
    }
    if model.input_set().bounds().is_none() {
        return Err(LyapunovError::InvalidSetting {
            name: "input set",
            value: f64::NAN,
            expected: "a box (InputPolytope::new_box)",
        });
    }
    let start = Instant::now();
    let Some(rho) = core_level(model, clf, care, b) else {
        return Ok(Certificate::Inconclusive {
            b,
            unresolved: 1,
            boxes: 0,
            elapsed: start.elapsed().as_secs_f64(),
        });
    };
    let (m, r) = box_of(model);
    let s_inv = clf
        .s()
        .try_inverse()
        .ok_or(LyapunovError::NotPositiveDefinite {
            what: "S",
            min_eigenvalue: 0.0,
        })?;
    let root_w: [f64; N] = core::array::from_fn(|i| (2.0 * b * s_inv[(i, i)]).sqrt());
    let mut heap = BinaryHeap::new();
    heap.push(Node {
        ub: f64::INFINITY,
        lo: core::array::from_fn(|i| -root_w[i]),
        hi: root_w,
    });
    let (mut boxes, mut max_ub, mut unresolved) = (0usize, f64::NEG_INFINITY, 0usize);
    while let Some(node) = heap.pop() {
        boxes += 1;
        if boxes > settings.max_boxes || start.elapsed().as_secs_f64() > settings.time_budget {
            return Ok(Certificate::Inconclusive {
                b,
                unresolved: heap.len() + 1 + unresolved,
                boxes,
                elapsed: start.elapsed().as_secs_f64(),
            });
        }
        let xi = SVector::<Interval, N>::from_fn(|i, _| Interval::new(node.lo[i], node.hi[i]));
        let v = clf.value(&xi);
        if v.lo() > b || v.hi() < rho {
            continue;
        }
        let ub = box_upper_bound(model, clf, &node.lo, &node.hi, &m, &r);
        if ub <= 0.0 {
            max_ub = max_ub.max(ub);
            continue;
        }
        let cen = SVector::<f64, N>::from_fn(|i, _| 0.5 * (node.lo[i] + node.hi[i]));
        let vc = clf.value(&cen);
        if vc <= b && vc >= rho {
            let fc = min_vdot(model, clf, &cen);
            if fc > 1e-12 {
                return Ok(Certificate::Counterexample {
                    x: cen.iter().copied().collect(),
                    value: fc,
                    v: vc,
                });
            }
        }
        // split the widest side (relative to the root box)
        let k = (0..N)
            .max_by(|&a, &c| {
                ((node.hi[a] - node.lo[a]) / root_w[a])
                    .total_cmp(&((node.hi[c] - node.lo[c]) / root_w[c]))
            })
            .unwrap_or(0);
        if (node.hi[k] - node.lo[k]) / (2.0 * root_w[k]) < settings.min_relative_width {
            unresolved += 1;
            continue;
        }
        let mid = 0.5 * (node.lo[k] + node.hi[k]);
        let mut left = Node {
            ub,
            lo: node.lo,
            hi: node.hi,
        };
        left.hi[k] = mid;
        let mut right = Node {
            ub,
            lo: node.lo,
            hi: node.hi,
        };
        right.lo[k] = mid;
        heap.push(left);
        heap.push(right);
    }
    let elapsed = start.elapsed().as_secs_f64();
    if unresolved > 0 {
        return Ok(Certificate::Inconclusive {
            b,
            unresolved,
            boxes,
            elapsed,
        });
    }
    Ok(Certificate::Certified {
        b,
        rho,
        boxes,
        max_upper_bound: max_ub.min(0.0),
        elapsed,
    })
}

/// The falsifier: the smallest `V` found at which `min_u Vdot > 0`, from
/// `directions` seeded random directions (a radial scan of each to the first
/// positive point, refined by bisection). `None` when no such point is found
/// below `v_max`.
pub fn falsify_quadratic<S, const N: usize, const M: usize>(
    model: &S,
    clf: &QuadraticClf<N>,
    v_max: f64,
    directions: usize,
    seed: u64,
) -> Option<(SVector<f64, N>, f64)>
where
    S: ControlAffine<N, M>,
{
    // a small portable generator (SplitMix64) keeps this crate free of rand
    let mut state = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut next = || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut best: Option<(SVector<f64, N>, f64)> = None;
    for _ in 0..directions {
        // a direction uniform-ish on the sphere (Box-Muller), scaled to V = 1
        let mut y = SVector::<f64, N>::from_fn(|_, _| {
            let (a, b) = (next().max(1e-300), next());
            (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
        });
        let vy = clf.value(&y);
        if !(vy > 0.0) {
            continue;
        }
        y /= vy.sqrt();
        let limit = best.as_ref().map_or(v_max, |b| b.1);
        let steps = 200;
        let mut prev = 0.0;
        for s in 1..=steps {
            let v = limit * s as f64 / steps as f64;
            if min_vdot(model, clf, &(y * v.sqrt())) > 0.0 {
                // bisect between prev and v
                let (mut a, mut b) = (prev, v);
                for _ in 0..50 {
                    let c = 0.5 * (a + b);
                    if min_vdot(model, clf, &(y * c.sqrt())) > 0.0 {
                        b = c;
                    } else {
                        a = c;
                    }
                }
                let x = y * b.sqrt();
                if best.as_ref().is_none_or(|bb| b < bb.1) {
                    best = Some((x, b));
                }
                break;
            }
            prev = v;
        }
    }
    best
}

/// The largest certifiable `b` by bisection between `lo` (certified or
/// trivially small) and `hi` (falsified, or an upper guess), to relative
/// precision `rel_tol`. Returns the last certificate obtained at the lower end.
pub fn largest_certified_b<S, const N: usize, const M: usize>(
    model: &S,
    clf: &QuadraticClf<N>,
    care: &CareSolution<N, M>,
    mut lo: f64,
    mut hi: f64,
    rel_tol: f64,
    settings: &RoaSettings,
) -> Result<Option<Certificate>, LyapunovError>
where
    S: ControlAffine<N, M>,
{
    let mut best = match certify_quadratic(model, clf, care, lo, settings)? {
        c @ Certificate::Certified { .. } => Some(c),
        _ => None,
    };
    if best.is_none() {
        return Ok(None);
    }
    while hi - lo > rel_tol * hi {
        let mid = 0.5 * (lo + hi);
        match certify_quadratic(model, clf, care, mid, settings)? {
            c @ Certificate::Certified { .. } => {
                lo = mid;
                best = Some(c);
            }
            _ => hi = mid,
        }
    }
    Ok(best)
}
