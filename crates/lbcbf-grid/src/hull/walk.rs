//! The one walk: steepest ascent on a hull's vertex graph.
//!
//! On the upper hull of the lifted points, `U(q) + q . z` (`U` the hull's
//! height) is concave and piecewise linear, so a vertex that no neighbour
//! beats is the global maximum of `l + i zx + j zy`: the ascent along hull
//! edges is exact, from any start. Ties go to the smallest grid index (the
//! walk moves to an equal neighbour with a smaller one), so the walk ends
//! at the smallest index of a tied face.

/// A hull's vertex graph, as the walk sees it.
pub(crate) trait VertexGraph {
    /// `(i, j, l)` of vertex `v`.
    fn point(&self, v: u32) -> [f64; 3];
    /// The grid index of vertex `v` (ties go to the smaller).
    fn key(&self, v: u32) -> u32;
    /// Calls `f` on every neighbour of vertex `v` (a neighbour may come
    /// twice).
    fn neighbours(&self, v: u32, f: impl FnMut(u32));
}

/// The vertex maximising `l + i zx + j zy` (ties: smallest key), by
/// steepest ascent from vertex `start`. Allocation-free.
#[inline]
pub(crate) fn steepest_ascent<G: VertexGraph>(graph: &G, zx: f64, zy: f64, start: u32) -> u32 {
    let value = |v: u32| {
        let p = graph.point(v);
        p[2] + p[0] * zx + p[1] * zy
    };
    let mut v = start;
    let mut gv = value(v);
    loop {
        let (mut best, mut gb) = (v, gv);
        graph.neighbours(v, |u| {
            let gu = value(u);
            if gu > gb || (gu == gb && graph.key(u) < graph.key(best)) {
                best = u;
                gb = gu;
            }
        });
        if best == v {
            return v;
        }
        v = best;
        gv = gb;
    }
}
