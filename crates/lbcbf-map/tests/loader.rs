//! The map_server loader on maps written here (PGM P5 and P2, PNG; negated,
//! a non-zero origin, odd sizes, unknown regions) and every malformed field.

use std::path::{Path, PathBuf};

use lbcbf_map::{Cell, MapError, OccupancyGrid};
use proptest::prelude::*;

/// Writes `name.yaml` with `yaml` and returns its path.
fn write(dir: &Path, name: &str, yaml: &str) -> PathBuf {
    let p = dir.join(format!("{name}.yaml"));
    std::fs::write(&p, yaml).unwrap();
    p
}

fn pgm_p5(w: usize, h: usize, px: &[u8]) -> Vec<u8> {
    let mut out = format!("P5\n# written by the test\n{w} {h}\n255\n").into_bytes();
    out.extend_from_slice(px);
    out
}

fn pgm_p2(w: usize, h: usize, px: &[u8]) -> Vec<u8> {
    let mut s = format!("P2\n{w} {h}\n255\n");
    for row in px.chunks(w) {
        let line: Vec<String> = row.iter().map(|v| v.to_string()).collect();
        s += &line.join(" ");
        s += "\n";
    }
    s.into_bytes()
}

/// A 5 x 3 image (odd sizes): top row black (occupied), middle grey 205
/// (unknown at free_thresh 0.196), bottom white (free), one black pixel at
/// the bottom right.
fn pixels() -> (usize, usize, Vec<u8>) {
    let mut px = vec![0u8; 5]; // top row: occupied
    px.extend([205u8; 5]); // middle: p = 0.196..: unknown with free_thresh 0.1
    px.extend([254u8, 254, 254, 254, 0]); // bottom: free, one occupied
    (5, 3, px)
}

const META: &str =
    "resolution: 0.5\norigin: [-1.0, 2.0, 0.0]\noccupied_thresh: 0.65\nfree_thresh: 0.1\n";

fn check_orientation(grid: &OccupancyGrid) {
    assert_eq!((grid.width(), grid.height()), (5, 3));
    assert_eq!(grid.origin().x, -1.0);
    assert_eq!(grid.origin().y, 2.0);
    assert_eq!(grid.upper().x, 1.5);
    assert_eq!(grid.upper().y, 3.5);
    // image row 0 is the top (j = 2)
    for i in 0..5 {
        assert_eq!(grid.cell(i, 2), Some(Cell::Occupied));
        assert_eq!(grid.cell(i, 1), Some(Cell::Unknown));
    }
    assert_eq!(grid.cell(0, 0), Some(Cell::Free));
    assert_eq!(grid.cell(4, 0), Some(Cell::Occupied));
    assert_eq!(grid.counts(), (4, 6, 5));
}

fn png(path: &Path, px: &[u8], w: usize, h: usize, color: image::ExtendedColorType) {
    image::save_buffer(path, px, w as u32, h as u32, color).unwrap();
}

#[test]
fn loads_p5_p2_and_png_alike() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h, px) = pixels();
    std::fs::write(dir.path().join("m5.pgm"), pgm_p5(w, h, &px)).unwrap();
    std::fs::write(dir.path().join("m2.pgm"), pgm_p2(w, h, &px)).unwrap();
    png(
        &dir.path().join("m.png"),
        &px,
        w,
        h,
        image::ExtendedColorType::L8,
    );
    for img in ["m5.pgm", "m2.pgm", "m.png"] {
        let y = write(dir.path(), img, &format!("image: {img}\n{META}"));
        let grid = OccupancyGrid::load(&y).unwrap_or_else(|e| panic!("{img}: {e}"));
        check_orientation(&grid);
    }
    // RGB PNG: channels averaged
    let rgb: Vec<u8> = px.iter().flat_map(|&v| [v, v, v]).collect();
    png(
        &dir.path().join("rgb.png"),
        &rgb,
        w,
        h,
        image::ExtendedColorType::Rgb8,
    );
    let y = write(dir.path(), "rgb", &format!("image: rgb.png\n{META}"));
    check_orientation(&OccupancyGrid::load(&y).unwrap());
}

