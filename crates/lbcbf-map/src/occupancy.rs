//! The occupancy grid: cells classified free, occupied or unknown.

use std::path::Path;

use image::DynamicImage;
use nalgebra::Vector2;

use crate::error::MapError;
use crate::yaml::{MapMeta, MapMode};
use lbcbf_validate::{finite, positive, require};

/// One map cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cell {
    /// Free space.
    Free,
    /// An obstacle.
    Occupied,
    /// Not observed (an obstacle unless the settings say otherwise).
    Unknown,
}

/// A grid of `width x height` square cells of side `resolution` whose lower
/// left corner is `origin`; cell `(i, j)` covers
/// `origin + [i, i + 1] x [j, j + 1] * resolution` (`j = 0` at the bottom:
/// the image's last row).
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    width: usize,
    height: usize,
    resolution: f64,
    origin: Vector2<f64>,
    cells: Vec<Cell>,
}

impl OccupancyGrid {
    /// A grid from its cells, row-major from the bottom row (`cells[j *
    /// width + i]`). Errors: an empty grid, a length that is not
    /// `width * height`, a non-positive resolution, a non-finite origin.
    pub fn new(
        width: usize,
        height: usize,
        resolution: f64,
        origin: [f64; 2],
        cells: Vec<Cell>,
    ) -> Result<Self, MapError> {
        require(
            width > 0 && height > 0 && cells.len() == width.saturating_mul(height),
            "cells",
            cells.len() as f64,
            "width * height > 0 cells",
        )?;
        positive("resolution", resolution)?;
        finite("origin x", origin[0])?;
        finite("origin y", origin[1])?;
        Ok(Self {
            width,
            height,
            resolution,
            origin: Vector2::new(origin[0], origin[1]),
            cells,
        })
    }

    /// Loads a map_server map: the YAML at `yaml` and its image (PGM P5 or
    /// P2, PNG), classified by [`OccupancyGrid::classify`]; an image of
    /// more than [`OccupancyGrid::MAX_CELLS`] pixels is
    /// [`MapError::TooManyCells`] ([`OccupancyGrid::load_capped`]).
    pub fn load(yaml: &Path) -> Result<Self, MapError> {
        Self::load_capped(yaml, Self::MAX_CELLS)
    }

    /// The default cap on a map file's cells: 64 M (a 400 m x 400 m floor
    /// at 0.05 m; Nav2's largest example map, warehouse, has 1.7 M).
    pub const MAX_CELLS: u64 = 64_000_000;

    /// [`OccupancyGrid::load`] with a cap of `max_cells` on the image's
    /// pixels, checked from its header before any pixel is decoded (a
    /// small file can declare a huge image).
    pub fn load_capped(yaml: &Path, max_cells: u64) -> Result<Self, MapError> {
        let meta = MapMeta::load(yaml)?;
        let image_error = |message: String| MapError::Image {
            path: meta.image.clone(),
            message,
        };
        let bytes = std::fs::read(&meta.image).map_err(|e| MapError::Io {
            path: meta.image.clone(),
            message: e.to_string(),
        })?;
        let (width, height) = image::ImageReader::new(std::io::Cursor::new(&bytes))
            .with_guessed_format()
            .map_err(|e| image_error(e.to_string()))?
            .into_dimensions()
            .map_err(|e| image_error(e.to_string()))?;
        let cells = u64::from(width) * u64::from(height);
        if cells > max_cells {
            return Err(MapError::TooManyCells {
                path: meta.image.clone(),
                width: u64::from(width),
                height: u64::from(height),
                cells,
                limit: max_cells,
            });
        }
        let img = image::ImageReader::new(std::io::Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| image_error(e.to_string()))?
            .decode()
            .map_err(|e| image_error(e.to_string()))?;
        if img.width() == 0 || img.height() == 0 {
            return Err(image_error("the image has no pixels".into()));
        }
        Self::from_image(&meta, &img)
    }

