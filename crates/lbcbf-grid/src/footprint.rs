//! A footprint covered by disks, and the margin maps of its heading layers.
//!
//! One disk around a long robot covers its whole swept circle: a 0.51 m x
//! 0.43 m robot needs a 0.67 m disk, wider than gaps it passes. With the
//! rover CLF's heading term aimed at a target `psi`
//! (`mu_theta (1 - cos(theta - psi))`, [`RoverClfParams::heading`]), a
//! sublevel set bounds the heading as well as the position, and the
//! footprint's own disks can be placed along the body:
//!
//! ```text
//! V_psi(x - E q) <= W   =>   Vbar(|p - q|) + 2 mu_theta s^2 <= W,   s = sin(|theta - psi| / 2)
//! ```
//!
//! A disk `i` at body offset `d_i` with radius `rho_i` is then centred
//! within `|p - q| + 2 |d_i| s` of `c_i = q + R(psi) d_i`. With `D_i` the
//! clearance of the point `c_i`, the set is collision-free for every `W`
//! below
//!
//! ```text
//! W_psi(q) = min over s in [0, 1] of  min_i Vbar((D_i - rho_i - 2 |d_i| s)_+) + 2 mu_theta s^2
//! ```
//!
//! evaluated as a certified lower bound over 32 intervals of `s` (the
//! first term decreases in `s`, the second increases: each interval takes
//! the first at its right end and the second at its left). A layer is
//! one target heading with its map of `W_psi(q)`; [`footprint_layers`]
//! builds `K` of them, `psi_k = 2 pi k / K`.
//!
//! Each layer's map is a [`MarginMap`] of a world without obstacles whose
//! robot radius is the footprint's circumradius, given `W_psi` through
//! its static field: obstacles and scans added later are met by the
//! circumscribed disk (conservative), the static world by the footprint.

use lbcbf_geometry::{Boundary, ClearanceIndex, World};
use lbcbf_lyapunov::{Clf, RoverClf, RoverClfParams};
use lbcbf_validate::{InvalidSetting, finite, positive, require};
use nalgebra::{Rotation2, Vector2};
use rayon::prelude::*;

use crate::error::GridError;
use crate::grid::Grid;
use crate::margin_map::MarginMap;
use crate::settings::MarginSettings;

/// Intervals of `s = sin(|theta - psi| / 2)` in the bound of `W_psi(q)`.
const S_INTERVALS: usize = 32;

/// One disk of a footprint's cover, in the body frame (x forward).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoverDisk {
    /// The centre's offset from the robot's reference point \[m\].
    pub offset: [f64; 2],
    /// The radius \[m\], positive.
    pub radius: f64,
}

/// A robot's footprint as a union of disks in its body frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Footprint {
    disks: Vec<CoverDisk>,
}

impl Footprint {
    /// At most this many disks.
    pub const MAX_DISKS: usize = 16;

    /// The cover `disks` (1 to [`Footprint::MAX_DISKS`], finite offsets,
    /// positive radii).
    pub fn new(disks: Vec<CoverDisk>) -> Result<Self, GridError> {
        require(
            (1..=Self::MAX_DISKS).contains(&disks.len()),
            "footprint disks",
            disks.len() as f64,
            "1 to 16 disks",
        )?;
        for d in &disks {
            finite("footprint disk offset", d.offset[0])?;
            finite("footprint disk offset", d.offset[1])?;
            positive("footprint disk radius", d.radius)?;
        }
        Ok(Self { disks })
    }

    /// A `length x width` rectangle centred on the reference point, covered
    /// by `n` equal disks along its length: each covers a `length / n`
    /// slice, radius `sqrt((length / 2n)^2 + (width / 2)^2)`.
    pub fn rectangle(length: f64, width: f64, n: usize) -> Result<Self, GridError> {
        positive("footprint length", length)?;
        positive("footprint width", width)?;
        require(
            (1..=Self::MAX_DISKS).contains(&n),
            "footprint disks",
            n as f64,
            "1 to 16 disks",
        )?;
        let slice = length / n as f64;
        let radius = (0.25 * slice * slice + 0.25 * width * width).sqrt();
        Self::new(
            (0..n)
                .map(|i| CoverDisk {
                    offset: [-0.5 * length + (i as f64 + 0.5) * slice, 0.0],
                    radius,
                })
                .collect(),
        )
    }

