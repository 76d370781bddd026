//! Loading glTF and GLB files built in the tests, and the errors of malformed ones.

use super::buffers::{decode_base64, percent_decode};
use crate::load::testutil::*;
use glam::Vec3;

/// Three vertices of a right triangle and its indices, little-endian: 36 + 6 bytes,
/// padded to 44.
fn triangle_bin(z: f32) -> Vec<u8> {
    let mut b = Vec::new();
    for p in [[0.0f32, 0.0, z], [1.0, 0.0, z], [0.0, 1.0, z]] {
        for c in p {
            b.extend(c.to_le_bytes());
        }
    }
    for i in [0u16, 1, 2] {
        b.extend(i.to_le_bytes());
    }
    b.extend([0, 0]);
    b
}

/// A glTF document around [`triangle_bin`]: one mesh under a translated, scaled
/// node, a mirror material, a transmissive one (unused), a point light and a camera.
fn document(buffer_uri: Option<&str>, count: u32, max_index: u32) -> String {
    let uri = buffer_uri
        .map(|u| format!(r#""uri": "{u}","#))
        .unwrap_or_default();
    format!(
        r#"{{
  "asset": {{"version": "2.0"}},
  "extensionsUsed": ["KHR_lights_punctual", "KHR_materials_transmission", "KHR_materials_ior"],
  "extensions": {{"KHR_lights_punctual": {{"lights": [
{{"type": "point", "color": [1, 0.5, 0.5], "intensity": 20}},
{{"type": "point", "intensity": 10}}
  ]}}}},
  "scene": 0,
  "scenes": [{{"nodes": [0, 2, 3]}}],
  "nodes": [
{{"name": "parent", "translation": [10, 0, 0], "children": [1]}},
{{"mesh": 0, "scale": [2, 2, 2]}},
{{"extensions": {{"KHR_lights_punctual": {{"light": 0}}}}, "translation": [0, 5, 0]}},
{{"camera": 0, "translation": [0, 0, 9], "extensions": {{"KHR_lights_punctual": {{"light": 1}}}}}}
  ],
  "cameras": [{{"type": "perspective", "perspective": {{"yfov": 0.5, "znear": 0.1}}}}],
  "materials": [
{{"name": "mirror", "pbrMetallicRoughness": {{"baseColorFactor": [0.9, 0.9, 0.9, 1], "metallicFactor": 1, "roughnessFactor": 0}}}},
{{"name": "glass", "pbrMetallicRoughness": {{"metallicFactor": 0, "roughnessFactor": 0}},
  "extensions": {{"KHR_materials_transmission": {{"transmissionFactor": 1}}, "KHR_materials_ior": {{"ior": 1.33}}}}}}
  ],
  "meshes": [{{"name": "tri", "primitives": [{{"attributes": {{"POSITION": 0}}, "indices": 1, "material": 0}}]}}],
  "accessors": [
{{"bufferView": 0, "componentType": 5126, "count": {count}, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}},
{{"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR", "max": [{max_index}], "min": [0]}}
  ],
  "bufferViews": [
{{"buffer": 0, "byteOffset": 0, "byteLength": 36}},
{{"buffer": 0, "byteOffset": 36, "byteLength": 6}}
  ],
  "buffers": [{{{uri} "byteLength": 44}}]
}}"#
    )
}