#[test]
fn negate_mode_and_defaults() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h, px) = pixels();
    std::fs::write(dir.path().join("m.pgm"), pgm_p5(w, h, &px)).unwrap();
    // negated: black is free, white occupied
    let y = write(
        dir.path(),
        "neg",
        &format!("image: m.pgm\nnegate: 1\n{META}"),
    );
    let g = OccupancyGrid::load(&y).unwrap();
    assert_eq!(g.cell(0, 2), Some(Cell::Free));
    assert_eq!(g.cell(0, 0), Some(Cell::Occupied));
    let y = write(
        dir.path(),
        "negb",
        &format!("image: m.pgm\nnegate: true\n{META}"),
    );
    assert_eq!(OccupancyGrid::load(&y).unwrap(), g);
    // map_server defaults (occupied 0.65, free 0.196): 205 has p = 50/255 =
    // 0.19608 > 0.196, unknown (depot's YAML sets free_thresh 0.25 for it)
    let y = write(
        dir.path(),
        "def",
        "image: m.pgm\nresolution: 0.5\norigin: [0, 0, 0]\n",
    );
    let g = OccupancyGrid::load(&y).unwrap();
    assert_eq!(g.cell(0, 1), Some(Cell::Unknown));
    let y = write(
        dir.path(),
        "d25",
        "image: m.pgm\nresolution: 0.5\norigin: [0, 0, 0]\nfree_thresh: 0.25\n",
    );
    assert_eq!(
        OccupancyGrid::load(&y).unwrap().cell(0, 1),
        Some(Cell::Free)
    );
    // raw: the value is the occupancy in percent (0 free, > 100 unknown)
    let y = write(
        dir.path(),
        "raw",
        &format!("image: m.pgm\nmode: raw\n{META}"),
    );
    let g = OccupancyGrid::load(&y).unwrap();
    assert_eq!(g.cell(0, 2), Some(Cell::Free));
    assert_eq!(g.cell(0, 0), Some(Cell::Unknown));
    // an image in a sub-folder, relative to the YAML
    std::fs::create_dir(dir.path().join("img")).unwrap();
    std::fs::write(dir.path().join("img/m.pgm"), pgm_p5(w, h, &px)).unwrap();
    let y = write(dir.path(), "sub", &format!("image: img/m.pgm\n{META}"));
    check_orientation(&OccupancyGrid::load(&y).unwrap());
}

fn err(dir: &Path, yaml: &str) -> MapError {
    let y = write(dir, "bad", yaml);
    OccupancyGrid::load(&y).expect_err(yaml)
}

#[test]
fn every_malformed_field_is_a_typed_error() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h, px) = pixels();
    std::fs::write(dir.path().join("m.pgm"), pgm_p5(w, h, &px)).unwrap();
    std::fs::write(dir.path().join("garbage.pgm"), b"P5\n3 3\n255\n\x01").unwrap();
    std::fs::write(dir.path().join("text.png"), b"not an image").unwrap();
    let ok = "resolution: 0.5\norigin: [0, 0, 0]\n";
    let field = |e: MapError| match e {
        MapError::InvalidField { field, path, .. } | MapError::MissingField { field, path } => {
            assert!(path.ends_with("bad.yaml"), "{path:?}");
            field
        }
        other => panic!("expected a field error, got {other}"),
    };
    let d = dir.path();
    assert_eq!(field(err(d, ok)), "image");
    assert_eq!(
        field(err(d, "image: m.pgm\norigin: [0, 0, 0]\n")),
        "resolution"
    );
    assert_eq!(field(err(d, "image: m.pgm\nresolution: 0.5\n")), "origin");
    for res in ["0", "-0.05", ".nan", ".inf"] {
        assert_eq!(
            field(err(
                d,
                &format!("image: m.pgm\nresolution: {res}\norigin: [0, 0, 0]\n")
            )),
            "resolution"
        );
    }
    for origin in ["[0, 0]", "[0, 0, 0, 0]", "[.nan, 0, 0]"] {
        assert_eq!(
            field(err(
                d,
                &format!("image: m.pgm\nresolution: 0.5\norigin: {origin}\n")
            )),
            "origin"
        );
    }
    for (k, v) in [
        ("occupied_thresh", "1.5"),
        ("occupied_thresh", "-0.1"),
        ("free_thresh", "1.2"),
        ("free_thresh", "0.9"),
    ] {
        assert_eq!(
            field(err(d, &format!("image: m.pgm\n{ok}{k}: {v}\n"))),
            k,
            "{k}: {v}"
        );
    }
    assert_eq!(
        field(err(d, &format!("image: m.pgm\n{ok}negate: 2\n"))),
        "negate"
    );
    assert_eq!(
        field(err(d, &format!("image: m.pgm\n{ok}mode: fuzzy\n"))),
        "mode"
    );
    assert_eq!(field(err(d, &format!("image: ''\n{ok}"))), "image");
    match err(d, "image: m.pgm\nresolution: 0.5\norigin: [0, 0, 0.3]\n") {
        MapError::UnsupportedYaw { yaw, path } => {
            assert_eq!(yaw, 0.3);
            assert!(path.ends_with("bad.yaml"));
        }
        other => panic!("{other}"),
    }
    // wrong types and broken YAML: the parser's message names the field
    match err(d, "image: m.pgm\nresolution: fine\norigin: [0, 0, 0]\n") {
        MapError::Yaml { message, .. } => assert!(message.contains("resolution"), "{message}"),
        other => panic!("{other}"),
    }
    assert!(matches!(err(d, "image: [m.pgm\n"), MapError::Yaml { .. }));
    // the image: missing, truncated, not an image
    match err(d, &format!("image: missing.pgm\n{ok}")) {
        MapError::Io { path, .. } => assert!(path.ends_with("missing.pgm")),
        other => panic!("{other}"),
    }
    for img in ["garbage.pgm", "text.png"] {
        match err(d, &format!("image: {img}\n{ok}")) {
            MapError::Image { path, .. } => assert!(path.ends_with(img)),
            other => panic!("{img}: {other}"),
        }
    }
    // the YAML file itself
    assert!(matches!(
        OccupancyGrid::load(&d.join("nope.yaml")),
        Err(MapError::Io { .. })
    ));
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 256,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x0008_0001),
        ..ProptestConfig::default()
    })]

    /// No input panics: random bytes as the YAML, and as the image.
    #[test]
    fn random_bytes_never_panic(yaml in proptest::collection::vec(any::<u8>(), 0..200),
                                img in proptest::collection::vec(any::<u8>(), 0..200)) {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("x.pgm"), &img).unwrap();
        let y = dir.path().join("a.yaml");
        std::fs::write(&y, &yaml).unwrap();
        let _ = OccupancyGrid::load(&y);
        std::fs::write(&y, "image: x.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n").unwrap();
        let _ = OccupancyGrid::load(&y);
    }

    /// Random values in the fields: an error or a valid map, never a panic.
    #[test]
    fn random_fields_never_panic(res in prop_oneof![Just(".nan".to_string()), any::<f64>().prop_map(|v| v.to_string())],
                                 occ in any::<f64>(), free in any::<f64>(),
                                 yaw in prop_oneof![Just(0.0), any::<f64>()],
                                 negate in -2i64..4) {
        let dir = tempfile::tempdir().unwrap();
        let (w, h, px) = pixels();
        std::fs::write(dir.path().join("m.pgm"), pgm_p5(w, h, &px)).unwrap();
        let y = dir.path().join("a.yaml");
        std::fs::write(&y, format!("image: m.pgm\nresolution: {res}\norigin: [0, 0, {yaw}]\n\
                                    occupied_thresh: {occ}\nfree_thresh: {free}\nnegate: {negate}\n")).unwrap();
        if let Ok(g) = OccupancyGrid::load(&y) {
            prop_assert!(g.resolution() > 0.0 && g.resolution().is_finite());
            prop_assert_eq!(g.cells().len(), 15);
        }
    }
}

