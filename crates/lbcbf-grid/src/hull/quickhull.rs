//! Quickhull's upper hull of the kept points' lifts `(i, j, c_k)`, as a
//! vertex graph the walk runs on (1-D grids, and the fallback when the flip
//! mesh cannot finish).
//!
//! The hull is built with Shewchuk's adaptive exact predicates (`robust`),
//! so it is the exact hull of the stored floating-point points: no
//! tolerance, no missed vertex. Coordinates are the integer grid indices
//! `(i, j)` (an affine image of `q`, which keeps the upper hull) and `c_k`.
//! One-dimensional grids use the upper chain (monotone chain, `orient2d`).
//! Points below the hull can never be the strict maximum.

use robust::{Coord, orient2d, orient3d};

use super::predicates::c3;
use super::walk::{VertexGraph, steepest_ascent};

const NONE: u32 = u32::MAX;

/// The upper hull's vertex graph (CSR adjacency) over the kept grid points.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct UpperHull {
    /// `(i, j, c)` per hull vertex.
    pts: Vec<[f64; 3]>,
    /// The grid index of each hull vertex.
    key: Vec<u32>,
    /// CSR offsets into `adj` (`len = vertices + 1`).
    adj_start: Vec<u32>,
    adj: Vec<u32>,
    /// Grid index -> hull vertex (`NONE` below the hull or dropped).
    vertex_of: Vec<u32>,
    /// The vertex with the largest `c` (the start without a usable hint).
    start: u32,
}

#[derive(Debug, Clone)]
struct Face {
    v: [u32; 3],
    /// Neighbour across edge `(v[e], v[e + 1])`.
    nb: [u32; 3],
    alive: bool,
    outside: Vec<u32>,
    far: u32,
    far_d: f64,
    /// `(b - a) x (c - a)` in floating point and its magnitude bound.
    n: [f64; 3],
    nabs: [f64; 3],
}

impl Face {
    fn new(pts: &[[f64; 3]], v: [u32; 3]) -> Self {
        let [a, b, c] = v.map(|i| pts[i as usize]);
        let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let w = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let n = [
            u[1] * w[2] - u[2] * w[1],
            u[2] * w[0] - u[0] * w[2],
            u[0] * w[1] - u[1] * w[0],
        ];
        let nabs = [
            (u[1] * w[2]).abs() + (u[2] * w[1]).abs(),
            (u[2] * w[0]).abs() + (u[0] * w[2]).abs(),
            (u[0] * w[1]).abs() + (u[1] * w[0]).abs(),
        ];
        Self {
            v,
            nb: [NONE; 3],
            alive: true,
            outside: Vec::new(),
            far: NONE,
            far_d: 0.0,
            n,
            nabs,
        }
    }

    /// `> 0` exactly when `p` is strictly outside (sign exact): the
    /// floating-point `n . (p - a)` when its error bound (`8 eps` of the
    /// magnitudes, taken 4x) decides the sign, else the exact predicate.
    #[inline]
    fn height(&self, pts: &[[f64; 3]], p: u32) -> f64 {
        let a = &pts[self.v[0] as usize];
        let q = &pts[p as usize];
        let dp = [q[0] - a[0], q[1] - a[1], q[2] - a[2]];
        let d = self.n[0] * dp[0] + self.n[1] * dp[1] + self.n[2] * dp[2];
        let err = 32.0
            * f64::EPSILON
            * (self.nabs[0] * dp[0].abs()
                + self.nabs[1] * dp[1].abs()
                + self.nabs[2] * dp[2].abs());
        if d.abs() > err {
            d
        } else {
            height(pts, &self.v, p)
        }
    }
}

/// `> 0` when `p` is strictly outside the face `(a, b, c)` (counter-clockwise
/// seen from outside); proportional to the distance from its plane.
#[inline]
fn height(pts: &[[f64; 3]], v: &[u32; 3], p: u32) -> f64 {
    -orient3d(
        c3(&pts[v[0] as usize]),
        c3(&pts[v[1] as usize]),
        c3(&pts[v[2] as usize]),
        c3(&pts[p as usize]),
    )
}