/// A GLB container of `json` and `bin`.
fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
    let mut j = json.as_bytes().to_vec();
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    let total = 12 + 8 + j.len() + 8 + bin.len();
    let mut out = b"glTF".to_vec();
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((j.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(j);
    out.extend((bin.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(bin);
    out
}

#[test]
fn nodes_materials_lights_and_camera() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "tri.bin", triangle_bin(0.0));
    let a = load_ok(&write(
        dir.path(),
        "a.gltf",
        document(Some("tri.bin"), 3, 2),
    ))
    .unwrap();
    let b = load_ok(&write(
        dir.path(),
        "b.glb",
        glb(&document(None, 3, 2), &triangle_bin(0.0)),
    ))
    .unwrap();
    for s in [&a, &b] {
        let t = s.prims.triangles();
        assert_eq!(t.len(), 1);
        assert_eq!(
            t[0].v,
            [
                Vec3::new(10.0, 0.0, 0.0),
                Vec3::new(12.0, 0.0, 0.0),
                Vec3::new(10.0, 2.0, 0.0)
            ]
        );
        let mirror = s.materials[s.prim_materials[0] as usize];
        assert_eq!(
            (mirror.diffuse, mirror.reflectance, mirror.transmission),
            (0.0, 1.0, 0.0)
        );
        assert_eq!(mirror.color, Vec3::splat(0.9));
        let glass = s.materials[1];
        assert_eq!(
            (glass.transmission, glass.ior, glass.diffuse),
            (1.0, 1.33, 0.0)
        );
        assert!(
            glass.reflectance > 0.0 && glass.reflectance < 0.05,
            "{glass:?}"
        );
        assert_eq!(s.lights.len(), 2);
        assert_eq!(s.lights[0].position, Vec3::new(0.0, 5.0, 0.0));
        assert_eq!(s.lights[0].intensity, Vec3::new(1.0, 0.5, 0.5));
        assert_eq!(s.lights[1].intensity, Vec3::splat(0.5));
        assert_eq!(s.camera.eye, Vec3::new(0.0, 0.0, 9.0));
        assert!((s.camera.vfov_deg - 0.5f32.to_degrees()).abs() < 1e-4);
        assert!(s.notes.is_empty(), "{:?}", s.notes);
    }
    assert_eq!(
        decode_base64("aGVsbG8gd29ybGQ="),
        Some(b"hello world".to_vec())
    );
    assert_eq!(decode_base64("aGk"), Some(b"hi".to_vec()));
    assert_eq!(decode_base64("a$"), None);
    assert_eq!(percent_decode("my%20mesh.bin"), "my mesh.bin");
}

#[test]
fn data_uris_load() {
    let dir = tempfile::tempdir().unwrap();
    let bin = triangle_bin(1.0);
    // Encode with a tiny test-only encoder, and check the decoder inverts it.
    const A: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut b64 = String::new();
    for chunk in bin.chunks(3) {
        let n = chunk.iter().fold(0u32, |acc, &c| (acc << 8) | c as u32) << (8 * (3 - chunk.len()));
        for k in 0..=chunk.len() {
            b64.push(A[((n >> (18 - 6 * k)) & 63) as usize] as char);
        }
    }
    assert_eq!(decode_base64(&b64).unwrap(), bin);
    let uri = format!("data:application/octet-stream;base64,{b64}");
    let s = load_ok(&write(dir.path(), "d.gltf", document(Some(&uri), 3, 2))).unwrap();
    assert_eq!(s.prims.triangles()[0].v[0], Vec3::new(10.0, 0.0, 2.0));
}

#[test]
fn bad_input_names_the_element() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "tri.bin", triangle_bin(0.0));
    let mut nan = triangle_bin(0.0);
    nan[4..8].copy_from_slice(&f32::NAN.to_le_bytes());
    write(dir.path(), "nan.bin", nan);
    write(dir.path(), "short.bin", &triangle_bin(0.0)[..20]);
    let mut big_index = triangle_bin(0.0);
    big_index[38..40].copy_from_slice(&7u16.to_le_bytes());
    write(dir.path(), "big.bin", big_index);
    let cases = [
        (
            document(Some("big.bin"), 3, 7),
            "mesh 0 'tri' primitive 0",
            "index 7 out of range (3 vertices)",
        ),
        (
            document(Some("nan.bin"), 3, 2),
            "mesh 0 'tri' primitive 0",
            "vertex 0: NaN or infinite",
        ),
        (
            document(Some("short.bin"), 3, 2),
            "buffer 0",
            "declares 44 bytes but has 20",
        ),
        (document(Some("gone.bin"), 3, 2), "buffer 0", "cannot read"),
        (
            document(Some("tri.bin"), 9, 2),
            "POSITION accessor 0",
            "needs 108 bytes of buffer view 0",
        ),
        (
            document(Some("tri.bin"), 0, 2),
            "POSITION accessor 0",
            "has no elements",
        ),
        (
            document(Some("http://example.invalid/x.bin"), 3, 2),
            "buffer 0",
            "not a local file",
        ),
        (
            "{\"asset\": {\"version\": \"2.0\"}, \"nodes\": [{\"mesh\": 4}]}".into(),
            "",
            "malformed glTF",
        ),
        ("{\"asset\": ".into(), "", "malformed glTF"),
        (
            "{\"asset\": {\"version\": \"2.0\"}}".into(),
            "",
            "empty mesh",
        ),
    ];
    for (json, place, what) in cases {
        let e = load_err(&write(dir.path(), "bad.gltf", &json));
        assert!(e.contains(place) && e.contains(what), "{what}: {e}");
    }
    let e = load_err(&write(dir.path(), "bad.glb", b"glTF\x02\0\0\0\xff\0\0\0"));
    assert!(e.contains("malformed glTF"), "{e}");
}

