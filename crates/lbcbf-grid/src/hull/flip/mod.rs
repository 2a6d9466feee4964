//! The upper hull of the lifted grid `(i, j, l_k)` as a triangle mesh over
//! **every** grid point, built by Lawson flips from the grid triangulation
//! and repaired locally after updates.
//!
//! # Why flips work here
//!
//! The lift of every grid point (dropped ones included) is
//! `l_q = W(q) - 1/2 q^T P q`, with `W = min{b, phi(dist_T)} - epsilon`
//! extended to the obstacles (`dist_T = 0` there). For both CLF families
//! `phi` is convex and non-decreasing with `phi(0) = phi'(0) = 0` and
//! `Hess(phi(dist_T)) <= T^T T <= P` away from kinks, and the minimum over
//! obstacles (and `b`) only adds concave kinks, so `q -> l_q` is the
//! restriction of a **concave** function of the plane (the margin map adds a
//! tiny strictly concave term, `MarginSettings::lift_regularization`, so the
//! stored floats are concave with a margin far above their rounding). The
//! lifted points are then in convex position, and Lawson's flip algorithm
//! (flip every reflex edge whose quadrilateral is convex) reaches the upper
//! hull from any triangulation of the grid rectangle: a locally concave
//! piecewise-linear surface over a convex domain through all points is their
//! upper hull.
//!
//! Nothing here trusts that argument: the reflex test is exact (a
//! floating-point filter, Shewchuk's `orient3d` when the filter cannot
//! decide), and if a reflex edge cannot be flipped or the flip budget runs
//! out the builder reports failure and the margin map falls back to
//! Quickhull (`quickhull.rs`). An empty stack with no skipped edge means every
//! edge is locally convex: the mesh is the exact upper hull of the stored
//! floats.
//!
//! After an update changes the lifts inside an index box, only the edges
//! near it are re-examined (the rest of the mesh is still locally convex),
//! so the repair costs what the change touches.

//!
//! # Layout and speed
//!
//! The mesh covers the smallest index rectangle holding every kept point
//! (plus one ring of dropped points), in two horizontal bands built in
//! parallel and then stitched: their shared row of boundary edges is linked
//! and flipped like any other edge. Vertices are grid indices; a vertex's
//! `(i, j)` is recomputed from its index. While every edge spans fewer than
//! `nx / 4` columns, two edges are opposite sides of a parallelogram exactly
//! when their index sums agree, and the reflex test is then one comparison
//! of lift sums (`l_p + l_r > l_a + l_b`).

mod build;
mod flips;
mod repair;
#[cfg(test)]
mod tests;
mod triangulate;

use super::walk::{VertexGraph, steepest_ascent};
use crate::index_box::IndexBox;

const NONE: u32 = u32::MAX;
/// Flips allowed per mesh vertex before the builder gives up (a safeguard:
/// the scenario worlds need under one).
const FLIP_BUDGET: usize = 50;
/// Neighbour slots per vertex (index offsets `u - v`, slot 0 holds the
/// count); a vertex of higher degree, or with an offset beyond `i16`, is
/// walked around its triangles instead (count `OVER`).
const SLOTS: usize = 15;
const OVER: i16 = -1;
/// Bands are built in parallel from this many mesh vertices on.
const PARALLEL_VERTICES: usize = 4096;

/// One triangle: vertices counter-clockwise in `(i, j)`, and the neighbour
/// across edge `(v[e], v[e + 1])` (`NONE` on the domain boundary).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Tri {
    v: [u32; 3],
    n: [u32; 3],
}

/// The mesh over the domain and the lifts of the whole grid (row-major).
///
/// Equality is geometric: the same domain, lifts and edges (triangle
/// numbering and work buffers do not count).
#[derive(Debug, Clone)]
pub(crate) struct FlipHull {
    nx: usize,
    dom: IndexBox,
    /// `(i, j, l)` of every grid point.
    pts: Vec<[f64; 3]>,
    tris: Vec<Tri>,
    /// One triangle incident to each grid point (`NONE` outside the domain).
    vt: Vec<u32>,
    /// Each grid point's mesh neighbours: `[count, offsets...]` (count
    /// `OVER`: walk the triangles instead). 32 bytes per point.
    adj: Vec<[i16; SLOTS + 1]>,
    /// Every edge spans fewer than `nx / 4` columns (the index-sum
    /// parallelogram test is valid).
    short_edges: bool,
    stack: Vec<(u32, u8)>,
    /// Per-triangle stamp of the last update that marked it, the current
    /// stamp, and the marked triangles (buffers of [`FlipHull::update`],
    /// allocated on the first update).
    seen: Vec<u32>,
    round: u32,
    marked: Vec<u32>,
}

/// Why a mesh could not be made locally convex (the caller falls back).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum FlipFailure {
    /// A reflex edge whose quadrilateral is not convex (a point below the
    /// hull of the others).
    Unflippable,
    /// More flips than the budget allows.
    Budget,
}