impl UpperHull {
    /// The hull of the points `(i, j, c[j nx + i])` with finite `c` on an
    /// grid of `nx` columns. `None` when there is no point.
    pub(crate) fn build(c: &[f64], nx: usize) -> Option<Self> {
        let mut key = Vec::new();
        let mut pts = Vec::new();
        for (k, &ck) in c.iter().enumerate() {
            if ck > f64::NEG_INFINITY {
                key.push(k as u32);
                pts.push([(k % nx) as f64, (k / nx) as f64, ck]);
            }
        }
        if pts.is_empty() {
            return None;
        }
        let edges = match collinear_xy(&pts) {
            Some(dir) => upper_chain(&pts, dir),
            None => quickhull_upper_edges(&pts).unwrap_or_else(|| hull_cycle_xy(&pts)),
        };
        let hull = Self::from_edges(pts, key, c.len(), edges);
        // no edge among several points (a degenerate lift the builders could
        // not close): no walk; the caller's branch and bound answers
        (!hull.pts.is_empty()).then_some(hull)
    }

    fn from_edges(pts: Vec<[f64; 3]>, key: Vec<u32>, cells: usize, edges: Vec<(u32, u32)>) -> Self {
        // `edges` has no duplicates (each builder emits an edge once)
        // keep only points that are hull vertices (an endpoint of an edge),
        // or the single point
        let n = pts.len();
        let mut deg = vec![0u32; n];
        for &(a, b) in &edges {
            deg[a as usize] += 1;
            deg[b as usize] += 1;
        }
        let mut new_id = vec![NONE; n];
        let mut vpts = Vec::new();
        let mut vkey = Vec::new();
        for v in 0..n {
            if deg[v] > 0 || n == 1 {
                new_id[v] = vpts.len() as u32;
                vpts.push(pts[v]);
                vkey.push(key[v]);
            }
        }
        let m = vpts.len();
        let mut adj_start = vec![0u32; m + 1];
        for &(a, b) in &edges {
            adj_start[new_id[a as usize] as usize + 1] += 1;
            adj_start[new_id[b as usize] as usize + 1] += 1;
        }
        for v in 0..m {
            adj_start[v + 1] += adj_start[v];
        }
        let mut fill = adj_start.clone();
        let mut adj = vec![0u32; adj_start[m] as usize];
        for &(a, b) in &edges {
            let (a, b) = (new_id[a as usize], new_id[b as usize]);
            adj[fill[a as usize] as usize] = b;
            fill[a as usize] += 1;
            adj[fill[b as usize] as usize] = a;
            fill[b as usize] += 1;
        }
        let mut vertex_of = vec![NONE; cells];
        for (v, &k) in vkey.iter().enumerate() {
            vertex_of[k as usize] = v as u32;
        }
        let start = (0..m)
            .max_by(|&a, &b| vpts[a][2].total_cmp(&vpts[b][2]))
            .unwrap_or(0) as u32;
        Self {
            pts: vpts,
            key: vkey,
            adj_start,
            adj,
            vertex_of,
            start,
        }
    }

    /// The number of hull vertices.
    pub(crate) fn vertices(&self) -> usize {
        self.pts.len()
    }

    /// The hull vertex of grid point `k`, if it is one.
    #[inline]
    pub(crate) fn vertex_of(&self, k: usize) -> Option<u32> {
        match self.vertex_of.get(k) {
            Some(&v) if v != NONE => Some(v),
            _ => None,
        }
    }

    /// The grid index maximising `c + i zx + j zy` (ties: smallest index),
    /// by steepest ascent from the hull vertex `start` (or the hull's highest
    /// vertex). Allocation-free.
    #[inline]
    pub(crate) fn walk(&self, zx: f64, zy: f64, start: Option<u32>) -> usize {
        let v = steepest_ascent(self, zx, zy, start.unwrap_or(self.start));
        self.key[v as usize] as usize
    }
}

/// The hull's vertices are numbered densely; their neighbours are the CSR
/// rows.
impl VertexGraph for UpperHull {
    #[inline]
    fn point(&self, v: u32) -> [f64; 3] {
        self.pts[v as usize]
    }

    #[inline]
    fn key(&self, v: u32) -> u32 {
        self.key[v as usize]
    }

    #[inline]
    fn neighbours(&self, v: u32, mut f: impl FnMut(u32)) {
        let (a, b) = (
            self.adj_start[v as usize] as usize,
            self.adj_start[v as usize + 1] as usize,
        );
        for &u in &self.adj[a..b] {
            f(u);
        }
    }
}

