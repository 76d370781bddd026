//! The depth-first walk of the node hierarchy: world matrices, meshes placed once or
//! instanced, and the first camera met.

use super::element_name;
use super::lights::FoundLight;
use crate::camera::Camera;
use crate::load::{LoadError, Parts};
use crate::mesh;
use crate::scene::{INHERIT, ObjectMaterials};
use glam::{Affine3A, Mat4, Vec3};
use raylab_geom::{PrimitiveSet, Transform};
use std::collections::HashMap;
use std::sync::Arc;

/// The walk's state.
pub(super) struct Loader<'a> {
    pub(super) file: &'a str,
    pub(super) buffers: Vec<Vec<u8>>,
    pub(super) parts: Parts,
    pub(super) lights: Vec<FoundLight>,
    /// Index of the glTF default material, once a primitive without one needs it.
    pub(super) default_material: Option<u32>,
    /// How many nodes of the walked hierarchy refer to each mesh.
    pub(super) mesh_uses: Vec<usize>,
    /// The object made of each mesh that more than one node refers to.
    pub(super) mesh_objects: HashMap<usize, u32>,
}

/// Counts, into `uses`, the nodes under `node` (itself included) that refer to each mesh.
pub(super) fn count_mesh_uses(node: &gltf::Node, uses: &mut [usize], depth: usize) {
    if depth > MAX_NODE_DEPTH {
        return;
    }
    if let Some(m) = node.mesh() {
        uses[m.index()] += 1;
    }
    for child in node.children() {
        count_mesh_uses(&child, uses, depth + 1);
    }
}

/// Node hierarchies deeper than this are refused: they are cycles (which the format
/// forbids but a malformed file can contain) or nothing a real file has.
const MAX_NODE_DEPTH: usize = 256;

impl Loader<'_> {
    pub(super) fn walk(
        &mut self,
        node: &gltf::Node,
        parent: Mat4,
        depth: usize,
    ) -> Result<(), LoadError> {
        let place = element_name("node", Some(node.index()), node.name());
        if depth > MAX_NODE_DEPTH {
            return Err(LoadError::at(
                self.file,
                place,
                format!("node hierarchy deeper than {MAX_NODE_DEPTH} (a cycle?)"),
            ));
        }
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        if !world.is_finite() {
            return Err(LoadError::at(self.file, place, "NaN or infinite transform"));
        }
        if let Some(mesh) = node.mesh() {
            if self.mesh_uses[mesh.index()] > 1 {
                let object = self.object_of(&mesh)?;
                let transform = Transform::new(Affine3A::from_mat4(world))
                    .map_err(|_| LoadError::at(self.file, &place, "transform is not invertible"))?;
                self.parts.add_instance(object, transform, INHERIT);
            } else {
                for prim in mesh.primitives() {
                    self.primitive(&mesh, &prim, &world)?;
                }
            }
        }
        if let Some(light) = node.light() {
            self.light(&light, &world, &place);
        }
        if let Some(camera) = node.camera()
            && self.parts.camera.is_none()
        {
            match camera.projection() {
                gltf::camera::Projection::Perspective(p) => {
                    let eye = world.transform_point3(Vec3::ZERO);
                    let forward = world.transform_vector3(-Vec3::Z);
                    let up = world.transform_vector3(Vec3::Y);
                    self.parts.camera = Some(Camera {
                        eye,
                        target: eye + forward,
                        up,
                        vfov_deg: p.yfov().to_degrees(),
                    });
                }
                gltf::camera::Projection::Orthographic(_) => self.parts.notes.push(format!(
                    "{place}: orthographic camera replaced by a pinhole one"
                )),
            }
        }
        for child in node.children() {
            self.walk(&child, world, depth + 1)?;
        }
        Ok(())
    }

    /// The object of a mesh that several nodes refer to: its primitives read once, in
    /// the mesh's own frame.
    fn object_of(&mut self, mesh: &gltf::Mesh) -> Result<u32, LoadError> {
        if let Some(&k) = self.mesh_objects.get(&mesh.index()) {
            return Ok(k);
        }
        // The primitives are read as the placed ones are, into the parts, and moved out.
        let (tris, mats) = (
            std::mem::take(&mut self.parts.triangles),
            std::mem::take(&mut self.parts.triangle_materials),
        );
        let read = mesh
            .primitives()
            .try_for_each(|prim| self.primitive(mesh, &prim, &Mat4::IDENTITY));
        let own = std::mem::replace(&mut self.parts.triangles, tris);
        let own_materials = std::mem::replace(&mut self.parts.triangle_materials, mats);
        read?;
        let place = element_name("mesh", Some(mesh.index()), mesh.name());
        let closed = mesh::is_closed(&own);
        let prims = PrimitiveSet::new(own, Vec::new())
            .map_err(|e| LoadError::at(self.file, &place, e.to_string()))?;
        self.parts.objects.push(Arc::new(prims));
        self.parts.object_materials.push(ObjectMaterials {
            prims: own_materials,
            objects: Vec::new(),
        });
        self.parts.objects_closed.push(closed);
        let k = self.parts.objects.len() as u32 - 1;
        self.mesh_objects.insert(mesh.index(), k);
        Ok(k)
    }
}
