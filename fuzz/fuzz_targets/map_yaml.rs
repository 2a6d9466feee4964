//! map_server YAML on hostile text: a map's metadata or a typed error
//! naming the file, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = lbcbf_map::MapMeta::parse(text, std::path::Path::new("fuzz/map.yaml"));
    }
});
