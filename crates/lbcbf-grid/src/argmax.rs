//! The exact argmax `S(argmax_q h_q(x))` over the margin map.
//!
//! With the CLF's translation structure,
//!
//! ```text
//! h_q(x) = c_q + q . z - V(x),          c_q = W(q) - 1/2 q^T P q
//!        = W(q) - 1/2 |q - q*|_P^2 + K - V(x),   q* = P^{-1} z,  K = 1/2 z^T P^{-1} z
//! ```
//!
//! so over a block `B` of grid points
//! `max_{q in B} h_q(x) <= max_B W - 1/2 min_{q in box(B)} |q - q*|_P^2 + K - V(x)`.
//! Two exact, allocation-free methods:
//!
//! - [`MarginMap::argmax`]: `max_q c_q + q . z` is a linear maximisation
//!   over the lifted points `(q, c_q)`, attained on their upper convex hull;
//!   a steepest-ascent walk on the hull from the last answer (`hint`) ends at
//!   the global maximum (the hull is concave; see `hull/`). A few
//!   neighbour evaluations per tick.
//! - [`MarginMap::argmax_branch_and_bound`]: a depth-first branch and bound
//!   over the max-pyramid of `W`, started from `hint`, visits the blocks whose
//!   bound can still beat the best point found; leaves (`2 x 2` blocks) are
//!   scanned.
//!
//! **Selection rule `S`** (paper footnote 2): among exact ties the smallest
//! linear index `k = j nx + i` wins.

use lbcbf_lyapunov::Clf;
use nalgebra::{SVector, Vector2};

use crate::error::GridError;
use crate::margin_map::MarginMap;

/// The maximiser of `h_q(x)` over the kept grid points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Argmax {
    /// The linear grid index of `q`.
    pub index: usize,
    /// The grid point `q`.
    pub q: Vector2<f64>,
    /// Its margin `W(q)`.
    pub w: f64,
    /// `h_q(x) = W(q) - V(x - E q)`, evaluated directly.
    pub h: f64,
}

/// Level at which blocks are scanned point by point.
const LEAF_LEVEL: usize = 1;
/// Stack capacity of the depth-first search: 4 children for each of up to
/// 40 levels (a grid of 2^40 points per side).
const STACK: usize = 160;

fn check_state<const N: usize>(x: &SVector<f64, N>) -> Result<(), GridError> {
    Ok(lbcbf_validate::finite_entries("state", x.as_slice())?)
}

impl MarginMap {
    /// The cheap per-query check that `clf` is the map's CLF (embedding,
    /// position bound, translation form; see [`crate::ClfIdentity`]).
    #[inline]
    fn check_clf_structure<C: Clf<N>, const N: usize>(&self, clf: &C) -> Result<(), GridError> {
        self.clf.check_structure(clf)
    }

    /// `h_q(x) = W(q) - V(x - E q)` at grid point `k` (`-inf` when dropped).
    #[inline]
    pub fn h<C: Clf<N>, const N: usize>(&self, clf: &C, x: &SVector<f64, N>, k: usize) -> f64 {
        if !self.is_kept(k) {
            return f64::NEG_INFINITY;
        }
        self.w[k] - clf.value_at(x, &self.grid.point(k))
    }

    fn result<C: Clf<N>, const N: usize>(&self, clf: &C, x: &SVector<f64, N>, k: usize) -> Argmax {
        Argmax {
            index: k,
            q: self.grid.point(k),
            w: self.w[k],
            h: self.h(clf, x, k),
        }
    }

    /// The reference answer: `h_q(x)` evaluated directly at every kept point
    /// (ties: smallest index). `O(|Q|)`.
    pub fn argmax_brute<C: Clf<N>, const N: usize>(
        &self,
        clf: &C,
        x: &SVector<f64, N>,
    ) -> Result<Argmax, GridError> {
        check_state(x)?;
        self.check_clf_structure(clf)?;
        let (mut best, mut arg) = (f64::NEG_INFINITY, usize::MAX);
        for k in 0..self.grid.len() {
            if !self.is_kept(k) {
                continue;
            }
            let h = self.h(clf, x, k);
            if h > best {
                best = h;
                arg = k;
            }
        }
        if arg == usize::MAX {
            return Err(GridError::EmptyFreeSpace {
                cells: self.grid.len(),
            });
        }
        Ok(self.result(clf, x, arg))
    }