impl PartialEq for FlipHull {
    fn eq(&self, other: &Self) -> bool {
        self.nx == other.nx
            && self.dom == other.dom
            && self.pts.len() == other.pts.len()
            && self
                .pts
                .iter()
                .zip(&other.pts)
                .all(|(a, b)| a.map(f64::to_bits) == b.map(f64::to_bits))
            && self.edges() == other.edges()
    }
}

impl FlipHull {
    /// `(i, j, l)` of grid point `k`.
    #[inline]
    fn point(&self, k: u32) -> [f64; 3] {
        self.pts[k as usize]
    }

    /// The mesh's edges as sorted vertex pairs, sorted (allocates).
    pub(crate) fn edges(&self) -> Vec<(u32, u32)> {
        let mut e: Vec<(u32, u32)> = self
            .tris
            .iter()
            .flat_map(|t| [(t.v[0], t.v[1]), (t.v[1], t.v[2]), (t.v[2], t.v[0])])
            .map(|(a, b)| (a.min(b), a.max(b)))
            .collect();
        e.sort_unstable();
        e.dedup();
        e
    }

    /// The number of mesh vertices.
    pub(crate) fn points(&self) -> usize {
        (self.dom.i1 - self.dom.i0) * (self.dom.j1 - self.dom.j0)
    }

    /// The number of grid points (mesh vertices or not).
    pub(crate) fn grid_points(&self) -> usize {
        self.pts.len()
    }

    /// The domain.
    #[cfg(test)]
    pub(crate) fn domain(&self) -> IndexBox {
        self.dom
    }

    /// Whether grid index `k` is a mesh vertex.
    #[inline]
    pub(crate) fn has_vertex(&self, k: usize) -> bool {
        self.pts.get(k).is_some_and(|p| !p[0].is_nan())
    }

    /// The grid index maximising `l + i zx + j zy` over the mesh vertices
    /// (ties: smallest index) by steepest ascent along mesh edges from
    /// vertex `start` (clamped into the domain). Allocation-free.
    pub(crate) fn walk(&self, zx: f64, zy: f64, start: usize) -> usize {
        let v = if self.has_vertex(start) {
            start as u32
        } else {
            self.clamp(start)
        };
        steepest_ascent(self, zx, zy, v) as usize
    }

    /// The mesh vertex nearest to grid index `k` (same row and column,
    /// clamped into the domain).
    fn clamp(&self, k: usize) -> u32 {
        let k = k.min(self.pts.len() - 1);
        let (i, j) = (k % self.nx, k / self.nx);
        let i = i.clamp(self.dom.i0, self.dom.i1 - 1);
        let j = j.clamp(self.dom.j0, self.dom.j1 - 1);
        (j * self.nx + i) as u32
    }
}

/// The mesh's vertices are grid indices; the neighbours of a vertex are its
/// slots, or (more neighbours than slots) the triangles around it.
impl VertexGraph for FlipHull {
    #[inline]
    fn point(&self, v: u32) -> [f64; 3] {
        self.pts[v as usize]
    }

    #[inline]
    fn key(&self, v: u32) -> u32 {
        v
    }

    #[inline]
    fn neighbours(&self, v: u32, mut f: impl FnMut(u32)) {
        let slots = &self.adj[v as usize];
        if slots[0] != OVER {
            for &off in &slots[1..=slots[0] as usize] {
                f((v as i64 + off as i64) as u32);
            }
            return;
        }
        around(&self.tris, self.vt[v as usize], v, |t| {
            let tri = &self.tris[t as usize];
            let k = index_of(tri, v);
            f(tri.v[(k + 1) % 3]);
            f(tri.v[(k + 2) % 3]);
        });
    }
}

/// Calls `f` on every triangle around vertex `v`, starting at its triangle
/// `t0`: counter-clockwise until the ring closes, or, when it meets the
/// domain boundary, then clockwise from `t0` to the other boundary.
fn around(tris: &[Tri], t0: u32, v: u32, mut f: impl FnMut(u32)) {
    let mut t = t0;
    loop {
        f(t);
        let tri = &tris[t as usize];
        // across the edge (y, v) of (v, x, y)
        let next = tri.n[(index_of(tri, v) + 2) % 3];
        if next == t0 {
            return;
        }
        if next == NONE {
            break;
        }
        t = next;
    }
    let mut t = t0;
    loop {
        let tri = &tris[t as usize];
        // across the edge (v, x)
        let next = tri.n[index_of(tri, v)];
        if next == NONE {
            return;
        }
        t = next;
        f(t);
    }
}
/// The position of vertex `v` in triangle `tri`.
#[inline]
fn index_of(tri: &Tri, v: u32) -> usize {
    // branch-free (the position is unpredictable): v is exactly one vertex
    usize::from(tri.v[1] == v) | (usize::from(tri.v[2] == v) << 1)
}
