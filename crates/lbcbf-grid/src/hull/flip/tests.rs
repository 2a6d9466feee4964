//! The flip mesh against brute force and rebuilds.

use super::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A uniform in `[0, 1)` (the tests' seeded ChaCha8).
fn uniform(s: &mut ChaCha8Rng) -> f64 {
    s.random()
}

/// A concave lift: a random anisotropic concave quadratic plus the
/// minimum of a few random planes (concave kinks), tiny regularised.
fn concave(nx: usize, ny: usize, s: &mut ChaCha8Rng) -> Vec<f64> {
    let (a, c) = (0.05 + uniform(s), 0.05 + uniform(s));
    let b = (uniform(s) - 0.5) * (a * c).sqrt();
    let planes: Vec<[f64; 3]> = (0..4)
        .map(|_| {
            [
                uniform(s) * 40.0 - 20.0,
                uniform(s) * 40.0 - 20.0,
                uniform(s) * 300.0,
            ]
        })
        .collect();
    (0..nx * ny)
        .map(|k| {
            let (i, j) = ((k % nx) as f64, (k / nx) as f64);
            let kink = planes
                .iter()
                .map(|p| p[0] * i + p[1] * j + p[2])
                .fold(f64::INFINITY, f64::min);
            -0.5 * (a * i * i + 2.0 * b * i * j + c * j * j) + kink.min(0.0)
        })
        .collect()
}

/// The margin map's tie-breaking term, strictly concave.
fn regularised(base: &[f64], nx: usize) -> Vec<f64> {
    base.iter()
        .enumerate()
        .map(|(k, &l)| {
            let (i, j) = ((k % nx) as f64, (k / nx) as f64);
            l - 1e-9 * (i * i + i * j + j * j)
        })
        .collect()
}

fn brute(h: &FlipHull, zx: f64, zy: f64) -> usize {
    let d = h.domain();
    let mut best = (f64::NEG_INFINITY, 0);
    for j in d.j0..d.j1 {
        for i in d.i0..d.i1 {
            let k = j * h.nx + i;
            let g = h.pts[k][2] + i as f64 * zx + j as f64 * zy;
            if g > best.0 {
                best = (g, k);
            }
        }
    }
    best.1
}

/// The walk from `start` reaches a maximiser of `l + i zx + j zy` (the
/// brute-force value, up to rounding).
fn assert_walk_optimal(h: &FlipHull, zx: f64, zy: f64, start: usize, what: &str) {
    let k = h.walk(zx, zy, start);
    let b = brute(h, zx, zy);
    let nx = h.nx;
    let g = |k: usize| h.pts[k][2] + (k % nx) as f64 * zx + (k / nx) as f64 * zy;
    assert!(
        g(k) >= g(b) - 1e-9 * (1.0 + g(b).abs()),
        "{what}: walk {k} brute {b}"
    );
}

/// Every vertex's neighbour slots hold exactly its mesh edges.
fn assert_adjacency(h: &FlipHull) {
    let mut nb: Vec<Vec<u32>> = vec![Vec::new(); h.pts.len()];
    for (a, b) in h.edges() {
        nb[a as usize].push(b);
        nb[b as usize].push(a);
    }
    for (v, slots) in h.adj.iter().enumerate() {
        if slots[0] == OVER {
            continue;
        }
        let mut got: Vec<u32> = slots[1..=slots[0] as usize]
            .iter()
            .map(|&o| (v as i64 + o as i64) as u32)
            .collect();
        got.sort_unstable();
        nb[v].sort_unstable();
        assert_eq!(got, nb[v], "vertex {v}");
    }
}

#[test]
fn walk_equals_brute_force_and_updates_equal_rebuilds() {
    let mut s = ChaCha8Rng::seed_from_u64(11);
    let mut repaired = 0;
    for case in 0..24 {
        let (nx, ny) = if case % 4 == 0 {
            (90 + case, 70 + case)
        } else {
            (3 + case % 13, 2 + (case * 7) % 17)
        };
        let base = concave(nx, ny, &mut s);
        let lift = regularised(&base, nx);
        let dom = IndexBox {
            i0: 0,
            i1: nx,
            j0: 0,
            j1: ny,
        };
        let mut h = FlipHull::build(&lift, nx, dom).expect("concave lifts flip to the hull");
        assert_adjacency(&h);
        for _ in 0..40 {
            let (zx, zy) = (uniform(&mut s) * 80.0 - 20.0, uniform(&mut s) * 80.0 - 20.0);
            let start = (uniform(&mut s) * (nx * ny) as f64) as usize;
            assert_walk_optimal(&h, zx, zy, start, &format!("case {case}"));
        }
        // the walk around triangles (vertices of more than SLOTS
        // neighbours) agrees too
        let mut ring_only = h.clone();
        ring_only.adj.iter_mut().for_each(|a| a[0] = OVER);
        for _ in 0..10 {
            let (zx, zy) = (uniform(&mut s) * 80.0 - 20.0, uniform(&mut s) * 80.0 - 20.0);
            let start = (uniform(&mut s) * (nx * ny) as f64) as usize;
            assert_eq!(ring_only.walk(zx, zy, start), h.walk(zx, zy, start));
        }
        // cut by a plane: min(lift, plane) is concave; the repair of the
        // changed points' box equals a rebuild
        let (pi, pj) = (uniform(&mut s) * 8.0 - 4.0, uniform(&mut s) * 8.0 - 4.0);
        let (ci, cj) = (uniform(&mut s) * nx as f64, uniform(&mut s) * ny as f64);
        let at = |k: usize| base[k];
        let k0 = (cj as usize).min(ny - 1) * nx + (ci as usize).min(nx - 1);
        let plane = |k: usize| {
            let (i, j) = ((k % nx) as f64, (k / nx) as f64);
            at(k0) - 1.0 + pi * (i - ci) + pj * (j - cj)
        };
        let cut = regularised(
            &(0..nx * ny)
                .map(|k| base[k].min(plane(k)))
                .collect::<Vec<_>>(),
            nx,
        );
        let changed: Vec<usize> = (0..nx * ny).filter(|&k| cut[k] != lift[k]).collect();
        let i0 = changed.iter().map(|k| k % nx).min().unwrap_or(0);
        let i1 = changed.iter().map(|k| k % nx + 1).max().unwrap_or(0);
        let j0 = changed.iter().map(|k| k / nx).min().unwrap_or(0);
        let j1 = changed.iter().map(|k| k / nx + 1).max().unwrap_or(0);
        let fresh = FlipHull::build(&cut, nx, dom).expect("a plane cut stays concave");
        h.update(&cut, &vec![0.0; nx * ny], IndexBox { i0, i1, j0, j1 })
            .expect("the repair succeeds");
        repaired += usize::from(!changed.is_empty());
        assert_eq!(h, fresh, "case {case}: repair == rebuild");
        assert_adjacency(&h);
        for _ in 0..20 {
            let (zx, zy) = (uniform(&mut s) * 80.0 - 20.0, uniform(&mut s) * 80.0 - 20.0);
            assert_walk_optimal(&h, zx, zy, k0, &format!("case {case} after update"));
        }
    }
    assert!(repaired >= 12, "only {repaired} cases changed a lift");
}

#[test]
fn a_point_below_the_hull_is_refused() {
    let (nx, ny) = (9, 7);
    let mut lift: Vec<f64> = (0..nx * ny)
        .map(|k| {
            let (i, j) = ((k % nx) as f64, (k / nx) as f64);
            -(i * i + i * j + j * j)
        })
        .collect();
    lift[3 * nx + 4] -= 50.0;
    let dom = IndexBox {
        i0: 0,
        i1: nx,
        j0: 0,
        j1: ny,
    };
    assert_eq!(
        FlipHull::build(&lift, nx, dom).err(),
        Some(FlipFailure::Unflippable)
    );
}
