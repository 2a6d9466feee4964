//! The lag-aware hold condition: the smallest `hdot` of the new command
//! that keeps `h >= 0` over a hold while a first-order actuator lag still
//! applies the old input.

/// The number of sub-intervals of the hold over which the bound is taken.
pub(crate) const LAG_PIECES: usize = 16;

/// The hold `[0, T]` with a first-order lag `lambda`, cut into
/// [`LAG_PIECES`] equal pieces.
///
/// Over the hold the applied input is `u_a(s) = u + (u_hat - u) e^{-s/lambda}`
/// (the command `u`, the applied input `u_hat` at the hold's start). With
/// `r(v) = hdot_j(x_0, v)` (affine in `v`), `A = r(u)`, `B = r(u_hat)` and
/// `M` the bound on `|d/dt hdot_j|` at a fixed input,
///
/// ```text
/// h(s) >= g(s) = h_0 + A psi(s) + B Phi(s) - M s^2 / 2,
/// Phi(s) = lambda (1 - e^{-s/lambda}),   psi(s) = s - Phi(s),
/// ```
///
/// since `hdot(x(s), u_a(s)) >= r(u_a(s)) - M s` and `r(u_a(s))` is the
/// convex combination `(1 - e^{-s/lambda}) A + e^{-s/lambda} B`. `Phi` and
/// `psi` increase, so on a piece `[s_i, s_{i+1}]`
///
/// ```text
/// g(s) >= h_0 + min(A psi_i, A psi_{i+1}) + min(B Phi_i, B Phi_{i+1}) - M s_{i+1}^2 / 2,
/// ```
///
/// and `g >= 0` on the whole hold when this is nonnegative on every piece:
/// a set of conditions on the scalar `A` whose solutions are a ray
/// `A >= A_star` (or empty). [`LagProfile::a_star`] returns `A_star`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LagProfile {
    /// `s_i = i T / LAG_PIECES`.
    s: [f64; LAG_PIECES + 1],
    /// `Phi(s_i)`.
    phi: [f64; LAG_PIECES + 1],
    /// `psi(s_i)`.
    psi: [f64; LAG_PIECES + 1],
}

impl LagProfile {
    /// The profile of a hold of period `period > 0` with lag `lag > 0`.
    pub(crate) fn new(period: f64, lag: f64) -> Self {
        let mut p = Self {
            s: [0.0; LAG_PIECES + 1],
            phi: [0.0; LAG_PIECES + 1],
            psi: [0.0; LAG_PIECES + 1],
        };
        for i in 0..=LAG_PIECES {
            let s = period * i as f64 / LAG_PIECES as f64;
            // -expm1(-x) = 1 - e^{-x}, accurate for small x
            let phi = -lag * (-s / lag).exp_m1();
            p.s[i] = s;
            p.phi[i] = phi.min(s);
            p.psi[i] = (s - phi).max(0.0);
        }
        p
    }

    /// `A_star`: the smallest `A = hdot_j(x_0, u)` with `g >= 0` on every
    /// piece, given `h_0`, `B = hdot_j(x_0, u_hat)` and `M`; `None` when no
    /// `A` does (on the first piece, where the command has hardly begun to
    /// act, the old input alone must keep `h >= 0`).
    pub(crate) fn a_star(&self, h0: f64, b: f64, m: f64) -> Option<f64> {
        let mut need = f64::NEG_INFINITY;
        for i in 0..LAG_PIECES {
            let k =
                h0 + (b * self.phi[i]).min(b * self.phi[i + 1]) - 0.5 * m * self.s[i + 1].powi(2);
            for psi in [self.psi[i], self.psi[i + 1]] {
                if psi > 0.0 {
                    need = need.max(-k / psi);
                } else if k < 0.0 {
                    return None;
                }
            }
        }
        Some(need)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `g(s)` in closed form.
    fn g(s: f64, lag: f64, h0: f64, a: f64, b: f64, m: f64) -> f64 {
        let phi = lag * (1.0 - (-s / lag).exp());
        h0 + a * (s - phi) + b * phi - 0.5 * m * s * s
    }

    #[test]
    fn a_star_keeps_g_nonnegative_on_a_fine_grid_and_is_nearly_the_least() {
        let (period, lag) = (0.01, 0.05);
        let p = LagProfile::new(period, lag);
        for &(h0, b, m) in &[
            (1e-3, -0.05, 1.0),
            (1e-3, 0.02, 5.0),
            (5e-4, -0.02, 0.1),
            (2e-2, -1.0, 10.0),
        ] {
            let a = p.a_star(h0, b, m).expect("feasible");
            let worst = (0..=10_000)
                .map(|i| g(period * i as f64 / 1e4, lag, h0, a, b, m))
                .fold(f64::INFINITY, f64::min);
            assert!(worst >= -1e-15, "g dips to {worst} at A = {a}");
            // the least A from the closed form on the fine grid: the pieces
            // cost little (measured: at most 1.1 % of |A| in these cases)
            let exact = (1..=10_000)
                .map(|i| {
                    let s = period * i as f64 / 1e4;
                    let phi = lag * (1.0 - (-s / lag).exp());
                    -(h0 + b * phi - 0.5 * m * s * s) / (s - phi)
                })
                .fold(f64::NEG_INFINITY, f64::max);
            assert!(
                a >= exact - 1e-9 * exact.abs().max(1.0),
                "{a} < exact {exact}"
            );
            assert!(
                a - exact <= 0.05 * exact.abs(),
                "{a} far above exact {exact}"
            );
        }
    }

    #[test]
    fn an_old_input_that_empties_the_margin_at_once_is_infeasible() {
        let p = LagProfile::new(0.01, 0.05);
        // h0 = 0 and the applied input decreasing h: nothing the new
        // command does acts in time
        assert_eq!(p.a_star(0.0, -1.0, 0.0), None);
        // a safe old input with margin needs no positive hdot
        let a = p.a_star(1e-2, 0.0, 0.0).unwrap();
        assert!(a < 0.0);
    }
}