    /// `1/2 min_{q in box} |q - q*|_P^2` for the box of grid indices
    /// `[i0, i1] x [j0, j1]` (inclusive).
    #[inline]
    fn half_min_dist2(&self, qs: &Vector2<f64>, i0: usize, i1: usize, j0: usize, j1: usize) -> f64 {
        let o = self.grid.origin();
        let d = self.grid.d();
        let gap = |v: f64, lo: f64, hi: f64| (lo - v).max(0.0).max(v - hi);
        let dx = gap(qs.x, o.x + i0 as f64 * d, o.x + i1 as f64 * d);
        let dy = gap(qs.y, o.y + j0 as f64 * d, o.y + j1 as f64 * d);
        if self.p_diagonal {
            0.5 * (self.p_form[(0, 0)] * dx * dx + self.p_form[(1, 1)] * dy * dy)
        } else {
            0.5 * self.p_lambda_min * (dx * dx + dy * dy)
        }
    }

    /// The exact argmax `S(argmax_q h_q(x))`, warm-started at `hint` (the
    /// previous answer): a steepest-ascent walk on the upper convex hull of
    /// the lifted points `(q, c_q)` (see `hull/`), or the branch and bound
    /// ([`MarginMap::argmax_branch_and_bound`]) when there is no hull. Equal to
    /// [`MarginMap::argmax_brute`] up to rounding in near-ties.
    /// Allocation-free.
    ///
    /// ```
    /// use lbcbf_geometry::{Boundary, Obstacle, World};
    /// use lbcbf_grid::{MarginMap, MarginSettings};
    /// use lbcbf_lyapunov::RoverClf;
    /// use nalgebra::SVector;
    /// let world = World::new([0.0, 0.0], [3.0, 3.0], vec![Obstacle::ball([1.5, 1.5], 0.25)],
    ///                        0.25, None, None, Boundary::Walls).unwrap();
    /// let clf = RoverClf::new(Default::default()).unwrap();
    /// let map = MarginMap::build(&world, &clf, 0.1, MarginSettings { b: 0.1, ..Default::default() }).unwrap();
    /// let x = SVector::<f64, 4>::new(0.6, 0.7, 0.2, 0.5);
    /// let fast = map.argmax(&clf, &x, None).unwrap();
    /// assert_eq!(fast.index, map.argmax_brute(&clf, &x).unwrap().index);
    /// // warm start from the last answer, as a filter does every tick
    /// let next = map.argmax(&clf, &SVector::<f64, 4>::new(0.61, 0.7, 0.2, 0.5), Some(fast.index)).unwrap();
    /// assert!(next.h >= map.argmax_brute(&clf, &SVector::<f64, 4>::new(0.61, 0.7, 0.2, 0.5)).unwrap().h - 1e-12);
    /// ```
    #[inline]
    pub fn argmax<C: Clf<N>, const N: usize>(
        &self,
        clf: &C,
        x: &SVector<f64, N>,
        hint: Option<usize>,
    ) -> Result<Argmax, GridError> {
        self.check_clf_structure(clf)?;
        self.argmax_paired(clf, x, hint)
    }

    /// [`MarginMap::argmax`] for a CLF already checked against this map
    /// ([`crate::PairedMap`]).
    #[inline]
    pub(crate) fn argmax_paired<C: Clf<N>, const N: usize>(
        &self,
        clf: &C,
        x: &SVector<f64, N>,
        hint: Option<usize>,
    ) -> Result<Argmax, GridError> {
        let (z, vx) = self.lifted(clf, x)?;
        let Some(k) = self.walk_from(&z, hint) else {
            let k = self.branch_and_bound_index(clf, x, hint)?;
            return Ok(self.result(clf, x, k));
        };
        // h through the translation identity V(x - E q) = V(x) - q.z + 1/2 q^T P q
        let q = self.grid.point(k);
        let h = self.w[k] - (vx - q.dot(&z) + 0.5 * q.dot(&(self.p_form * q)));
        Ok(Argmax {
            index: k,
            q,
            w: self.w[k],
            h,
        })
    }

