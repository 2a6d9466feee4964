//! The hull the argmax walks on: the flip mesh over the whole 2-D grid
//! (`flip/`), or Quickhull's vertex graph over the kept points
//! (`quickhull.rs`: 1-D grids, and the fallback when flips cannot finish).

use super::flip::FlipHull;
use super::quickhull::UpperHull;
use crate::grid::Grid;
use crate::index_box::IndexBox;

/// Which hull [`crate::MarginMap::argmax`] walks on
/// ([`crate::MarginMap::hull_kind`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HullKind {
    /// A triangle mesh over every grid point of the kept points' bounding
    /// rectangle (dropped points included), built by Lawson flips and
    /// repaired locally after obstacle changes: 2-D grids.
    FlipMesh,
    /// Quickhull's vertex graph over the kept points, rebuilt after every
    /// change: 1-D grids, and the fallback when the flips cannot finish.
    Quickhull,
}

/// The upper hull of the lifted grid points, in one of two forms.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum HullIndex {
    /// The hull of **every** grid point's lift (dropped points included),
    /// repaired locally after updates. A walk can end at a dropped point;
    /// the caller then runs the branch and bound.
    Flip(FlipHull),
    /// The hull of the kept points only, rebuilt after every update.
    Quick(UpperHull),
}

impl HullIndex {
    /// The flip mesh for 2-D grids with finite lifts, else (or when the
    /// flips fail) Quickhull over the kept points (`w > 0`). `None` without
    /// kept points.
    pub(crate) fn build(lift: &[f64], w: &[f64], grid: &Grid) -> Option<Self> {
        let (nx, ny) = (grid.nx(), grid.ny());
        if grid.n_q() == 2
            && let Some(dom) = kept_domain(w, nx, ny)
            && (dom.j0..dom.j1).all(|j| {
                lift[j * nx + dom.i0..j * nx + dom.i1]
                    .iter()
                    .all(|l| l.is_finite())
            })
            && let Ok(h) = FlipHull::build(lift, nx, dom)
        {
            return Some(Self::Flip(h));
        }
        let c: Vec<f64> = lift
            .iter()
            .zip(w)
            .map(|(&l, &w)| if w > 0.0 { l } else { f64::NEG_INFINITY })
            .collect();
        UpperHull::build(&c, nx).map(Self::Quick)
    }

    /// Takes the new lifts (and margins `w`) of the index box `bx`; `false` when the hull must
    /// be rebuilt instead (Quickhull, or failed flips).
    pub(crate) fn update(&mut self, lift: &[f64], w: &[f64], bx: IndexBox) -> bool {
        match self {
            Self::Flip(h) => h.update(lift, w, bx).is_ok(),
            Self::Quick(_) => false,
        }
    }

    /// Which form.
    pub(crate) fn kind(&self) -> HullKind {
        match self {
            Self::Flip(_) => HullKind::FlipMesh,
            Self::Quick(_) => HullKind::Quickhull,
        }
    }

    /// The number of points the walk moves on (all grid points for the
    /// flip mesh, the hull's vertices for Quickhull).
    pub(crate) fn vertices(&self) -> usize {
        match self {
            Self::Flip(h) => h.points(),
            Self::Quick(h) => h.vertices(),
        }
    }

    /// Whether grid index `k` is a point the walk can start from.
    #[inline]
    pub(crate) fn has_vertex(&self, k: usize) -> bool {
        match self {
            // the walk clamps a start outside the mesh itself
            Self::Flip(h) => k < h.grid_points(),
            Self::Quick(h) => h.vertex_of(k).is_some(),
        }
    }

    /// The grid index maximising `l + i zx + j zy` over the hull's points
    /// (ties: smallest index), walking from the grid index `start` (any
    /// index; a non-vertex falls back to `fallback`, then to the hull's own
    /// start). Allocation-free.
    #[inline]
    pub(crate) fn walk(
        &self,
        zx: f64,
        zy: f64,
        start: Option<usize>,
        fallback: Option<usize>,
    ) -> usize {
        match self {
            Self::Flip(h) => h.walk(zx, zy, start.or(fallback).unwrap_or(0)),
            Self::Quick(h) => {
                let v = start
                    .and_then(|k| h.vertex_of(k))
                    .or_else(|| fallback.and_then(|k| h.vertex_of(k)));
                h.walk(zx, zy, v)
            }
        }
    }
}

/// The smallest index rectangle holding every kept point (`w > 0`), grown
/// by one point on each side (clamped to the grid) and to at least `2 x 2`.
/// `None` without kept points or on a grid narrower than 2.
fn kept_domain(w: &[f64], nx: usize, ny: usize) -> Option<IndexBox> {
    if nx < 2 || ny < 2 {
        return None;
    }
    let (mut i0, mut i1, mut j0, mut j1) = (nx, 0, ny, 0);
    for (j, row) in w.chunks(nx).enumerate() {
        let Some(a) = row.iter().position(|&v| v > 0.0) else {
            continue;
        };
        let b = row.iter().rposition(|&v| v > 0.0).unwrap_or(a);
        i0 = i0.min(a);
        i1 = i1.max(b + 1);
        j0 = j0.min(j);
        j1 = j1.max(j + 1);
    }
    if i0 >= i1 {
        return None;
    }
    let grow = |lo: usize, hi: usize, n: usize| {
        let (mut lo, mut hi) = (lo.saturating_sub(1), (hi + 1).min(n));
        if hi - lo < 2 {
            if hi < n {
                hi += 1;
            } else {
                lo -= 1;
            }
        }
        (lo, hi)
    };
    let (i0, i1) = grow(i0, i1, nx);
    let (j0, j1) = grow(j0, j1, ny);
    Some(IndexBox { i0, i1, j0, j1 })
}
