//! The scan layer: range-sensor hits as small disks, replaced every scan.
//!
//! A scan brings hundreds of points and replaces the previous scan's
//! wholesale, so its hits are not obstacle slots (a slot change re-measures
//! every slot at the points the slot was nearest to). They form a layer of
//! their own beside the static field: per grid point the metric distance to
//! the nearest hit disk grown by the robot radius,
//! `sigma_min(T) (|q - p_i| - rho - r)_+` (exact for `T = c I`, a lower
//! bound otherwise, as for the static field), stamped only within the
//! pruning distance of each hit. A new scan clears the points the old one
//! stamped, stamps the new hits, and recomputes `W` at exactly the points
//! whose layer value changed; the pyramid is refreshed over their bounding
//! box and the hull (if any) repaired there. The layer is part of
//! `min(static, scan)` that prunes the obstacle slots ([`MarginMap`]'s
//! nearest-obstacle search).

use nalgebra::Vector2;

use crate::error::GridError;
use crate::index_box::IndexBox;
use crate::margin_map::MarginMap;

/// The scan layer's storage (allocated at the first scan, reused after).
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct ScanLayer {
    /// Metric distance to the nearest hit disk (`inf`: none in reach).
    pub(crate) dist: Vec<f64>,
    /// The points with a finite `dist` (what the next scan clears).
    stamped: Vec<u32>,
    /// Points to recompute in this scan, and a mark against duplicates.
    dirty: Vec<u32>,
    mark: Vec<bool>,
    /// The hits and their radius as given (what another map of the same
    /// place takes over: [`MarginMap::scan_hits`]).
    hits: Vec<Vector2<f64>>,
    rho: f64,
    /// Whether a scan was ever set (an empty scan included).
    set: bool,
}

impl MarginMap {
    /// Replaces the previous scan's hits by `hits`, each a disk of radius
    /// `rho >= 0` (the range noise's bound); returns the number of grid
    /// points recomputed. Allocation-free after the first call (given no
    /// more stamped points and hits than before). Errors: a non-finite hit
    /// or `rho`. The hits are kept as given ([`MarginMap::scan_hits`]).
    pub fn set_scan(&mut self, hits: &[Vector2<f64>], rho: f64) -> Result<usize, GridError> {
        lbcbf_validate::require(
            rho >= 0.0 && rho.is_finite(),
            "scan hit radius rho",
            rho,
            "0 <= rho < inf [m]",
        )?;
        if let Some((i, p)) = hits
            .iter()
            .enumerate()
            .find(|(_, p)| !(p.x.is_finite() && p.y.is_finite()))
        {
            return Err(lbcbf_validate::NonFinite {
                what: "scan hit",
                index: i,
                value: if p.x.is_finite() { p.y } else { p.x },
            }
            .into());
        }
        let n = self.grid.len();
        let mut layer = std::mem::take(&mut self.scan);
        if layer.dist.len() != n {
            layer.dist = vec![f64::INFINITY; n];
            layer.mark = vec![false; n];
        }
        layer.dirty.clear();
        for &k in &layer.stamped {
            layer.dist[k as usize] = f64::INFINITY;
            if !layer.mark[k as usize] {
                layer.mark[k as usize] = true;
                layer.dirty.push(k);
            }
        }
        layer.stamped.clear();
        layer.hits.clear();
        layer.hits.extend_from_slice(hits);
        layer.rho = rho;
        layer.set = true;
        let smin = self.metric.sigma_min();
        let grow = rho + self.robot_radius;
        // beyond this Euclidean distance a hit cannot give phi < b
        let reach = grow + self.s_b / smin;
        let nx = self.grid.nx();
        for p in hits {
            let (i0, i1, j0, j1) = if reach.is_finite() {
                self.grid
                    .index_box(&p.add_scalar(-reach), &p.add_scalar(reach))
            } else {
                (0, nx, 0, self.grid.ny())
            };
            for j in j0..j1 {
                for i in i0..i1 {
                    let k = j * nx + i;
                    let e = (self.grid.point_ij(i, j) - p).norm() - grow;
                    let m = smin * e.max(0.0);
                    if m < layer.dist[k] {
                        if layer.dist[k] == f64::INFINITY {
                            layer.stamped.push(k as u32);
                        }
                        layer.dist[k] = m;
                        if !layer.mark[k] {
                            layer.mark[k] = true;
                            layer.dirty.push(k as u32);
                        }
                    }
                }
            }
        }
        self.scan = layer;
        let touched = self.scan.dirty.len();
        let mut bx: Option<IndexBox> = None;
        for t in 0..touched {
            let k = self.scan.dirty[t] as usize;
            self.scan.mark[k] = false;
            self.recompute_point(k);
            let (i, j) = (k % nx, k / nx);
            let b = IndexBox {
                i0: i,
                i1: i + 1,
                j0: j,
                j1: j + 1,
            };
            bx = Some(bx.map_or(b, |a| a.union(&b)));
        }
        if let Some(bx) = bx {
            self.pyramid.update(&self.w, bx.i0, bx.i1, bx.j0, bx.j1);
            self.repair_hull(bx);
        }
        Ok(touched)
    }

    /// The number of scan hits' stamped grid points (diagnostics).
    pub fn scan_points(&self) -> usize {
        self.scan.stamped.len()
    }

    /// The last scan's hits, as given to [`MarginMap::set_scan`] (empty
    /// before any scan).
    pub fn scan_hits(&self) -> &[Vector2<f64>] {
        &self.scan.hits
    }

    /// The last scan's hit radius `rho` (`0` before any scan).
    pub fn scan_rho(&self) -> f64 {
        self.scan.rho
    }

    /// Gives this map the scan of `other` (a map of the same place, such as
    /// the window it replaces), unless it has it already or `other` was
    /// never given a scan; returns the number of grid points recomputed
    /// ([`MarginMap::set_scan`]).
    pub fn take_scan_of(&mut self, other: &MarginMap) -> Result<usize, GridError> {
        if !other.scan.set
            || (self.scan.set
                && self.scan.hits == other.scan.hits
                && self.scan.rho == other.scan.rho)
        {
            return Ok(0);
        }
        self.set_scan(&other.scan.hits, other.scan.rho)
    }
}
