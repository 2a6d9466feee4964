//! A max-pyramid over the grid: the upper bounds of the exact argmax.

/// Level `L` holds, for each `2^L x 2^L` block of grid points, the maximum
/// of the base values in it (`-inf` for empty blocks).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct MaxPyramid {
    pub(crate) levels: Vec<Level>,
}

#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Level {
    pub(crate) nx: usize,
    pub(crate) ny: usize,
    pub(crate) data: Vec<f64>,
}

impl MaxPyramid {
    /// Builds all levels above `base` (`nx x ny`, row-major) of
    /// `mask(base)`: the value where it is positive, `-inf` elsewhere (the
    /// margin map's dropped points). Level 0 is `base` itself and stores no
    /// data (the branch and bound scans its leaves from the map).
    pub(crate) fn build(base: &[f64], nx: usize, ny: usize) -> Self {
        let mut levels = vec![Level {
            nx,
            ny,
            data: Vec::new(),
        }];
        while {
            let l = levels.last().expect("level 0 exists");
            l.nx > 1 || l.ny > 1
        } {
            let below = levels.last().expect("level exists");
            let (cnx, cny) = (below.nx.div_ceil(2), below.ny.div_ceil(2));
            let mut here = Level {
                nx: cnx,
                ny: cny,
                data: vec![f64::NEG_INFINITY; cnx * cny],
            };
            fill(base, below, &mut here, 0, cnx, 0, cny);
            levels.push(here);
        }
        Self { levels }
    }

    /// Refreshes every level above the base values of the index box
    /// `[i0, i1) x [j0, j1)` from `mask(base)`.
    pub(crate) fn update(&mut self, base: &[f64], i0: usize, i1: usize, j0: usize, j1: usize) {
        if i0 >= i1 || j0 >= j1 {
            return;
        }
        let (mut a0, mut a1, mut b0, mut b1) = (i0, i1, j0, j1);
        for l in 1..self.levels.len() {
            a0 /= 2;
            b0 /= 2;
            a1 = a1.div_ceil(2);
            b1 = b1.div_ceil(2);
            let (lower, upper) = self.levels.split_at_mut(l);
            let here = &mut upper[0];
            let (a1, b1) = (a1.min(here.nx), b1.min(here.ny));
            fill(base, &lower[l - 1], here, a0, a1, b0, b1);
        }
    }
}

/// The value where positive, `-inf` elsewhere.
#[inline]
pub(crate) fn mask(v: f64) -> f64 {
    if v > 0.0 { v } else { f64::NEG_INFINITY }
}

/// The larger of two values (no NaN handling: the stored values are never
/// NaN, `mask` maps NaN to `-inf`), one instruction.
#[inline]
fn max(a: f64, b: f64) -> f64 {
    if a > b { a } else { b }
}

/// Sets the blocks `[a0, a1) x [b0, b1)` of `here` to the maxima of their
/// 2 x 2 children in `below` (level 0: `mask(base)`).
fn fill(base: &[f64], below: &Level, here: &mut Level, a0: usize, a1: usize, b0: usize, b1: usize) {
    if below.data.is_empty() {
        fill_from(base, mask, below.nx, below.ny, here, a0, a1, b0, b1);
    } else {
        fill_from(&below.data, |v| v, below.nx, below.ny, here, a0, a1, b0, b1);
    }
}

/// [`fill`] from the values `f(src)` of a `bnx x bny` level: the blocks
/// with four children in a tight loop, the border blocks (odd sizes) apart.
#[allow(clippy::too_many_arguments)]
#[inline]
fn fill_from(
    src: &[f64],
    f: impl Fn(f64) -> f64,
    bnx: usize,
    bny: usize,
    here: &mut Level,
    a0: usize,
    a1: usize,
    b0: usize,
    b1: usize,
) {
    // blocks i < full_x (j < full_y) have both children columns (rows)
    let (full_x, full_y) = (bnx / 2, bny / 2);
    for j in b0..b1 {
        let y = 2 * j;
        let out = &mut here.data[j * here.nx..(j + 1) * here.nx];
        // the blocks [a0, end) have four children, [end, a1) are border ones
        let end = if j < full_y {
            a1.min(full_x).max(a0)
        } else {
            a0
        };
        if j < full_y {
            let (r0, r1) = (
                &src[y * bnx..(y + 1) * bnx],
                &src[(y + 1) * bnx..(y + 2) * bnx],
            );
            let pairs = r0[2 * a0..2 * end]
                .chunks_exact(2)
                .zip(r1[2 * a0..2 * end].chunks_exact(2));
            for (o, (p0, p1)) in out[a0..end].iter_mut().zip(pairs) {
                *o = max(max(f(p0[0]), f(p0[1])), max(f(p1[0]), f(p1[1])));
            }
        }
        for (i, o) in out.iter_mut().enumerate().take(a1).skip(end) {
            let x = 2 * i;
            let mut m = f64::NEG_INFINITY;
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                if x + dx < bnx && y + dy < bny {
                    m = max(m, f(src[(y + dy) * bnx + x + dx]));
                }
            }
            *o = m;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_hold_block_maxima_and_update_matches_rebuild() {
        let (nx, ny) = (7, 5);
        let mut base: Vec<f64> = (0..nx * ny).map(|k| ((k * 37) % 11) as f64 + 1.0).collect();
        let mut p = MaxPyramid::build(&base, nx, ny);
        assert_eq!(p.levels.last().unwrap().data, vec![11.0]);
        assert_eq!(
            p.levels[1].data[0],
            base[0].max(base[1]).max(base[nx]).max(base[nx + 1])
        );
        // every block of every level against the maximum over its points
        for (l, level) in p.levels.iter().enumerate().skip(1) {
            let side = 1usize << l;
            for j in 0..level.ny {
                for i in 0..level.nx {
                    let naive = (0..nx * ny)
                        .filter(|k| (k % nx) / side == i && (k / nx) / side == j)
                        .map(|k| mask(base[k]))
                        .fold(f64::NEG_INFINITY, f64::max);
                    assert_eq!(
                        level.data[j * level.nx + i],
                        naive,
                        "level {l} block ({i}, {j})"
                    );
                }
            }
        }
        base[3 * nx + 4] = 50.0;
        base[0] = -3.0;
        p.update(&base, 4, 5, 3, 4);
        p.update(&base, 0, 1, 0, 1);
        assert_eq!(p, MaxPyramid::build(&base, nx, ny));
    }
}
