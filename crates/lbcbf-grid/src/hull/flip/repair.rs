//! The local repair after an update: only the edges around changed lifts
//! are examined, so it costs what the change touches.

use super::{FLIP_BUDGET, FlipFailure, FlipHull, NONE, around};
use crate::index_box::IndexBox;

impl FlipHull {
    /// Sets the lifts of the index box `bx` (from `lift`, the whole grid's)
    /// and restores local convexity: every edge whose quadrilateral has a
    /// changed vertex (an edge of a triangle around that vertex) is examined
    /// once, then flipped as in [`FlipHull::build`]. Returns the number of
    /// flips. A kept point (`w > 0`) outside the domain, or a non-finite
    /// lift, is a failure (the caller rebuilds).
    pub(crate) fn update(
        &mut self,
        lift: &[f64],
        w: &[f64],
        bx: IndexBox,
    ) -> Result<usize, FlipFailure> {
        let IndexBox { i0, i1, j0, j1 } = bx;
        let nx = self.nx;
        if self.seen.len() != self.tris.len() {
            self.seen = vec![0; self.tris.len()];
        }
        self.round = self.round.wrapping_add(1);
        if self.round == 0 {
            self.seen.fill(0);
            self.round = 1;
        }
        self.marked.clear();
        for j in j0..j1.min(lift.len() / nx) {
            for i in i0..i1.min(nx) {
                let k = j * nx + i;
                if !self.dom.contains(i, j) {
                    if w[k] > 0.0 {
                        return Err(FlipFailure::Unflippable);
                    }
                    continue;
                }
                if self.pts[k][2] != lift[k] {
                    if !lift[k].is_finite() {
                        return Err(FlipFailure::Unflippable);
                    }
                    self.pts[k][2] = lift[k];
                    self.mark_ring(k as u32);
                }
            }
        }
        for m in 0..self.marked.len() {
            let t = self.marked[m];
            for e in 0..3u8 {
                let u = self.tris[t as usize].n[e as usize];
                // an edge between two marked triangles once (from the smaller)
                if u != NONE && !(self.seen[u as usize] == self.round && u < t) {
                    self.stack.push((t, e));
                }
            }
        }
        let budget = FLIP_BUDGET * (self.marked.len() + 64);
        self.flip_all(budget)
    }

    /// Marks the triangles around vertex `v` (those not yet marked).
    pub(super) fn mark_ring(&mut self, v: u32) {
        let (seen, marked, round) = (&mut self.seen, &mut self.marked, self.round);
        around(&self.tris, self.vt[v as usize], v, |t| {
            if seen[t as usize] != round {
                seen[t as usize] = round;
                marked.push(t);
            }
        });
    }
}
