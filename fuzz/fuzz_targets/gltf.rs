//! The glTF loader on arbitrary bytes: as a `.glb` when they start with the binary
//! container's magic, as a `.gltf` (JSON) otherwise.
#![no_main]

mod common;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let name = if data.starts_with(b"glTF") {
        "s.glb"
    } else {
        "s.gltf"
    };
    common::load(name, data);
});