    /// Classifies the pixels of `img` by `meta` (row 0 of the image is the
    /// top of the map). Colour pixels count as the mean of their channels.
    pub fn from_image(meta: &MapMeta, img: &DynamicImage) -> Result<Self, MapError> {
        let (w, h) = (img.width() as usize, img.height() as usize);
        if w == 0 || h == 0 {
            // `new` names the error; nothing below may divide the pixels by a zero width
            return Self::new(w, h, meta.resolution, meta.origin, Vec::new());
        }
        let mut cells = vec![Cell::Unknown; w * h];
        if let DynamicImage::ImageLuma8(grey) = img {
            // the common case (8-bit PGM): no conversion
            for (y, row) in grey.as_raw().chunks_exact(w).enumerate() {
                let j = h - 1 - y;
                for (x, &v) in row.iter().enumerate() {
                    cells[j * w + x] = Self::classify(meta, v, 255);
                }
            }
        } else {
            let rgba = img.to_rgba8();
            for (x, y, p) in rgba.enumerate_pixels() {
                let [r, g, b, a] = p.0;
                let v = ((u16::from(r) + u16::from(g) + u16::from(b) + 1) / 3) as u8;
                let j = h - 1 - y as usize;
                cells[j * w + x as usize] = Self::classify(meta, v, a);
            }
        }
        Self::new(w, h, meta.resolution, meta.origin, cells)
    }

    /// Nav2's rule for one pixel value `v` (alpha `a`): `p = (255 - v) /
    /// 255` (`v / 255` when negated); occupied if `p >= occupied_thresh`,
    /// free if `p <= free_thresh`, else unknown. In scale mode a pixel with
    /// `a < 255` is unknown; in raw mode `p = v / 100` and `v > 100` is
    /// unknown.
    pub fn classify(meta: &MapMeta, v: u8, a: u8) -> Cell {
        let p = match meta.mode {
            MapMode::Raw => {
                if v > 100 {
                    return Cell::Unknown;
                }
                f64::from(v) / 100.0
            }
            MapMode::Scale if a < 255 => return Cell::Unknown,
            _ if meta.negate => f64::from(v) / 255.0,
            _ => f64::from(255 - v) / 255.0,
        };
        if p >= meta.occupied_thresh {
            Cell::Occupied
        } else if p <= meta.free_thresh {
            Cell::Free
        } else {
            Cell::Unknown
        }
    }

    /// Cells along `x`.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Cells along `y`.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The cell side \[m\].
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// The lower-left corner \[m\].
    pub fn origin(&self) -> Vector2<f64> {
        self.origin
    }

    /// The upper-right corner \[m\].
    pub fn upper(&self) -> Vector2<f64> {
        self.origin + Vector2::new(self.width as f64, self.height as f64) * self.resolution
    }

    /// The cells, row-major from the bottom row.
    pub fn cells(&self) -> &[Cell] {
        &self.cells
    }

    /// Cell `(i, j)` (`None` outside the grid).
    pub fn cell(&self, i: usize, j: usize) -> Option<Cell> {
        (i < self.width && j < self.height).then(|| self.cells[j * self.width + i])
    }

    /// Whether cell `(i, j)` is an obstacle: occupied, or unknown when
    /// `unknown_is_obstacle`; cells outside the grid are.
    pub fn blocked(&self, i: usize, j: usize, unknown_is_obstacle: bool) -> bool {
        match self.cell(i, j) {
            Some(Cell::Free) => false,
            Some(Cell::Unknown) => unknown_is_obstacle,
            _ => true,
        }
    }

    /// The bounding box `(i0, i1, j0, j1)` (half-open, in cells) of the
    /// cells that are not obstacles; `None` when every cell is one.
    pub fn free_box(&self, unknown_is_obstacle: bool) -> Option<(usize, usize, usize, usize)> {
        self.free_box_within(0, self.width, 0, self.height, unknown_is_obstacle)
    }