    /// The disks.
    pub fn disks(&self) -> &[CoverDisk] {
        &self.disks
    }

    /// The radius of the smallest disk about the reference point that
    /// holds every cover disk.
    pub fn circumradius(&self) -> f64 {
        self.disks
            .iter()
            .map(|d| Vector2::from(d.offset).norm() + d.radius)
            .fold(0.0, f64::max)
    }
}

/// One heading layer: the CLF aimed at `psi` and its margin map.
#[derive(Debug, Clone)]
pub struct HeadingLayer {
    /// The target heading `psi` \[rad\].
    pub heading: f64,
    /// The rover CLF with [`RoverClfParams::heading`] `= psi`.
    pub clf: RoverClf,
    /// `W_psi(q)` over the grid.
    pub map: MarginMap,
}

/// The certified lower bound of `W_psi(q)` from the cover disks'
/// clearances less their radii, `m_i = D_i - rho_i`, and chord factors
/// `2 |d_i|`.
fn footprint_level(margins: &[(f64, f64)], phi: &lbcbf_lyapunov::Phi, mu_theta: f64) -> f64 {
    let mut best = f64::INFINITY;
    for a in 0..S_INTERVALS {
        let s_lo = a as f64 / S_INTERVALS as f64;
        let s_hi = (a + 1) as f64 / S_INTERVALS as f64;
        let heading = 2.0 * mu_theta * s_lo * s_lo;
        if heading >= best {
            break;
        }
        let position = margins
            .iter()
            .map(|&(m, chord)| phi.eval((m - chord * s_hi).max(0.0)))
            .fold(f64::INFINITY, f64::min);
        best = best.min(position + heading);
    }
    best
}

/// The `layers` heading layers of `footprint` in `world` for the rover
/// CLF `clf` (its heading target is replaced by each layer's), on a grid
/// of spacing `d` ([`Grid::for_world`]). `layers` is 1 to 64. A layer
/// whose every point is blocked is [`GridError::EmptyFreeSpace`].
pub fn footprint_layers(
    world: &World,
    clf: &RoverClf,
    footprint: &Footprint,
    layers: usize,
    d: f64,
    settings: MarginSettings,
) -> Result<Vec<HeadingLayer>, GridError> {
    require(
        (1..=64).contains(&layers),
        "heading layers",
        layers as f64,
        "1 to 64",
    )?;
    let (lo, hi) = world.bounds();
    let r_circ = footprint.circumradius();
    // the layers' world: the bounds, no obstacles, the circumscribed disk
    let bare = World::new(
        [lo.x, lo.y],
        [hi.x, hi.y],
        Vec::new(),
        r_circ,
        None,
        None,
        Boundary::Open,
    )?;
    let grid = Grid::for_world(&bare, d, 2, settings.max_cells, settings.alignment)?;
    let index = ClearanceIndex::new(world, 0.5);
    let phi = clf.position_bound().phi;
    let params = *clf.params();
    (0..layers)
        .map(|k| {
            let heading = std::f64::consts::TAU * k as f64 / layers as f64;
            let rot = Rotation2::new(heading);
            let field: Vec<f64> = (0..grid.len())
                .into_par_iter()
                .map(|j| {
                    let q = grid.point(j);
                    let mut margins = [(0.0, 0.0); Footprint::MAX_DISKS];
                    for (slot, disk) in margins.iter_mut().zip(footprint.disks()) {
                        let off = Vector2::from(disk.offset);
                        let c = q + rot * off;
                        *slot = (index.clearance(&c) - disk.radius, 2.0 * off.norm());
                    }
                    let w =
                        footprint_level(&margins[..footprint.disks().len()], &phi, params.mu_theta);
                    // the map measures (e - r_circ)_+ and takes phi of it
                    phi.inverse(w) + r_circ
                })
                .collect();
            // the parameters are the validated clf's, the heading finite
            let layer_clf = RoverClf::new(RoverClfParams { heading, ..params })
                .map_err(|_| InvalidSetting::new("heading", heading, "finite"))?;
            let map = MarginMap::build_with_static_owned(&bare, &layer_clf, d, settings, field)?;
            Ok(HeadingLayer {
                heading,
                clf: layer_clf,
                map,
            })
        })
        .collect()
}
