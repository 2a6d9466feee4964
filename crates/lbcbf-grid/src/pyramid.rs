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
    /// Builds all levels above `base` (`nx x ny`, row-major); level 0 is
    /// `mask(base)`: the value where it is positive, `-inf` elsewhere (the
    /// margin map's dropped points).
    pub(crate) fn build(base: &[f64], nx: usize, ny: usize) -> Self {
        let mut levels = vec![Level {
            nx,
            ny,
            data: base.iter().map(|&v| mask(v)).collect(),
        }];
        while {
            let l = levels.last().expect("level 0 exists");
            l.nx > 1 || l.ny > 1
        } {
            let below = levels.last().expect("level exists");
            let (cnx, cny) = (below.nx.div_ceil(2), below.ny.div_ceil(2));
            let mut data = vec![f64::NEG_INFINITY; cnx * cny];
            for j in 0..cny {
                for i in 0..cnx {
                    data[j * cnx + i] = block_max(below, i, j);
                }
            }
            levels.push(Level {
                nx: cnx,
                ny: cny,
                data,
            });
        }
        Self { levels }
    }

    /// Refreshes the base values of the index box `[i0, i1) x [j0, j1)` from
    /// `mask(base)` and every level above it.
    pub(crate) fn update(&mut self, base: &[f64], i0: usize, i1: usize, j0: usize, j1: usize) {
        if i0 >= i1 || j0 >= j1 {
            return;
        }
        let nx = self.levels[0].nx;
        for j in j0..j1 {
            let row = j * nx;
            for i in i0..i1 {
                self.levels[0].data[row + i] = mask(base[row + i]);
            }
        }
        let (mut a0, mut a1, mut b0, mut b1) = (i0, i1, j0, j1);
        for l in 1..self.levels.len() {
            a0 /= 2;
            b0 /= 2;
            a1 = a1.div_ceil(2);
            b1 = b1.div_ceil(2);
            let (lower, upper) = self.levels.split_at_mut(l);
            let below = &lower[l - 1];
            let here = &mut upper[0];
            for j in b0..b1.min(here.ny) {
                for i in a0..a1.min(here.nx) {
                    here.data[j * here.nx + i] = block_max(below, i, j);
                }
            }
        }
    }
}

/// The value where positive, `-inf` elsewhere.
#[inline]
pub(crate) fn mask(v: f64) -> f64 {
    if v > 0.0 { v } else { f64::NEG_INFINITY }
}

#[inline]
fn block_max(below: &Level, i: usize, j: usize) -> f64 {
    let mut m = f64::NEG_INFINITY;
    for dj in 0..2 {
        for di in 0..2 {
            let (a, b) = (2 * i + di, 2 * j + dj);
            if a < below.nx && b < below.ny {
                m = m.max(below.data[b * below.nx + a]);
            }
        }
    }
    m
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
        base[3 * nx + 4] = 50.0;
        base[0] = -3.0;
        p.update(&base, 4, 5, 3, 4);
        p.update(&base, 0, 1, 0, 1);
        assert_eq!(p, MaxPyramid::build(&base, nx, ny));
    }
}