    /// [`OccupancyGrid::free_box`] of the cells `[i0, i1) x [j0, j1)`
    /// (clipped to the grid), in this grid's cell indices.
    pub fn free_box_within(
        &self,
        i0: usize,
        i1: usize,
        j0: usize,
        j1: usize,
        unknown_is_obstacle: bool,
    ) -> Option<(usize, usize, usize, usize)> {
        let (i1, j1) = (i1.min(self.width), j1.min(self.height));
        if i0 >= i1 {
            return None;
        }
        let open = |c: &Cell| match c {
            Cell::Free => true,
            Cell::Unknown => !unknown_is_obstacle,
            Cell::Occupied => false,
        };
        let (mut a0, mut a1, mut b0, mut b1) = (i1, i0, j1, j0);
        for j in j0..j1 {
            let row = &self.cells[j * self.width + i0..j * self.width + i1];
            if let Some(first) = row.iter().position(open) {
                let last = row.iter().rposition(open).unwrap_or(first);
                (a0, a1) = (a0.min(i0 + first), a1.max(i0 + last + 1));
                (b0, b1) = (b0.min(j), b1.max(j + 1));
            }
        }
        (a0 < a1).then_some((a0, a1, b0, b1))
    }

    /// The sub-grid of cells `[i0, i1) x [j0, j1)` (clipped to the grid), at
    /// its place in the world; `None` when the clipped box is empty.
    pub fn crop(&self, i0: usize, i1: usize, j0: usize, j1: usize) -> Option<Self> {
        let (i1, j1) = (i1.min(self.width), j1.min(self.height));
        if i0 >= i1 || j0 >= j1 {
            return None;
        }
        let mut cells = Vec::with_capacity((i1 - i0) * (j1 - j0));
        for j in j0..j1 {
            cells.extend_from_slice(&self.cells[j * self.width + i0..j * self.width + i1]);
        }
        Some(Self {
            width: i1 - i0,
            height: j1 - j0,
            resolution: self.resolution,
            origin: self.origin + Vector2::new(i0 as f64, j0 as f64) * self.resolution,
            cells,
        })
    }

    /// `(free, occupied, unknown)` cell counts.
    pub fn counts(&self) -> (usize, usize, usize) {
        self.cells.iter().fold((0, 0, 0), |(f, o, u), c| match c {
            Cell::Free => (f + 1, o, u),
            Cell::Occupied => (f, o + 1, u),
            Cell::Unknown => (f, o, u + 1),
        })
    }

    /// The Euclidean distance from `p` to the nearest obstacle cell (a
    /// closed square) within `reach` of it, by brute force over the cells
    /// near `p` (the ground truth of collisions; `0` inside a cell or
    /// outside the map, `inf` when none is within `reach`).
    pub fn clearance(&self, p: &Vector2<f64>, reach: f64, unknown_is_obstacle: bool) -> f64 {
        let res = self.resolution;
        let rel = (p - self.origin) / res;
        if !(rel.x >= 0.0
            && rel.y >= 0.0
            && rel.x <= self.width as f64
            && rel.y <= self.height as f64)
        {
            return 0.0;
        }
        let span = (reach / res).ceil() + 1.0;
        let lo_i = (rel.x - span).floor().max(0.0) as usize;
        let hi_i = ((rel.x + span).ceil() as usize).min(self.width);
        let lo_j = (rel.y - span).floor().max(0.0) as usize;
        let hi_j = ((rel.y + span).ceil() as usize).min(self.height);
        // the map's edge: outside it is unknown space
        let mut best = [
            rel.x,
            self.width as f64 - rel.x,
            rel.y,
            self.height as f64 - rel.y,
        ]
        .into_iter()
        .fold(f64::INFINITY, f64::min)
            * res;
        for j in lo_j..hi_j {
            for i in lo_i..hi_i {
                if !self.blocked(i, j, unknown_is_obstacle) {
                    continue;
                }
                let dx = (i as f64 - rel.x).max(0.0).max(rel.x - (i + 1) as f64);
                let dy = (j as f64 - rel.y).max(0.0).max(rel.y - (j + 1) as f64);
                best = best.min((dx * dx + dy * dy).sqrt() * res);
            }
        }
        if best <= reach { best } else { f64::INFINITY }
    }
}