    /// Checks `x`, returns `(z(x), V(x))` (`z.y = 0` when `n_q = 1`).
    #[inline]
    fn lifted<C: Clf<N>, const N: usize>(
        &self,
        clf: &C,
        x: &SVector<f64, N>,
    ) -> Result<(Vector2<f64>, f64), GridError> {
        check_state(x)?;
        let (mut z, v) = clf.lifted_point_and_value(x);
        if self.grid.n_q() == 1 {
            z.y = 0.0;
        }
        Ok((z, v))
    }

    /// The hull walk for the lifted point `z`: a kept grid index, or `None`
    /// when there is no hull or the walk ended at a dropped point (the flip
    /// mesh spans them too); the caller then runs the branch and bound.
    #[inline]
    fn walk_from(&self, z: &Vector2<f64>, hint: Option<usize>) -> Option<usize> {
        let hull = self.hull.as_ref()?;
        let d = self.grid.d();
        // from the previous answer, else from the grid point nearest q* = P^{-1} z
        let hint = hint.filter(|&k| hull.has_vertex(k));
        let fallback = match hint {
            Some(_) => None,
            None => self.nearest_index(&(self.p_inv * z)),
        };
        let k = hull.walk(d * z.x, d * z.y, hint, fallback);
        (self.w[k] > 0.0).then_some(k)
    }

    /// The grid index of [`MarginMap::argmax`] alone (no evaluation of
    /// `h`): what a filter needs before it evaluates the active CBF row.
    #[inline]
    pub fn argmax_index<C: Clf<N>, const N: usize>(
        &self,
        clf: &C,
        x: &SVector<f64, N>,
        hint: Option<usize>,
    ) -> Result<usize, GridError> {
        self.check_clf_structure(clf)?;
        self.argmax_index_paired(clf, x, hint)
    }

    /// [`MarginMap::argmax_index`] for a CLF already checked against this
    /// map ([`crate::PairedMap`]).
    #[inline]
    pub(crate) fn argmax_index_paired<C: Clf<N>, const N: usize>(
        &self,
        clf: &C,
        x: &SVector<f64, N>,
        hint: Option<usize>,
    ) -> Result<usize, GridError> {
        check_state(x)?;
        let mut z = clf.lifted_point(x);
        if self.grid.n_q() == 1 {
            z.y = 0.0;
        }
        match self.walk_from(&z, hint) {
            Some(k) => Ok(k),
            None => self.branch_and_bound_index(clf, x, hint),
        }
    }

    /// The grid index nearest to the point `q` (clamped to the grid).
    fn nearest_index(&self, q: &Vector2<f64>) -> Option<usize> {
        let rel = (q - self.grid.origin()) / self.grid.d();
        if !(rel.x.is_finite() && rel.y.is_finite()) {
            return None;
        }
        let i = rel.x.round().clamp(0.0, (self.grid.nx() - 1) as f64) as usize;
        let j = rel.y.round().clamp(0.0, (self.grid.ny() - 1) as f64) as usize;
        Some(j * self.grid.nx() + i)
    }

    /// The exact argmax by branch and bound over the max-pyramid of `W`
    /// (see the module docs), warm-started at `hint`; needs no hull, so it
    /// stays cheap to keep current while obstacles move. Allocation-free.
    pub fn argmax_branch_and_bound<C: Clf<N>, const N: usize>(
        &self,
        clf: &C,
        x: &SVector<f64, N>,
        hint: Option<usize>,
    ) -> Result<Argmax, GridError> {
        self.check_clf_structure(clf)?;
        let k = self.branch_and_bound_index(clf, x, hint)?;
        Ok(self.result(clf, x, k))
    }

