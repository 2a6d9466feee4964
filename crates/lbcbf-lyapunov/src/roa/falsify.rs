//! The falsifier: witnesses of `min_u Vdot > 0`, the upper end of every
//! certificate.

use lbcbf_dynamics::ControlAffine;
use nalgebra::SVector;

use super::bounds::box_of;
use crate::clf::Clf;
use crate::dual::Dual;
use crate::quadratic::QuadraticClf;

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

/// The input authorities `c = g(x)^T dV/dx (x)`.
fn authority<S, const N: usize, const M: usize>(
    model: &S,
    clf: &QuadraticClf<N>,
    x: &SVector<f64, N>,
) -> SVector<f64, M>
where
    S: ControlAffine<N, M>,
{
    model.input_matrix(x).transpose() * clf.gradient(x)
}

/// `c_j(x)` and its gradient (dual numbers).
fn authority_gradient<S, const N: usize, const M: usize>(
    model: &S,
    clf: &QuadraticClf<N>,
    x: &SVector<f64, N>,
    j: usize,
) -> (f64, SVector<f64, N>)
where
    S: ControlAffine<N, M>,
{
    let xd = SVector::<Dual<f64, N>, N>::from_fn(|i, _| Dual::variable(x[i], i));
    let g = model.input_matrix(&xd);
    let dv = clf.gradient(&xd);
    let mut c = Dual::<f64, N>::constant(0.0);
    for i in 0..N {
        c = c + dv[i] * g[(i, j)];
    }
    (c.v, SVector::from(c.d))
}

/// A small portable generator (SplitMix64): keeps this crate free of rand.
struct SplitMix(u64);

impl SplitMix {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    /// A standard normal (Box-Muller).
    fn normal(&mut self) -> f64 {
        let (a, b) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    }
}

/// Along the ray `x = sqrt(v) y` (`V(y) = 1`), the smallest level
/// `v <= limit` with `min_u Vdot > 0`: a scan of `steps` levels refined by
/// bisection. `None` when the scan finds none.
fn first_violation<S, const N: usize, const M: usize>(
    model: &S,
    clf: &QuadraticClf<N>,
    y: &SVector<f64, N>,
    limit: f64,
    steps: usize,
) -> Option<f64>
where
    S: ControlAffine<N, M>,
{
    let positive = |v: f64| min_vdot(model, clf, &(y * v.sqrt())) > 0.0;
    let mut prev = 0.0;
    for s in 1..=steps {
        let v = limit * s as f64 / steps as f64;
        if positive(v) {
            let (mut a, mut b) = (prev, v);
            for _ in 0..50 {
                let c = 0.5 * (a + b);
                if positive(c) {
                    b = c;
                } else {
                    a = c;
                }
            }
            return Some(b);
        }
        prev = v;
    }
    None
}

/// The falsifier: the smallest `V` found at which `min_u Vdot > 0`.
/// Sampling: `directions` seeded random rays, each scanned to its first
/// violation (scan and bisection); local optimisation: from the best rays,
/// a pattern search on the sphere of directions (Gaussian perturbations with
/// a shrinking step), then in the state space along the surface `c_j = 0`
/// where an input loses its authority (projected by Newton steps), lowers
/// the level further. Returns the witness and its level; `None` when no
/// violation is found below `v_max`.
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
    /// Rays refined by the local search, and its iterations per ray.
    const REFINED: usize = 16;
    const ITERATIONS: usize = 1000;
    let mut rng = SplitMix(seed.wrapping_add(0x9E37_79B9_7F4A_7C15));
    let unit = |y: SVector<f64, N>| {
        let v = clf.value(&y);
        (v > 0.0).then(|| y / v.sqrt())
    };
    // sampling: the best REFINED rays
    let mut best: Vec<(f64, SVector<f64, N>)> = Vec::new();
    for _ in 0..directions {
        let Some(y) = unit(SVector::from_fn(|_, _| rng.normal())) else {
            continue;
        };
        let limit = if best.len() < REFINED {
            v_max
        } else {
            best[best.len() - 1].0
        };
        if let Some(v) = first_violation(model, clf, &y, limit, 200) {
            best.push((v, y));
            best.sort_by(|a, b| a.0.total_cmp(&b.0));
            best.truncate(REFINED);
        }
    }
    // local optimisation on the sphere
    let mut out: Option<(SVector<f64, N>, f64)> = None;
    for (mut v, mut y) in best {
        let mut sigma = 0.2;
        for _ in 0..ITERATIONS {
            let Some(cand) = unit(y + SVector::from_fn(|_, _| sigma * rng.normal())) else {
                continue;
            };
            match first_violation(model, clf, &cand, v, 40) {
                Some(vc) if vc < v => {
                    (v, y) = (vc, cand);
                    sigma = (sigma * 1.5).min(0.5);
                }
                _ => sigma *= 0.85,
            }
            if sigma < 1e-6 {
                break;
            }
        }
        // then in the state space: violations sit near a surface where one
        // input has no authority (`c_j = dV . g_j = 0`, a thin sliver that
        // rays rarely hit), so perturb, project back onto that surface
        // (Newton on `c_j`), keep the point when it still violates at a lower V
        let mut x = y * v.sqrt();
        let j = authority(model, clf, &x)
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
            .map_or(0, |(j, _)| j);
        let mut sigma = 0.05 * x.norm();
        for _ in 0..ITERATIONS {
            let mut cand = x + SVector::from_fn(|_, _| sigma * rng.normal());
            for _ in 0..3 {
                let (cj, grad) = authority_gradient(model, clf, &cand, j);
                let n2 = grad.norm_squared();
                if n2 > 0.0 {
                    cand -= grad * (cj / n2);
                }
            }
            let vc = clf.value(&cand);
            if vc < v && min_vdot(model, clf, &cand) > 0.0 {
                (x, v) = (cand, vc);
                sigma *= 1.5;
            } else {
                sigma *= 0.95;
            }
            if sigma < 1e-9 * (1.0 + x.norm()) {
                break;
            }
        }
        if out.as_ref().is_none_or(|o| v < o.1) {
            out = Some((x, v));
        }
    }
    out
}
