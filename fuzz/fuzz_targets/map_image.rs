//! A map's image (PGM or PNG) on hostile bytes, decoded as the map loader
//! does and classified into cells in each of map_server's modes: a grid
//! of the image's size or a typed error, never a panic.
#![no_main]

use lbcbf_map::{MapMeta, MapMode, OccupancyGrid};
use libfuzzer_sys::fuzz_target;

const YAML: &str = "image: map.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.25\n";

fuzz_target!(|data: &[u8]| {
    let Ok(reader) = image::ImageReader::new(std::io::Cursor::new(data)).with_guessed_format()
    else {
        return;
    };
    let mut reader = reader;
    // a hostile header must not make the decoder allocate without bound
    let mut limits = image::Limits::default();
    limits.max_alloc = Some(64 << 20);
    reader.limits(limits);
    let Ok(img) = reader.decode() else {
        return;
    };
    let Ok(mut meta) = MapMeta::parse(YAML, std::path::Path::new("fuzz/map.yaml")) else {
        return;
    };
    for mode in [MapMode::Trinary, MapMode::Scale, MapMode::Raw] {
        meta.mode = mode;
        if let Ok(grid) = OccupancyGrid::from_image(&meta, &img) {
            assert_eq!(
                (grid.width(), grid.height()),
                (img.width() as usize, img.height() as usize)
            );
        }
    }
});