/// `Some(direction)` when all points lie on one line of the grid plane
/// (the difference of two of them: exact for integer coordinates).
fn collinear_xy(pts: &[[f64; 3]]) -> Option<[f64; 2]> {
    let xy = |p: &[f64; 3]| Coord { x: p[0], y: p[1] };
    let a = &pts[0];
    let Some(b) = pts.iter().find(|p| p[0] != a[0] || p[1] != a[1]) else {
        return Some([1.0, 0.0]);
    };
    pts.iter()
        .all(|p| orient2d(xy(a), xy(b), xy(p)) == 0.0)
        .then_some([b[0] - a[0], b[1] - a[1]])
}

/// The edges of the upper chain of points on one line of direction `dir`:
/// the upper hull of `(t, c)` with `t = p . dir`.
fn upper_chain(pts: &[[f64; 3]], dir: [f64; 2]) -> Vec<(u32, u32)> {
    let t = |v: u32| pts[v as usize][0] * dir[0] + pts[v as usize][1] * dir[1];
    let mut order: Vec<u32> = (0..pts.len() as u32).collect();
    order.sort_by(|&a, &b| t(a).total_cmp(&t(b)));
    let p2 = |v: u32| Coord {
        x: t(v),
        y: pts[v as usize][2],
    };
    let mut chain: Vec<u32> = Vec::with_capacity(pts.len());
    for &v in &order {
        // left to right, the upper chain turns clockwise: drop non-right turns
        while chain.len() >= 2
            && orient2d(
                p2(chain[chain.len() - 2]),
                p2(chain[chain.len() - 1]),
                p2(v),
            ) >= 0.0
        {
            chain.pop();
        }
        chain.push(v);
    }
    chain.windows(2).map(|w| (w[0], w[1])).collect()
}

/// All lifted points in one (non-vertical) plane: the maximiser is a vertex
/// of the grid points' convex hull; its boundary cycle (monotone chain).
fn hull_cycle_xy(pts: &[[f64; 3]]) -> Vec<(u32, u32)> {
    let xy = |v: u32| Coord {
        x: pts[v as usize][0],
        y: pts[v as usize][1],
    };
    let mut order: Vec<u32> = (0..pts.len() as u32).collect();
    order.sort_by(|&a, &b| {
        let (p, q) = (&pts[a as usize], &pts[b as usize]);
        p[0].total_cmp(&q[0]).then(p[1].total_cmp(&q[1]))
    });
    let mut hull: Vec<u32> = Vec::with_capacity(2 * pts.len());
    for pass in 0..2 {
        let base = hull.len();
        let iter: Box<dyn Iterator<Item = &u32>> = if pass == 0 {
            Box::new(order.iter())
        } else {
            Box::new(order.iter().rev())
        };
        for &v in iter {
            while hull.len() >= base + 2
                && orient2d(xy(hull[hull.len() - 2]), xy(hull[hull.len() - 1]), xy(v)) <= 0.0
            {
                hull.pop();
            }
            hull.push(v);
        }
        hull.pop();
    }
    let m = hull.len();
    (0..m).map(|k| (hull[k], hull[(k + 1) % m])).collect()
}

/// Quickhull of the 3-D points; returns the edges of the upper faces, or
/// `None` when all points are coplanar.
fn quickhull_upper_edges(pts: &[[f64; 3]]) -> Option<Vec<(u32, u32)>> {
    let n = pts.len();
    if n < 4 {
        return None;
    }
    let simplex = initial_simplex(pts)?;
    let mut faces = simplex_faces(pts, simplex);
    let mut candidates: Vec<u32> = (0..n as u32).filter(|&p| !simplex.contains(&p)).collect();
    let first: Vec<u32> = (0..4).collect();
    assign(pts, &mut faces, &first, &mut candidates);
    let mut work: Vec<u32> = (0..4).filter(|&f| faces[f as usize].far != NONE).collect();
    let mut step = Expansion::new(n, faces.capacity());
    while let Some(f0) = work.pop() {
        let f0 = f0 as usize;
        if !faces[f0].alive || faces[f0].far == NONE {
            continue;
        }
        step.expand(pts, &mut faces, f0);
        work.extend(
            step.new_faces
                .iter()
                .filter(|&&f| faces[f as usize].far != NONE),
        );
    }
    Some(upper_edges(pts, &faces))
}

