//! Index boxes of grid points.

/// An index box `[i0, i1) x [j0, j1)` of grid points.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct IndexBox {
    pub(crate) i0: usize,
    pub(crate) i1: usize,
    pub(crate) j0: usize,
    pub(crate) j1: usize,
}

impl IndexBox {
    /// Whether grid point `(i, j)` lies in the box.
    #[inline]
    pub(crate) fn contains(&self, i: usize, j: usize) -> bool {
        (self.i0..self.i1).contains(&i) && (self.j0..self.j1).contains(&j)
    }

    /// The smallest box holding both.
    pub(crate) fn union(&self, o: &Self) -> Self {
        Self {
            i0: self.i0.min(o.i0),
            i1: self.i1.max(o.i1),
            j0: self.j0.min(o.j0),
            j1: self.j1.max(o.j1),
        }
    }
}
