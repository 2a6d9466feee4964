//! The map_server YAML: fields, defaults, validation.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::error::MapError;

/// How pixel values become occupancy (the YAML's `mode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MapMode {
    /// `p >= occupied_thresh`: occupied; `p <= free_thresh`: free; else
    /// unknown. The default.
    #[default]
    Trinary,
    /// As trinary for the classification; a pixel with alpha `< 255` is
    /// unknown (map_server's scale mode grades the values in between, which
    /// a safety filter treats as unknown).
    Scale,
    /// The pixel value is the occupancy in percent: `v / 100` against the
    /// thresholds; `v > 100` is unknown.
    Raw,
}

/// A validated map YAML.
#[derive(Debug, Clone, PartialEq)]
pub struct MapMeta {
    /// The image file, resolved against the YAML's folder.
    pub image: PathBuf,
    /// Metres per pixel (`> 0`, finite).
    pub resolution: f64,
    /// The position of the lower-left pixel's corner \[m\] (yaw is `0`).
    pub origin: [f64; 2],
    /// Whether black means free (`negate: 1`).
    pub negate: bool,
    /// Occupied from this probability on (`[0, 1]`). Default `0.65`.
    pub occupied_thresh: f64,
    /// Free up to this probability (`[0, occupied_thresh)`). Default `0.196`.
    pub free_thresh: f64,
    /// The classification mode. Default trinary.
    pub mode: MapMode,
}

/// `negate` as map_server writes it: `0`/`1`, or a boolean.
#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum Flag {
    Int(i64),
    Bool(bool),
}

/// The YAML as written; every field optional so a missing one is named.
#[derive(Debug, Deserialize)]
struct RawMeta {
    image: Option<String>,
    resolution: Option<f64>,
    origin: Option<Vec<f64>>,
    negate: Option<Flag>,
    occupied_thresh: Option<f64>,
    free_thresh: Option<f64>,
    mode: Option<String>,
}

impl MapMeta {
    /// Reads and validates the YAML file at `path`.
    pub fn load(path: &Path) -> Result<Self, MapError> {
        let text = std::fs::read_to_string(path).map_err(|e| MapError::Io {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        Self::parse(&text, path)
    }

    /// Validates the YAML `text` of the file `path` (`image` is resolved
    /// against `path`'s folder). Required: `image`, `resolution`, `origin`;
    /// `negate` (`0`), `occupied_thresh` (`0.65`), `free_thresh` (`0.196`)
    /// and `mode` (`trinary`) default to map_server's values.
    pub fn parse(text: &str, path: &Path) -> Result<Self, MapError> {
        let file = || path.to_path_buf();
        let raw: RawMeta = serde_saphyr::from_str(text).map_err(|e| MapError::Yaml {
            path: file(),
            message: e.to_string(),
        })?;
        let invalid = |field, value: String, expected| MapError::InvalidField {
            path: file(),
            field,
            value,
            expected,
        };
        let image = raw.image.ok_or_else(|| MapError::MissingField {
            path: file(),
            field: "image",
        })?;
        if image.trim().is_empty() {
            return Err(invalid("image", format!("{image:?}"), "a file name"));
        }
        let folder = path.parent().unwrap_or(Path::new(""));
        let image = folder.join(image);
        let resolution = raw.resolution.ok_or_else(|| MapError::MissingField {
            path: file(),
            field: "resolution",
        })?;
        if !(resolution > 0.0 && resolution.is_finite()) {
            return Err(invalid(
                "resolution",
                resolution.to_string(),
                "a positive, finite number of metres per pixel",
            ));
        }
        let origin = raw.origin.ok_or_else(|| MapError::MissingField {
            path: file(),
            field: "origin",
        })?;
        if origin.len() != 3 {
            return Err(invalid(
                "origin",
                format!("{origin:?}"),
                "[x, y, yaw] (three numbers)",
            ));
        }
        if !origin.iter().all(|v| v.is_finite()) {
            return Err(invalid("origin", format!("{origin:?}"), "finite numbers"));
        }
        if origin[2] != 0.0 {
            return Err(MapError::UnsupportedYaw {
                path: file(),
                yaw: origin[2],
            });
        }
        let negate = match raw.negate {
            None | Some(Flag::Int(0)) | Some(Flag::Bool(false)) => false,
            Some(Flag::Int(1)) | Some(Flag::Bool(true)) => true,
            Some(Flag::Int(v)) => return Err(invalid("negate", v.to_string(), "0 or 1")),
        };
        let occupied_thresh = raw.occupied_thresh.unwrap_or(0.65);
        let free_thresh = raw.free_thresh.unwrap_or(0.196);
        if !(0.0..=1.0).contains(&occupied_thresh) {
            return Err(invalid(
                "occupied_thresh",
                occupied_thresh.to_string(),
                "a probability in [0, 1]",
            ));
        }
        if !(0.0..=1.0).contains(&free_thresh) {
            return Err(invalid(
                "free_thresh",
                free_thresh.to_string(),
                "a probability in [0, 1]",
            ));
        }
        if !(free_thresh < occupied_thresh) {
            return Err(invalid(
                "free_thresh",
                format!("{free_thresh} (occupied_thresh {occupied_thresh})"),
                "free_thresh < occupied_thresh",
            ));
        }
        let mode = match raw.mode.as_deref() {
            None | Some("trinary") => MapMode::Trinary,
            Some("scale") => MapMode::Scale,
            Some("raw") => MapMode::Raw,
            Some(other) => {
                return Err(invalid(
                    "mode",
                    format!("{other:?}"),
                    "trinary, scale or raw",
                ));
            }
        };
        Ok(Self {
            image,
            resolution,
            origin: [origin[0], origin[1]],
            negate,
            occupied_thresh,
            free_thresh,
            mode,
        })
    }
}