/// The initial simplex: extreme in `i`, farthest from it, farthest from
/// that line, farthest from that plane (heuristics; `None` when the four
/// are coplanar, which the exact volume decides).
fn initial_simplex(pts: &[[f64; 3]]) -> Option<[u32; 4]> {
    let n = pts.len();
    let d2 = |a: usize, b: usize| {
        let (p, q) = (&pts[a], &pts[b]);
        (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)
    };
    let p0 = (0..n)
        .min_by(|&a, &b| pts[a][0].total_cmp(&pts[b][0]))
        .unwrap_or(0);
    let p1 = (0..n)
        .max_by(|&a, &b| d2(p0, a).total_cmp(&d2(p0, b)))
        .unwrap_or(0);
    let cross_norm = |a: usize| {
        let u = [
            pts[p1][0] - pts[p0][0],
            pts[p1][1] - pts[p0][1],
            pts[p1][2] - pts[p0][2],
        ];
        let w = [
            pts[a][0] - pts[p0][0],
            pts[a][1] - pts[p0][1],
            pts[a][2] - pts[p0][2],
        ];
        (u[1] * w[2] - u[2] * w[1]).powi(2)
            + (u[2] * w[0] - u[0] * w[2]).powi(2)
            + (u[0] * w[1] - u[1] * w[0]).powi(2)
    };
    let p2 = (0..n)
        .max_by(|&a, &b| cross_norm(a).total_cmp(&cross_norm(b)))
        .unwrap_or(0);
    let vol = |a: usize| orient3d(c3(&pts[p0]), c3(&pts[p1]), c3(&pts[p2]), c3(&pts[a]));
    let p3 = (0..n)
        .max_by(|&a, &b| vol(a).abs().total_cmp(&vol(b).abs()))
        .unwrap_or(0);
    if vol(p3) == 0.0 {
        return None;
    }
    Some([p0 as u32, p1 as u32, p2 as u32, p3 as u32])
}

/// The simplex's four faces, each opposite one vertex and oriented with it
/// inside, linked to their neighbours (the face sharing the reversed edge).
fn simplex_faces(pts: &[[f64; 3]], simplex: [u32; 4]) -> Vec<Face> {
    let mut faces: Vec<Face> = Vec::with_capacity(2 * pts.len() + 8);
    for opp in 0..4 {
        let mut v = [0u32; 3];
        let mut t = 0;
        for (s, &sv) in simplex.iter().enumerate() {
            if s != opp {
                v[t] = sv;
                t += 1;
            }
        }
        if height(pts, &v, simplex[opp]) > 0.0 {
            v.swap(1, 2);
        }
        faces.push(Face::new(pts, v));
    }
    for f in 0..4 {
        for e in 0..3 {
            let (a, b) = (faces[f].v[e], faces[f].v[(e + 1) % 3]);
            for g in 0..4 {
                if g != f && (0..3).any(|k| faces[g].v[k] == b && faces[g].v[(k + 1) % 3] == a) {
                    faces[f].nb[e] = g as u32;
                }
            }
        }
    }
    faces
}

/// One Quickhull step's buffers, allocated once per hull: the faces a
/// point sees, their horizon, the cone of new faces, the points to
/// reassign.
struct Expansion {
    /// Per-face stamp of the step that found it visible, and the current
    /// step.
    stamp: Vec<u32>,
    round: u32,
    visible: Vec<u32>,
    /// `(a, b, g)`: a horizon edge and the hidden face across it.
    horizon: Vec<(u32, u32, u32)>,
    /// The new face starting / ending at each point (during one step).
    start_of: Vec<u32>,
    end_of: Vec<u32>,
    new_faces: Vec<u32>,
    pool: Vec<u32>,
}

impl Expansion {
    fn new(points: usize, faces: usize) -> Self {
        Self {
            stamp: vec![0; faces],
            round: 0,
            visible: Vec::new(),
            horizon: Vec::new(),
            start_of: vec![NONE; points],
            end_of: vec![NONE; points],
            new_faces: Vec::new(),
            pool: Vec::new(),
        }
    }