#[test]
fn gltf_1_files_are_refused_as_such() {
    let dir = tempfile::tempdir().unwrap();
    // glTF 1.0 keeps its meshes, materials and nodes in maps, not arrays.
    let v1 = r#"{"asset": {"version": "1.0"}, "meshes": {"m": {"primitives": []}}, "scene": "s"}"#;
    let e = load_err(&write(dir.path(), "old.gltf", v1));
    assert!(e.contains("a glTF 1.0 file: only glTF 2.0 is read"), "{e}");
    let mut glb = b"glTF".to_vec();
    glb.extend_from_slice(&1u32.to_le_bytes());
    glb.extend_from_slice(&20u32.to_le_bytes());
    glb.extend_from_slice(&[0; 8]);
    let e = load_err(&write(dir.path(), "old.glb", glb));
    assert!(e.contains("only glTF 2.0 is read"), "{e}");
    let e = load_err(&write(
        dir.path(),
        "bad.gltf",
        r#"{"asset": {"version": "2.0"}, "meshes": 3}"#,
    ));
    assert!(e.contains("malformed glTF"), "{e}");
}

#[test]
fn a_mesh_that_several_nodes_use_is_one_object_with_an_instance_per_node() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "tri.bin", triangle_bin(0.0));
    let json = document(Some("tri.bin"), 3, 2)
        .replace(r#""nodes": [0, 2, 3]"#, r#""nodes": [0, 2, 3, 4]"#)
        .replace(
            r#"{"camera": 0, "translation": [0, 0, 9], "extensions": {"KHR_lights_punctual": {"light": 1}}}"#,
            r#"{"camera": 0, "translation": [0, 0, 9], "extensions": {"KHR_lights_punctual": {"light": 1}}},
{"mesh": 0, "translation": [0, 0, -3], "scale": [1, -1, 1]}"#,
        );
    let s = load_ok(&write(dir.path(), "two.gltf", json)).unwrap();
    assert!(s.prims.triangles().is_empty());
    assert_eq!((s.prims.objects().len(), s.prims.instances().len()), (1, 2));
    assert_eq!(s.prims.flat_len(), 2);
    let flat = s.flattened().unwrap();
    let t = flat.prims.triangles();
    // The first node's placement, as the flattening path gives it; the second mirrored
    // in y, its winding swapped back.
    assert_eq!(
        t[0].v,
        [
            Vec3::new(10.0, 0.0, 0.0),
            Vec3::new(12.0, 0.0, 0.0),
            Vec3::new(10.0, 2.0, 0.0)
        ]
    );
    assert_eq!(
        t[1].v,
        [
            Vec3::new(0.0, 0.0, -3.0),
            Vec3::new(0.0, -1.0, -3.0),
            Vec3::new(1.0, 0.0, -3.0)
        ]
    );
    let mirror = s.materials[s.material_of(1) as usize];
    assert_eq!(mirror.reflectance, 1.0);
}