    fn branch_and_bound_index<C: Clf<N>, const N: usize>(
        &self,
        clf: &C,
        x: &SVector<f64, N>,
        hint: Option<usize>,
    ) -> Result<usize, GridError> {
        check_state(x)?;
        let mut z = clf.lifted_point(x);
        if self.grid.n_q() == 1 {
            z.y = 0.0;
        }
        let qs = self.p_inv * z;
        let k_const = 0.5 * z.dot(&qs);
        let nx = self.grid.nx();
        let ny = self.grid.ny();
        let o = self.grid.origin();
        let d = self.grid.d();
        let base = o.dot(&z);
        let (zx, zy) = (d * z.x, d * z.y);
        let g_at = |k: usize| -> f64 {
            let (i, j) = (k % nx, k / nx);
            self.lift[k] + base + i as f64 * zx + j as f64 * zy
        };
        let (mut best, mut arg) = (f64::NEG_INFINITY, usize::MAX);
        if let Some(h) = hint
            && h < self.grid.len()
            && self.w[h] > 0.0
        {
            best = g_at(h);
            arg = h;
        }
        // rounding slack: bounds are computed differently from point values
        let slack = 1e-12 * (1.0 + k_const.abs() + self.settings.b.min(1e300).abs());
        let levels = &self.pyramid.levels;
        let top = levels.len() - 1;
        let mut stack = [(0u8, 0u32, 0u32, 0.0f64); STACK];
        let mut sp = 0usize;
        stack[sp] = (top as u8, 0, 0, f64::INFINITY);
        sp += 1;
        while sp > 0 {
            sp -= 1;
            let (lv, bi, bj, bound) = stack[sp];
            if bound + slack < best {
                continue;
            }
            let lv = lv as usize;
            let (bi, bj) = (bi as usize, bj as usize);
            if lv <= LEAF_LEVEL {
                let (i0, j0) = (bi << lv, bj << lv);
                let (i1, j1) = (((bi + 1) << lv).min(nx), ((bj + 1) << lv).min(ny));
                for j in j0..j1 {
                    for i in i0..i1 {
                        let k = j * nx + i;
                        if !(self.w[k] > 0.0) {
                            continue;
                        }
                        let g = g_at(k);
                        if g > best || (g == best && k < arg) {
                            best = g;
                            arg = k;
                        }
                    }
                }
                continue;
            }
            // children at level lv - 1, pushed lowest bound first
            let cl = lv - 1;
            let level = &levels[cl];
            let mut kids = [(0u32, 0u32, f64::NEG_INFINITY); 4];
            let mut nk = 0;
            for dj in 0..2 {
                for di in 0..2 {
                    let (ci, cj) = (2 * bi + di, 2 * bj + dj);
                    if ci >= level.nx || cj >= level.ny {
                        continue;
                    }
                    let wmax = level.data[cj * level.nx + ci];
                    if wmax == f64::NEG_INFINITY {
                        continue;
                    }
                    let (i0, j0) = (ci << cl, cj << cl);
                    let i1 = (((ci + 1) << cl).min(nx)) - 1;
                    let j1 = (((cj + 1) << cl).min(ny)) - 1;
                    let ub = wmax - self.half_min_dist2(&qs, i0, i1, j0, j1) + k_const;
                    if ub + slack < best {
                        continue;
                    }
                    kids[nk] = (ci as u32, cj as u32, ub);
                    nk += 1;
                }
            }
            kids[..nk].sort_unstable_by(|a, b| a.2.total_cmp(&b.2));
            for &(ci, cj, ub) in &kids[..nk] {
                if sp < STACK {
                    stack[sp] = (cl as u8, ci, cj, ub);
                    sp += 1;
                }
            }
        }
        if arg == usize::MAX {
            return Err(GridError::EmptyFreeSpace {
                cells: self.grid.len(),
            });
        }
        Ok(arg)
    }
}
