//! A certificate of `min_u Vdot <= 0` over an explicit box of states, for
//! any CLF (the rover's (26) is not quadratic, and its `b = ∞` domain is
//! unbounded).

use std::time::Instant;

use lbcbf_dynamics::{ControlAffine, Real};
use nalgebra::SVector;

use super::bounds::{box_of, intersect, sup_phi};
use super::falsify::min_vdot;
use super::search::{Node, Outcome, best_first};
use super::settings::{Certificate, RoaSettings};
use crate::clf::Clf;
use crate::dual::Dual;
use crate::error::LyapunovError;
use crate::interval::Interval;

/// `(A, c)` of `Vdot = A + c . (u - m)` (`m` the centre of `U`).
#[inline]
fn vdot_parts<S, C, T, const N: usize, const M: usize>(
    model: &S,
    clf: &C,
    m: &SVector<f64, M>,
    x: &SVector<T, N>,
) -> (T, SVector<T, M>)
where
    S: ControlAffine<N, M>,
    C: Clf<N>,
    T: Real,
{
    let dv = clf.gradient(x);
    let f = model.drift(x);
    let g = model.input_matrix(x);
    let mut a = T::from_f64(0.0);
    for i in 0..N {
        let mut fi = f[i];
        for j in 0..M {
            if m[j] != 0.0 {
                fi = fi + g[(i, j)].scale(m[j]);
            }
        }
        a = a + dv[i] * fi;
    }
    let c = SVector::<T, M>::from_fn(|j, _| {
        let mut s = T::from_f64(0.0);
        for i in 0..N {
            s = s + dv[i] * g[(i, j)];
        }
        s
    });
    (a, c)
}

/// Certifies `min_{u in U} Vdot(x, u) <= 0` for every `x` in the box
/// `[lo, hi]`, for any CLF whose gradient is Lipschitz there (`|.|` enters
/// through its Clarke derivative `[-1, 1]`, so the rover's `v |v|` is fine).
///
/// Best-first branch and bound in `x` with the natural extension
/// intersected with the centred form, smear-based splitting and rayon
/// batches, as the quadratic shell ([`super::certify_quadratic`]). The
/// outcome's `b` is `f64::INFINITY` and `rho` is `0`: the statement is about
/// the box, not a level set. Where `min_u Vdot` reaches `0` (the rover at
/// `v = 0`) no interval bound can prove `<= 0`: exclude such states from
/// the box (and argue for them separately).
///
/// ```
/// use lbcbf_dynamics::{Rover, RoverParams};
/// use lbcbf_lyapunov::{Certificate, RoaSettings, RoverClf, RoverClfParams, certify_box};
/// let model = Rover::new(RoverParams::SIMULATION).unwrap();
/// let clf = RoverClf::new(RoverClfParams::default()).unwrap();
/// // speeds in [0.2, 1] (v = 0 is where min_u Vdot = 0)
/// let cert = certify_box(&model, &clf, [-1.0, -1.0, 0.2, -3.2], [1.0, 1.0, 1.0, 3.2],
///                        &RoaSettings::default()).unwrap();
/// assert!(matches!(cert, Certificate::Certified { .. }), "{cert:?}");
/// ```
pub fn certify_box<S, C, const N: usize, const M: usize>(
    model: &S,
    clf: &C,
    lo: [f64; N],
    hi: [f64; N],
    settings: &RoaSettings,
) -> Result<Certificate, LyapunovError>
where
    S: ControlAffine<N, M> + Sync,
    C: Clf<N> + Sync,
{
    if let Some(i) = (0..N).find(|&i| !(lo[i].is_finite() && hi[i].is_finite() && lo[i] <= hi[i])) {
        return Err(LyapunovError::InvalidSetting {
            name: "state box",
            value: hi[i] - lo[i],
            expected: "finite bounds with lo <= hi",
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
    let (m, r) = box_of(model);
    let root_w: [f64; N] = core::array::from_fn(|i| (hi[i] - lo[i]).max(f64::MIN_POSITIVE));
    let process = |node: Node<N>| -> Outcome<N> {
        let Node { lo, hi, .. } = node;
        let xi = SVector::<Interval, N>::from_fn(|i, _| Interval::new(lo[i], hi[i]));
        let xd = SVector::<Dual<Interval, N>, N>::from_fn(|i, _| Dual::variable(xi[i], i));
        let cen = SVector::<Interval, N>::from_fn(|i, _| Interval::point(0.5 * (lo[i] + hi[i])));
        let (ad, cd) = vdot_parts(model, clf, &m, &xd);
        let (ac, cc) = vdot_parts(model, clf, &m, &cen);
        let centred = |val_c: Interval, der: &[Interval; N]| {
            let mut s = val_c;
            for k in 0..N {
                s = s + der[k] * (xi[k] - cen[k]);
            }
            s
        };
        let mag = |v: Interval| v.lo().abs().max(v.hi().abs());
        let mut ub = intersect(ad.v, centred(ac, &ad.d)).hi();
        let mut smear: [f64; N] = core::array::from_fn(|k| mag(ad.d[k]));
        for j in 0..M {
            let c = intersect(cd[j].v, centred(cc[j], &cd[j].d));
            ub += sup_phi(c, 0.0, r[j]);
            for (k, s) in smear.iter_mut().enumerate() {
                *s += mag(cd[j].d[k]) * r[j];
            }
        }
        if ub <= 0.0 {
            return Outcome::Certified(ub);
        }
        let xc = SVector::<f64, N>::from_fn(|i, _| 0.5 * (lo[i] + hi[i]));
        let fc = min_vdot(model, clf, &xc);
        if fc > 1e-12 {
            return Outcome::Counterexample(xc, fc, clf.value(&xc));
        }
        let k = (0..N)
            .max_by(|&a, &c| (smear[a] * (hi[a] - lo[a])).total_cmp(&(smear[c] * (hi[c] - lo[c]))))
            .unwrap_or(0);
        if (hi[k] - lo[k]) / root_w[k] < settings.min_relative_width {
            return Outcome::Unresolved;
        }
        Node::split(lo, hi, k, ub)
    };
    let root = Node {
        ub: f64::INFINITY,
        lo,
        hi,
    };
    Ok(best_first(
        root,
        settings,
        start,
        (f64::INFINITY, 0.0),
        process,
    ))
}