/// `from_image` is public: images with a zero width or height (of every
/// pixel type the loader converts) are typed errors, never a panic.
#[test]
fn empty_images_are_typed_errors() {
    use image::{DynamicImage, GrayImage, RgbImage, RgbaImage};
    let meta = lbcbf_map::MapMeta::parse(
        "image: x.pgm\nresolution: 0.05\norigin: [0, 0, 0]\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
        Path::new("x.yaml"),
    )
    .unwrap();
    for (w, h) in [(0, 0), (0, 5), (5, 0)] {
        for img in [
            DynamicImage::ImageLuma8(GrayImage::new(w, h)),
            DynamicImage::ImageRgb8(RgbImage::new(w, h)),
            DynamicImage::ImageRgba8(RgbaImage::new(w, h)),
        ] {
            let e = OccupancyGrid::from_image(&meta, &img).unwrap_err();
            assert!(
                matches!(
                    e,
                    MapError::InvalidSetting(lbcbf_validate::InvalidSetting { name: "cells", .. })
                ),
                "{w} x {h}: {e:?}"
            );
        }
    }
}

/// A map image is capped by its header, before any pixel is decoded: a
/// 40-byte file that declares 100,000 x 100,000 pixels (10^10 cells, 10 GB
/// of cells) is `TooManyCells` under the default cap, and a real image is
/// refused by a cap one below its pixel count and loaded at its count.
#[test]
fn the_cell_cap_is_checked_from_the_image_header() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("huge.pgm"), b"P5\n100000 100000\n255\n").unwrap();
    let y = write(dir.path(), "huge", &format!("image: huge.pgm\n{META}"));
    match OccupancyGrid::load(&y) {
        Err(MapError::TooManyCells {
            path,
            width,
            height,
            cells,
            limit,
        }) => {
            assert!(path.ends_with("huge.pgm"));
            assert_eq!((width, height, cells), (100_000, 100_000, 10_000_000_000));
            assert_eq!(limit, OccupancyGrid::MAX_CELLS);
        }
        other => panic!("{other:?}"),
    }
    let (w, h, px) = pixels();
    std::fs::write(dir.path().join("m.pgm"), pgm_p5(w, h, &px)).unwrap();
    let y = write(dir.path(), "small", &format!("image: m.pgm\n{META}"));
    let n = (w * h) as u64;
    assert!(matches!(
        OccupancyGrid::load_capped(&y, n - 1),
        Err(MapError::TooManyCells { cells, limit, .. }) if cells == n && limit == n - 1
    ));
    assert_eq!(OccupancyGrid::load_capped(&y, n).unwrap().width(), w);
}
