//! A world's JSON on hostile text: a validated world or a typed error,
//! never a panic; an accepted world's JSON reads back to the same world.
#![no_main]

use lbcbf_geometry::World;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data)
        && let Ok(world) = World::from_json(text)
    {
        let back = World::from_json(&world.to_json()).expect("its own JSON is a world");
        assert_eq!(back, world);
    }
});
