//! The falsifier: witnesses of `min_u Vdot > 0`, the upper end of every
//! certificate.

use lbcbf_dynamics::ControlAffine;
use nalgebra::SVector;

use super::bounds::box_of;
use crate::clf::Clf;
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