    /// Adds the farthest outside point of face `f0`: removes the faces it
    /// sees, closes the hole with a cone of new faces ([`Self::new_faces`])
    /// and hands the removed faces' outside points to them.
    fn expand(&mut self, pts: &[[f64; 3]], faces: &mut Vec<Face>, f0: usize) {
        let p = faces[f0].far;
        self.round += 1;
        if self.stamp.len() < faces.len() {
            self.stamp.resize(faces.len() * 2, 0);
        }
        self.mark_visible(pts, faces, f0, p);
        self.find_horizon(faces);
        self.add_cone(pts, faces, p);
        self.pool.clear();
        for &f in &self.visible {
            let face = &mut faces[f as usize];
            face.alive = false;
            self.pool.extend(face.outside.drain(..).filter(|&q| q != p));
        }
        assign(pts, faces, &self.new_faces, &mut self.pool);
    }

    /// The faces `p` sees: a connected region around `f0`.
    fn mark_visible(&mut self, pts: &[[f64; 3]], faces: &[Face], f0: usize, p: u32) {
        let round = self.round;
        self.visible.clear();
        self.visible.push(f0 as u32);
        self.stamp[f0] = round;
        let mut head = 0;
        while head < self.visible.len() {
            let f = self.visible[head] as usize;
            head += 1;
            for e in 0..3 {
                let g = faces[f].nb[e] as usize;
                if self.stamp[g] != round && faces[g].height(pts, p) > 0.0 {
                    self.stamp[g] = round;
                    self.visible.push(g as u32);
                }
            }
        }
    }

    /// The horizon: edges `(a, b)` of visible faces whose neighbour is not
    /// visible.
    fn find_horizon(&mut self, faces: &[Face]) {
        self.horizon.clear();
        for &f in &self.visible {
            let f = f as usize;
            for e in 0..3 {
                let g = faces[f].nb[e];
                if self.stamp[g as usize] != self.round {
                    self.horizon
                        .push((faces[f].v[e], faces[f].v[(e + 1) % 3], g));
                }
            }
        }
    }

    /// One new face `(a, b, p)` per horizon edge, linked to the hidden face
    /// across the edge and to its two cone neighbours.
    fn add_cone(&mut self, pts: &[[f64; 3]], faces: &mut Vec<Face>, p: u32) {
        self.new_faces.clear();
        for &(a, b, _) in &self.horizon {
            let id = faces.len() as u32;
            faces.push(Face::new(pts, [a, b, p]));
            self.start_of[a as usize] = id;
            self.end_of[b as usize] = id;
            self.new_faces.push(id);
        }
        for (t, &(a, b, g)) in self.horizon.iter().enumerate() {
            let id = self.new_faces[t] as usize;
            faces[id].nb = [g, self.start_of[b as usize], self.end_of[a as usize]];
            let gf = &mut faces[g as usize];
            for e in 0..3 {
                if gf.v[e] == b && gf.v[(e + 1) % 3] == a {
                    gf.nb[e] = id as u32;
                }
            }
        }
        for &(a, b, _) in &self.horizon {
            self.start_of[a as usize] = NONE;
            self.end_of[b as usize] = NONE;
        }
    }
}

/// The upper hull's edges: those of the live faces whose normal points up
/// (counter-clockwise in the grid plane), each once (from the face with
/// the smaller id when both sides are upper).
fn upper_edges(pts: &[[f64; 3]], faces: &[Face]) -> Vec<(u32, u32)> {
    let upper: Vec<bool> = faces
        .iter()
        .map(|f| {
            let [a, b, c] = f.v.map(|v| Coord {
                x: pts[v as usize][0],
                y: pts[v as usize][1],
            });
            f.alive && orient2d(a, b, c) > 0.0
        })
        .collect();
    let mut edges = Vec::new();
    for (id, f) in faces.iter().enumerate() {
        if !upper[id] {
            continue;
        }
        for e in 0..3 {
            let g = f.nb[e] as usize;
            if !upper[g] || id < g {
                edges.push((f.v[e], f.v[(e + 1) % 3]));
            }
        }
    }
    edges
}

