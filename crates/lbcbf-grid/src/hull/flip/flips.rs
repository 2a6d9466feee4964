//! Lawson flips and the neighbour slots they keep current: an edge is
//! flipped while it is reflex and its quadrilateral convex.

use super::{FlipFailure, FlipHull, NONE, OVER, SLOTS, Tri, index_of};
use crate::hull::predicates::{above, orient2, parallelogram_reflex};

impl FlipHull {
    /// One incident triangle and the neighbour slots of every vertex.
    pub(super) fn fill_vt(&mut self) {
        let n = self.pts.len();
        self.vt = vec![NONE; n];
        self.adj = vec![[0; SLOTS + 1]; n];
        for t in 0..self.tris.len() {
            let tri = self.tris[t];
            for e in 0..3 {
                self.vt[tri.v[e] as usize] = t as u32;
                let g = tri.n[e];
                if g == NONE || (t as u32) < g {
                    let (a, b) = (tri.v[e], tri.v[(e + 1) % 3]);
                    self.add_neighbour(a, b);
                    self.add_neighbour(b, a);
                }
            }
        }
    }

    #[inline]
    pub(super) fn add_neighbour(&mut self, v: u32, u: u32) {
        let slots = &mut self.adj[v as usize];
        let d = slots[0];
        let off = i16::try_from(u as i64 - v as i64);
        match off {
            Ok(off) if d != OVER && (d as usize) < SLOTS => {
                slots[d as usize + 1] = off;
                slots[0] = d + 1;
            }
            _ => slots[0] = OVER,
        }
    }

    #[inline]
    pub(super) fn remove_neighbour(&mut self, v: u32, u: u32) {
        let slots = &mut self.adj[v as usize];
        let d = slots[0];
        if d == OVER {
            return;
        }
        let off = (u as i64 - v as i64) as i16;
        if let Some(x) = slots[1..=d as usize].iter().position(|&w| w == off) {
            slots[x + 1] = slots[d as usize];
            slots[0] = d - 1;
        }
    }

    /// Whether edge `e` of triangle `t` is reflex, and the position of the
    /// shared edge's start in the neighbour.
    #[inline]
    pub(super) fn is_reflex(&self, t: usize, e: usize) -> (bool, usize) {
        let tri = &self.tris[t];
        let u = &self.tris[tri.n[e] as usize];
        let [a, b, p] = [tri.v[e], tri.v[(e + 1) % 3], tri.v[(e + 2) % 3]];
        let f = index_of(u, b);
        let r = u.v[(f + 2) % 3];
        if self.short_edges && a as u64 + b as u64 == p as u64 + r as u64 {
            let l = |k: u32| self.pts[k as usize][2];
            if let Some(x) = parallelogram_reflex(l(a), l(b), l(p), l(r)) {
                return (x, f);
            }
        } else if self.short_edges {
            // b (or a) the midpoint of p r: the plane of (a, b, p) at r is
            // 2 l_b - l_p along the line p b r
            let (a2, b2, pr) = (2 * a as u64, 2 * b as u64, p as u64 + r as u64);
            if pr == b2 || pr == a2 {
                let l = |k: u32| self.pts[k as usize][2];
                let m = if pr == b2 { b } else { a };
                if let Some(x) = parallelogram_reflex(l(m), l(m), l(p), l(r)) {
                    return (x, f);
                }
            }
        }
        let (pa, pb, pp, pr) = (self.point(a), self.point(b), self.point(p), self.point(r));
        (above(&pa, &pb, &pp, &pr), f)
    }

    /// Runs Lawson flips until the stack is empty; returns the number of
    /// flips (at most `budget`).
    pub(super) fn flip_all(&mut self, budget: usize) -> Result<usize, FlipFailure> {
        let mut flips = 0usize;
        while let Some((t, e)) = self.stack.pop() {
            let (t, e) = (t as usize, e as usize);
            let u = self.tris[t].n[e];
            if u == NONE {
                continue;
            }
            let (reflex, f) = self.is_reflex(t, e);
            if !reflex {
                continue;
            }
            let u = u as usize;
            let (tt, tu) = (self.tris[t], self.tris[u]);
            let [a, b, p] = [tt.v[e], tt.v[(e + 1) % 3], tt.v[(e + 2) % 3]];
            let r = tu.v[(f + 2) % 3];
            let (pa, pb, pp, pr) = (self.point(a), self.point(b), self.point(p), self.point(r));
            if !(orient2(&pa, &pr, &pp) > 0.0 && orient2(&pr, &pb, &pp) > 0.0) {
                self.stack.clear();
                return Err(FlipFailure::Unflippable);
            }
            flips += 1;
            if flips > budget {
                self.stack.clear();
                return Err(FlipFailure::Budget);
            }
            if (pr[0] - pp[0]).abs() * 4.0 >= self.nx as f64 {
                self.short_edges = false;
            }
            // t = (a, b, p), u = (b, a, r)  ->  t = (a, r, p), u = (r, b, p)
            let n_bp = tt.n[(e + 1) % 3];
            let n_pa = tt.n[(e + 2) % 3];
            let n_ar = tu.n[(f + 1) % 3];
            let n_rb = tu.n[(f + 2) % 3];
            self.tris[t] = Tri {
                v: [a, r, p],
                n: [n_ar, u as u32, n_pa],
            };
            self.tris[u] = Tri {
                v: [r, b, p],
                n: [n_rb, n_bp, t as u32],
            };
            self.relink(n_ar, u as u32, t as u32);
            self.relink(n_bp, t as u32, u as u32);
            if !self.adj.is_empty() {
                self.remove_neighbour(a, b);
                self.remove_neighbour(b, a);
                self.add_neighbour(r, p);
                self.add_neighbour(p, r);
            }
            if let Some(vt) = self.vt.get_mut(a as usize) {
                *vt = t as u32;
            }
            if let Some(vt) = self.vt.get_mut(b as usize) {
                *vt = u as u32;
            }
            if let Some(vt) = self.vt.get_mut(p as usize) {
                *vt = t as u32;
            }
            if let Some(vt) = self.vt.get_mut(r as usize) {
                *vt = u as u32;
            }
            self.stack.push((t as u32, 0));
            self.stack.push((t as u32, 2));
            self.stack.push((u as u32, 0));
            self.stack.push((u as u32, 1));
        }
        Ok(flips)
    }

    /// In triangle `g`, the neighbour pointer `old` becomes `new`.
    #[inline]
    pub(super) fn relink(&mut self, g: u32, old: u32, new: u32) {
        if g == NONE {
            return;
        }
        for x in &mut self.tris[g as usize].n {
            if *x == old {
                *x = new;
            }
        }
    }
}
