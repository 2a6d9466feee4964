//! Building the mesh: the grid triangulation, flipped to the upper hull in
//! one band, or in two bands in parallel that are then stitched.

use super::triangulate::grid_triangles;
use super::{FLIP_BUDGET, FlipFailure, FlipHull, NONE, OVER, PARALLEL_VERTICES, Tri, around};
use crate::index_box::IndexBox;

impl FlipHull {
    /// The upper hull of `(i, j, lift[j nx + i])` over the domain `dom`
    /// (every lift in it finite), or why flips could not reach it.
    pub(crate) fn build(lift: &[f64], nx: usize, dom: IndexBox) -> Result<Self, FlipFailure> {
        debug_assert!(dom.i1 >= dom.i0 + 2 && dom.j1 >= dom.j0 + 2 && dom.i1 <= nx);
        let rows = dom.j1 - dom.j0;
        let vertices = (dom.i1 - dom.i0) * rows;
        if vertices < PARALLEL_VERTICES || rows < 4 {
            let mut h = Self::band(lift, nx, dom);
            h.flip_initial()?;
            return Ok(h);
        }
        // two bands sharing the middle row, flipped in parallel, stitched
        let mid = dom.j0 + rows / 2;
        let lower = IndexBox { j1: mid + 1, ..dom };
        let upper = IndexBox { j0: mid, ..dom };
        let (a, b) = rayon::join(
            || {
                let mut h = Self::band(lift, nx, lower);
                h.flip_initial().map(|_| h)
            },
            || {
                let mut h = Self::band(lift, nx, upper);
                h.flip_initial().map(|_| h)
            },
        );
        let (mut h, b) = (a?, b?);
        h.stitch(b, mid, dom)?;
        Ok(h)
    }

    /// The unflipped grid triangulation of one band, with its incident
    /// triangles and neighbour slots (which the flips keep current).
    pub(super) fn band(lift: &[f64], nx: usize, dom: IndexBox) -> Self {
        let (tris, stack) = grid_triangles(lift, nx, dom);
        // NaN marks the points outside the domain
        let mut pts = vec![[f64::NAN; 3]; lift.len()];
        for j in dom.j0..dom.j1 {
            for i in dom.i0..dom.i1 {
                pts[j * nx + i] = [i as f64, j as f64, lift[j * nx + i]];
            }
        }
        let mut h = Self {
            nx,
            dom,
            pts,
            tris,
            vt: Vec::new(),
            adj: Vec::new(),
            // the grid's edges span one column: short while nx / 4 > 1
            short_edges: nx >= 8,
            stack,
            seen: Vec::new(),
            round: 0,
            marked: Vec::new(),
        };
        h.fill_vt();
        h
    }

    /// Flips from the edges the streaming pre-check left open (the stack).
    pub(super) fn flip_initial(&mut self) -> Result<(), FlipFailure> {
        let budget = FLIP_BUDGET * (self.dom.i1 - self.dom.i0) * (self.dom.j1 - self.dom.j0);
        self.flip_all(budget).map(|_| ())
    }

    /// Appends `upper` (the band above `self`, sharing row `mid`), links
    /// the shared boundary edges and flips from them.
    pub(super) fn stitch(
        &mut self,
        upper: Self,
        mid: usize,
        dom: IndexBox,
    ) -> Result<(), FlipFailure> {
        let (nx, off) = (self.nx, self.tris.len() as u32);
        let width = dom.i1 - dom.i0 - 1;
        // the boundary edge on row `mid` starting at column i, per band,
        // found around the row's vertices
        let mut low = vec![(NONE, 0u8); width];
        let mut up = vec![(NONE, 0u8); width];
        let on_row = |v: u32| (mid * nx..(mid + 1) * nx).contains(&(v as usize));
        for i in dom.i0..dom.i1 {
            let v = (mid * nx + i) as u32;
            for (band, seam, shift) in [(&*self, &mut low, 0), (&upper, &mut up, off)] {
                around(&band.tris, band.vt[v as usize], v, |t| {
                    let tri = &band.tris[t as usize];
                    for e in 0..3 {
                        let (a, b) = (tri.v[e], tri.v[(e + 1) % 3]);
                        if tri.n[e] == NONE && on_row(a) && on_row(b) {
                            // the lower band's top side runs right to left
                            let left = a.min(b) as usize % nx - dom.i0;
                            seam[left] = (t + shift, e as u8);
                        }
                    }
                });
            }
        }
        self.tris.extend(upper.tris.iter().map(|tri| Tri {
            v: tri.v,
            n: tri.n.map(|n| if n == NONE { NONE } else { n + off }),
        }));
        self.short_edges &= upper.short_edges;
        let rows = (mid + 1) * nx..dom.j1 * nx;
        self.pts[rows.clone()].copy_from_slice(&upper.pts[rows.clone()]);
        self.adj[rows.clone()].copy_from_slice(&upper.adj[rows.clone()]);
        for k in rows {
            self.vt[k] = upper.vt[k].checked_add(off).unwrap_or(NONE);
        }
        // the shared row: the union of both bands' neighbours
        for k in mid * nx + dom.i0..mid * nx + dom.i1 {
            let theirs = upper.adj[k];
            if theirs[0] == OVER {
                self.adj[k][0] = OVER;
                continue;
            }
            for &o in &theirs[1..=theirs[0] as usize] {
                let u = (k as i64 + o as i64) as u32;
                let mine = &self.adj[k];
                if mine[0] != OVER && !mine[1..=mine[0] as usize].contains(&o) {
                    self.add_neighbour(k as u32, u);
                }
            }
        }
        self.dom = dom;
        for (&(t, e), &(u, f)) in low.iter().zip(&up) {
            if t == NONE || u == NONE {
                return Err(FlipFailure::Unflippable);
            }
            self.tris[t as usize].n[e as usize] = u;
            self.tris[u as usize].n[f as usize] = t;
        }
        let mut budget = FLIP_BUDGET * (dom.i1 - dom.i0) * (dom.j1 - dom.j0);
        for &(t, e) in &low {
            self.stack.push((t, e));
            budget -= self.flip_all(budget)?;
        }
        Ok(())
    }
}
