//! glTF 2.0 (`.gltf` with external or embedded base64 buffers, `.glb`) through `gltf`.
//!
//! The default scene (or the first, or every root node when there is none) is walked
//! depth-first in node order; a mesh that one node refers to has its primitives
//! transformed by the node's world matrix into the scene's own triangles, and a mesh
//! that several nodes refer to becomes one object, read once in its own frame, with an
//! instance per node (the node's world matrix as its transform). Triangles, strips and
//! fans are read; points and lines are skipped and noted. Triangle ids follow node
//! order, then primitive order, then index order; instances' triangles follow all of
//! those, in node order. Textures are ignored and noted. Buffers are read by this module
//! (the crate's `import` feature would also decode every image, which tracing never uses).
//!
//! Materials follow the PBR-to-Whitted table of [`from_pbr`].
//!
//! `KHR_lights_punctual` point and spot lights become point lights at their node's
//! position (a spot's cone is dropped and noted); a directional light becomes a point
//! light far away against its direction (noted). Light strength is relative: the
//! brightest light gets its colour as intensity and the others scale with their
//! `intensity`, because Whitted lights have no units. The first camera met in the walk is
//! the scene's camera (perspective `yfov`; an orthographic camera is replaced by the
//! framing camera and noted).
//!
//! `buffers.rs` reads the buffers, `walk.rs` walks the node hierarchy, `mesh.rs` reads a
//! mesh primitive's triangles, `material.rs` and `lights.rs` convert materials and lights.

mod buffers;
mod lights;
mod material;
mod mesh;
#[cfg(test)]
mod tests;
mod walk;

pub use material::from_pbr;

use super::{LoadError, Parts};
use buffers::load_buffers;
use glam::Mat4;
use std::path::Path;
use walk::Loader;

/// Refuses a primitive attribute naming an accessor that does not exist.
fn check_attribute_indices(json: &gltf::json::Root, file: &str) -> Result<(), LoadError> {
    for (m, mesh) in json.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            for index in prim.attributes.values() {
                if index.value() >= json.accessors.len() {
                    return Err(LoadError::at(
                        file,
                        format!("mesh {m} primitive {p}"),
                        format!(
                            "attribute accessor {} out of range ({} accessors)",
                            index.value(),
                            json.accessors.len()
                        ),
                    ));
                }
            }
        }
    }
    Ok(())
}

/// Whether `bytes` declare glTF 1.0: a GLB header of version 1, or an `asset.version` (or
/// a top-level `version`, as some 1.0 writers put it) that starts with 1. The gltf crate
/// reads 2.0 only and says nothing that would tell a user why.
fn is_gltf_1(bytes: &[u8]) -> bool {
    if bytes.len() >= 8 && &bytes[..4] == b"glTF" {
        return u32::from_le_bytes([bytes[4], bytes[5], bytes[6], bytes[7]]) == 1;
    }
    let text = String::from_utf8_lossy(bytes);
    text.match_indices("\"version\"").any(|(i, key)| {
        let rest = text[i + key.len()..].trim_start();
        rest.strip_prefix(':')
            .map(|r| r.trim_start().trim_start_matches('"'))
            .is_some_and(|v| v.starts_with('1'))
    })
}

/// Loads a `.gltf` or `.glb` file.
pub fn load(path: &Path, file: &str) -> Result<Parts, LoadError> {
    let bytes =
        std::fs::read(path).map_err(|e| LoadError::new(file, format!("cannot read: {e}")))?;
    let malformed = |e: gltf::Error| {
        if is_gltf_1(&bytes) {
            LoadError::new(file, "a glTF 1.0 file: only glTF 2.0 is read".to_owned())
        } else {
            LoadError::new(file, format!("malformed glTF: {e}"))
        }
    };
    // gltf-json 1.4's validation indexes the accessor list by a primitive's POSITION
    // index before checking it (mesh.rs, `primitive_validate_hook`), so an index out of
    // range panicked: found by the loader fuzz tests. Check the indices first.
    let unchecked = gltf::Gltf::from_slice_without_validation(&bytes).map_err(malformed)?;
    check_attribute_indices(unchecked.document.as_json(), file)?;
    let gltf = gltf::Gltf {
        document: gltf::Document::from_json(unchecked.document.into_json()).map_err(malformed)?,
        blob: unchecked.blob,
    };
    let dir = path.parent().unwrap_or(Path::new("."));
    let buffers = load_buffers(&gltf, dir, file)?;
    let mut loader = Loader {
        file,
        buffers,
        parts: Parts::default(),
        lights: Vec::new(),
        default_material: None,
        mesh_uses: vec![0; gltf.document.meshes().len()],
        mesh_objects: std::collections::HashMap::new(),
    };
    for m in gltf.document.materials() {
        loader.parts.materials.push(from_pbr(&m));
        if m.pbr_metallic_roughness().base_color_texture().is_some() {
            loader.parts.notes.push(format!(
                "material {}: textures are ignored",
                element_name("", m.index(), m.name())
            ));
        }
    }
    let scene = gltf
        .document
        .default_scene()
        .or_else(|| gltf.document.scenes().next());
    let roots: Vec<gltf::Node> = match &scene {
        Some(s) => s.nodes().collect(),
        None => {
            let mut is_child = vec![false; gltf.document.nodes().len()];
            for n in gltf.document.nodes() {
                for c in n.children() {
                    is_child[c.index()] = true;
                }
            }
            gltf.document
                .nodes()
                .filter(|n| !is_child[n.index()])
                .collect()
        }
    };
    for node in &roots {
        walk::count_mesh_uses(node, &mut loader.mesh_uses, 0);
    }
    for node in roots {
        loader.walk(&node, Mat4::IDENTITY, 0)?;
    }
    loader.finish_lights();
    Ok(loader.parts)
}

/// `mesh 2 'hull'` or `mesh 2`: how errors and notes name an element.
pub(super) fn element_name(kind: &str, index: Option<usize>, name: Option<&str>) -> String {
    let mut s = kind.to_owned();
    if let Some(i) = index {
        if !s.is_empty() {
            s.push(' ');
        }
        s.push_str(&i.to_string());
    }
    if let Some(n) = name {
        s.push_str(&format!(" '{n}'"));
    }
    s
}
