//! Proptest-driven fuzzing of the scene loaders, the part that runs in CI (the
//! coverage-guided cargo-fuzz targets in `fuzz/` need a sanitizer flag that a stable
//! toolchain takes only with `RUSTC_BOOTSTRAP=1`, and minutes per target, so they are run
//! by hand; see the README): random bytes and mutated valid files for the
//! OBJ, PLY (ascii and binary), glTF (JSON and GLB) and TOML loaders. Any input may be
//! refused with a `LoadError`; none may panic. Inputs are at most a few KiB, so every
//! case is fast.
//!
//! Cases: 256 per test from a fixed seed, each loading one random-bytes and one mutated
//! input (binary PLY: mutated only): 512 loads each for OBJ, ascii PLY, glTF, GLB and
//! TOML, 256 for binary PLY, 2816 in all.

use proptest::prelude::*;
use raylab_scene::{Scene, load_file};
use std::path::Path;

const OBJ: &str = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nvt 0 0\no a\nusemtl red\nf 1/1/1 2/1/1 3/1/1 4/1/1\ng b\nf -4 -3 -2\n";
const MTL: &str = "newmtl red\nKd 1 0 0\nKs 0.5 0.5 0.5\nNs 10\nNi 1.5\nd 0.5\n";
const PLY: &str = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n3 0 0 1\n";
const GLTF: &str = r#"{"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
"nodes": [{"mesh": 0, "translation": [1, 0, 0]}],
"meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
"accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}],
"bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}],
"buffers": [{"uri": "data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAA", "byteLength": 36}]}"#;
const TOML: &str = "background = [0.2, 0.3, 0.4]\n[camera]\neye = [0, 0, 5]\ntarget = [0, 0, 0]\n[materials.red]\ncolor = [1, 0, 0]\n[[mesh]]\nsource = \"t.obj\"\nmaterial = \"red\"\ntranslate = [1, 0, 0]\nscale = 2\n[[sphere]]\ncenter = [0, 0, -3]\nradius = 0.5\n[[light]]\nposition = [0, 5, 0]\nintensity = [10, 10, 10]\n";

/// Binary little-endian PLY: one triangle of doubles.
fn ply_binary() -> Vec<u8> {
    let mut b = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty double x\nproperty double y\nproperty double z\nelement face 1\nproperty list uchar uint vertex_indices\nend_header\n".to_vec();
    for p in [[0.0f64, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
        for c in p {
            b.extend(c.to_le_bytes());
        }
    }
    b.push(3);
    for i in [0u32, 1, 2] {
        b.extend(i.to_le_bytes());
    }
    b
}

/// A GLB container of [`GLTF`] (its buffer stays a data URI).
fn glb() -> Vec<u8> {
    let mut j = GLTF.as_bytes().to_vec();
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    let mut out = b"glTF".to_vec();
    out.extend(2u32.to_le_bytes());
    out.extend((12 + 8 + j.len() as u32).to_le_bytes());
    out.extend((j.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(j);
    out
}

/// Only a tiny OBJ and `builtin:spheres` resolve, so a mutated TOML file cannot ask for
/// a huge built-in scene and turn a parser test into a generator benchmark.
fn resolve(name: &str, base: &Path) -> Result<Scene, String> {
    match name {
        "builtin:spheres" => raylab_datasets::resolve(name).map_err(|e| e.to_string()),
        "t.obj" => load_file(&base.join("t.obj"), &|_: &str, _: &Path| Err("no".into()))
            .map_err(|e| e.to_string()),
        _ => Err(format!("unknown scene '{name}'")),
    }
}

/// Writes `bytes` as `name` (beside the OBJ and MTL a seed refers to) and loads it: an
/// error is fine, a panic fails the case.
fn load(name: &str, bytes: &[u8]) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("m.mtl"), MTL).unwrap();
    std::fs::write(dir.path().join("t.obj"), OBJ).unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, bytes).unwrap();
    if let Ok(scene) = load_file(&path, &resolve) {
        // What loads must be usable: one material per primitive, all in range.
        scene.validate().unwrap();
    }
}

/// A seed file with up to 8 edits: byte flips, inserted bytes (often digits, signs and
/// separators, which steer parsers to their number paths), deletions and a truncation.
fn mutated(seed: Vec<u8>) -> impl Strategy<Value = Vec<u8>> {
    let edit = (
        0u8..4,
        any::<prop::sample::Index>(),
        prop_oneof![
            any::<u8>(),
            prop::sample::select(b"0123456789-+.eE \n/#[]{},:\"".to_vec())
        ],
    );
    prop::collection::vec(edit, 0..8).prop_map(move |edits| {
        let mut b = seed.clone();
        for (kind, at, byte) in edits {
            let i = at.index(b.len() + 1);
            match kind {
                0 if i < b.len() => b[i] = byte,
                1 => b.insert(i, byte),
                2 if i < b.len() => {
                    b.remove(i);
                }
                3 => b.truncate(i),
                _ => {}
            }
        }
        b
    })
}

fn random_bytes() -> impl Strategy<Value = Vec<u8>> {
    prop::collection::vec(any::<u8>(), 0..2048)
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 256,
        rng_seed: proptest::test_runner::RngSeed::Fixed(9),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn obj_never_panics(random in random_bytes(), edited in mutated(OBJ.into())) {
        load("s.obj", &random);
        load("s.obj", &edited);
    }

    #[test]
    fn ply_ascii_never_panics(random in random_bytes(), edited in mutated(PLY.into())) {
        load("s.ply", &random);
        load("s.ply", &edited);
    }

    #[test]
    fn ply_binary_never_panics(edited in mutated(ply_binary())) {
        load("s.ply", &edited);
    }

    #[test]
    fn gltf_never_panics(random in random_bytes(), edited in mutated(GLTF.into())) {
        load("s.gltf", &random);
        load("s.gltf", &edited);
    }

    #[test]
    fn glb_never_panics(random in random_bytes(), edited in mutated(glb())) {
        load("s.glb", &random);
        load("s.glb", &edited);
    }

    #[test]
    fn toml_never_panics(random in random_bytes(), edited in mutated(TOML.into())) {
        load("s.toml", &random);
        load("s.toml", &edited);
    }
}

/// The crash the fuzzing found: a POSITION accessor index out of range panicked inside
/// gltf-json's validation; now it is a load error.
#[test]
fn gltf_position_accessor_out_of_range_is_an_error() {
    let bad = GLTF.replace(r#""POSITION": 0"#, r#""POSITION": 7"#);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.gltf");
    std::fs::write(&path, bad).unwrap();
    let err = load_file(&path, &resolve).unwrap_err().to_string();
    assert!(err.contains("accessor 7 out of range"), "{err}");
}

#[test]
fn the_seeds_load() {
    for (name, bytes) in [
        ("s.obj", OBJ.as_bytes().to_vec()),
        ("s.ply", PLY.as_bytes().to_vec()),
        ("b.ply", ply_binary()),
        ("s.gltf", GLTF.as_bytes().to_vec()),
        ("s.glb", glb()),
        ("s.toml", TOML.as_bytes().to_vec()),
    ] {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("m.mtl"), MTL).unwrap();
        std::fs::write(dir.path().join("t.obj"), OBJ).unwrap();
        let path = dir.path().join(name);
        std::fs::write(&path, &bytes).unwrap();
        let scene = load_file(&path, &resolve).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(
            !scene.prims.is_empty(),
            "{name}: the mutations start from a real scene"
        );
    }
}
