//! The error type of this crate.

use std::path::PathBuf;

use lbcbf_geometry::GeometryError;
use lbcbf_grid::GridError;

/// Everything that can go wrong loading a map or building `W(q)` over it.
///
/// File errors carry the file's path and, for the YAML, the field. No
/// public function of this crate panics on bad input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MapError {
    /// A map image larger than the cell cap
    /// ([`crate::OccupancyGrid::load_capped`]), refused before its pixels
    /// are decoded.
    #[error("{path}: {width} x {height} = {cells} cells exceeds the limit of {limit}")]
    TooManyCells {
        /// The image file.
        path: PathBuf,
        /// Its width and height in pixels.
        width: u64,
        /// Its height in pixels.
        height: u64,
        /// `width * height`.
        cells: u64,
        /// The cap.
        limit: u64,
    },
    /// A file could not be read.
    #[error("{path}: cannot read: {message}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's message.
        message: String,
    },
    /// The YAML is not valid YAML, or a field has the wrong type.
    #[error("{path}: invalid map YAML: {message}")]
    Yaml {
        /// The YAML file.
        path: PathBuf,
        /// The parser's message (it names the field and the line).
        message: String,
    },
    /// A required field is missing.
    #[error("{path}: missing field `{field}`")]
    MissingField {
        /// The YAML file.
        path: PathBuf,
        /// The field.
        field: &'static str,
    },
    /// A field's value is out of its range.
    #[error("{path}: field `{field}` = {value}: expected {expected}")]
    InvalidField {
        /// The YAML file.
        path: PathBuf,
        /// The field.
        field: &'static str,
        /// The value, as written.
        value: String,
        /// The accepted range.
        expected: &'static str,
    },
    /// The map is rotated (`origin` yaw `!= 0`): not handled.
    #[error("{path}: field `origin` has yaw {yaw} rad: only yaw = 0 maps are handled")]
    UnsupportedYaw {
        /// The YAML file.
        path: PathBuf,
        /// The yaw.
        yaw: f64,
    },
    /// The image could not be decoded (or has no pixels).
    #[error("{path}: cannot decode the map image: {message}")]
    Image {
        /// The image file.
        path: PathBuf,
        /// The decoder's message.
        message: String,
    },
    /// A setting (or an argument) is out of its documented range.
    #[error(transparent)]
    InvalidSetting(#[from] lbcbf_validate::InvalidSetting),
    /// The margin map could not be built.
    #[error(transparent)]
    Grid(#[from] GridError),
    /// The world (the map's bounds) is invalid.
    #[error(transparent)]
    Geometry(#[from] GeometryError),
}
