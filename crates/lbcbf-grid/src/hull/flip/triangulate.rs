//! The initial mesh: the grid triangulation of the domain, each square
//! split along its higher diagonal, and the edges a streaming pre-check
//! could not clear.

use super::{NONE, Tri};
use crate::hull::predicates::parallelogram_reflex;
use crate::index_box::IndexBox;

/// The triangles of the grid triangulation of `dom` (squares split along
/// the higher diagonal), with their neighbours; triangle ids start at 0.
/// Also returns the edges the streaming pre-check could not clear (reflex,
/// or too close to call in floating point): the only ones the flips must
/// start from, since every other edge is locally convex.
pub(super) fn grid_triangles(lift: &[f64], nx: usize, dom: IndexBox) -> (Vec<Tri>, Vec<(u32, u8)>) {
    let (sx, sy) = (dom.i1 - dom.i0 - 1, dom.j1 - dom.j0 - 1);
    let mut tris = Vec::with_capacity(2 * sx * sy);
    let mut diag_ac = Vec::with_capacity(sx * sy);
    // square s holds triangles 2s and 2s + 1, the diagonal is edge 2 of both:
    //   a-c: [a, b, c], [c, d, a]    b-d: [d, a, b], [b, c, d]
    for j in dom.j0..dom.j1 - 1 {
        for i in dom.i0..dom.i1 - 1 {
            let a = j * nx + i;
            let (b, c, d) = (a + 1, a + 1 + nx, a + nx);
            let ac = lift[a] + lift[c] >= lift[b] + lift[d];
            diag_ac.push(ac);
            let s = tris.len() as u32;
            let (a, b, c, d) = (a as u32, b as u32, c as u32, d as u32);
            let (v0, v1) = if ac {
                ([a, b, c], [c, d, a])
            } else {
                ([d, a, b], [b, c, d])
            };
            tris.push(Tri {
                v: v0,
                n: [NONE, NONE, s + 1],
            });
            tris.push(Tri {
                v: v1,
                n: [NONE, NONE, s],
            });
        }
    }
    // (triangle, edge) of the bottom, right, top, left sides of square s
    let side = |s: usize, k: usize| -> (usize, usize) {
        let (t0, t1) = (2 * s, 2 * s + 1);
        match (diag_ac[s], k) {
            (true, 0) => (t0, 0),
            (true, 1) => (t0, 1),
            (true, 2) => (t1, 0),
            (true, _) => (t1, 1),
            (false, 0) => (t0, 1),
            (false, 1) => (t1, 0),
            (false, 2) => (t1, 1),
            (false, _) => (t0, 0),
        }
    };
    // whether the edge (e0, e1) with apexes p and r may be reflex: the
    // quadrilateral is a parallelogram or has e0 or e1 as the midpoint of pr
    // (index sums identify the shape only when the grid is wide enough:
    // offsets of at most 2 columns, `nx >= 8`)
    let open = |e0: usize, e1: usize, p: usize, r: usize| -> bool {
        if nx < 8 {
            return true;
        }
        let (m0, m1) = if p + r == e0 + e1 {
            (e0, e1)
        } else if p + r == 2 * e0 {
            (e0, e0)
        } else {
            (e1, e1)
        };
        parallelogram_reflex(lift[m0], lift[m1], lift[p], lift[r]) != Some(false)
    };
    let mut candidates = Vec::new();
    for sj in 0..sy {
        for si in 0..sx {
            let s = sj * sx + si;
            let a = (dom.j0 + sj) * nx + dom.i0 + si;
            let (b, c, d) = (a + 1, a + 1 + nx, a + nx);
            let ac = diag_ac[s];
            // the diagonal: reflex only if the choice above was wrong
            let diag_open = if ac {
                open(a, c, b, d)
            } else {
                open(b, d, a, c)
            };
            if diag_open {
                candidates.push((2 * s as u32, 2));
            }
            if si + 1 < sx {
                let (t, e) = side(s, 1);
                let (u, f) = side(s + 1, 3);
                tris[t].n[e] = u as u32;
                tris[u].n[f] = t as u32;
                // right side (b, c): apex a or d here, c + 1 or b + 1 there
                let p = if ac { a } else { d };
                let r = if diag_ac[s + 1] { c + 1 } else { b + 1 };
                if open(b, c, p, r) {
                    candidates.push((t as u32, e as u8));
                }
            }
            if sj + 1 < sy {
                let (t, e) = side(s, 2);
                let (u, f) = side(s + sx, 0);
                tris[t].n[e] = u as u32;
                tris[u].n[f] = t as u32;
                // top side (c, d): apex a or b here, c + nx or d + nx above
                let p = if ac { a } else { b };
                let r = if diag_ac[s + sx] { c + nx } else { d + nx };
                if open(c, d, p, r) {
                    candidates.push((t as u32, e as u8));
                }
            }
        }
    }
    (tris, candidates)
}