/// Gives each point of `pool` to the first face of `targets` it sees
/// (points that see none are inside and dropped); tracks each face's
/// farthest point.
fn assign(pts: &[[f64; 3]], faces: &mut [Face], targets: &[u32], pool: &mut Vec<u32>) {
    for &p in pool.iter() {
        for &f in targets {
            let face = &mut faces[f as usize];
            let hgt = face.height(pts, p);
            if hgt > 0.0 {
                face.outside.push(p);
                if face.far == NONE || hgt > face.far_d {
                    face.far = p;
                    face.far_d = hgt;
                }
                break;
            }
        }
    }
    pool.clear();
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Found by the `constructors` fuzz target: with `b = inf` and no
    /// obstacle in reach every lift is `+inf`, the builders return no
    /// edge, and the walk indexed an empty vertex list. No hull now (the
    /// margin map's branch and bound answers).
    #[test]
    fn an_edgeless_lift_has_no_hull() {
        assert!(UpperHull::build(&[f64::INFINITY; 8], 2).is_none());
        assert!(UpperHull::build(&[f64::NEG_INFINITY; 8], 2).is_none());
        // a single point is its own hull
        let one = UpperHull::build(&[f64::NEG_INFINITY, 1.0, f64::NEG_INFINITY], 3).unwrap();
        assert_eq!(one.walk(0.3, -0.2, None), 1);
    }

    fn brute(c: &[f64], nx: usize, zx: f64, zy: f64) -> usize {
        let mut best = (f64::NEG_INFINITY, usize::MAX);
        for (k, &ck) in c.iter().enumerate() {
            if ck == f64::NEG_INFINITY {
                continue;
            }
            let g = ck + (k % nx) as f64 * zx + (k / nx) as f64 * zy;
            if g > best.0 {
                best = (g, k);
            }
        }
        best.1
    }

    /// A uniform in `[0, 1)` (the tests' seeded ChaCha8).
    fn uniform(s: &mut ChaCha8Rng) -> f64 {
        s.random()
    }

    #[test]
    fn walk_equals_brute_force_on_random_heights() {
        let mut s = ChaCha8Rng::seed_from_u64(7);
        for case in 0..40 {
            let (nx, ny) = (3 + case % 17, 2 + (case * 7) % 13);
            let ny = if case % 10 == 0 { 1 } else { ny };
            let c: Vec<f64> = (0..nx * ny)
                .map(|k| {
                    let (i, j) = ((k % nx) as f64, (k / nx) as f64);
                    if uniform(&mut s) < 0.2 {
                        f64::NEG_INFINITY
                    } else if case % 3 == 0 {
                        // paraboloid: every point a vertex, cocircular quads
                        -(i * i + j * j)
                    } else {
                        -0.3 * (i * i + j * j) + 5.0 * uniform(&mut s)
                    }
                })
                .collect();
            let Some(h) = UpperHull::build(&c, nx) else {
                assert!(c.iter().all(|&v| v == f64::NEG_INFINITY));
                continue;
            };
            let mut hint = None;
            for _ in 0..50 {
                let (zx, zy) = (40.0 * uniform(&mut s) - 10.0, 40.0 * uniform(&mut s) - 10.0);
                let k = h.walk(zx, zy, hint.and_then(|k| h.vertex_of(k)));
                let b = brute(&c, nx, zx, zy);
                let g = |k: usize| c[k] + (k % nx) as f64 * zx + (k / nx) as f64 * zy;
                assert!(
                    (g(k) - g(b)).abs() <= 1e-12 * (1.0 + g(b).abs()),
                    "case {case}: walk {k} ({}) brute {b} ({})",
                    g(k),
                    g(b)
                );
                hint = Some(k);
            }
        }
    }

    #[test]
    fn flat_plane_and_single_point() {
        let c = vec![1.0; 12];
        let h = UpperHull::build(&c, 4).unwrap();
        assert_eq!(h.walk(1.0, 0.0, None) % 4, 3);
        let mut c = vec![f64::NEG_INFINITY; 12];
        c[5] = 2.0;
        let h = UpperHull::build(&c, 4).unwrap();
        assert_eq!(h.vertices(), 1);
        assert_eq!(h.walk(-3.0, 7.0, None), 5);
        assert!(UpperHull::build(&[f64::NEG_INFINITY; 4], 2).is_none());
    }
}
