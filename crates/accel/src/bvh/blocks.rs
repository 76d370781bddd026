//! The wide form's triangles copied, in the order of the leaves' primitive ids, into
//! blocks of four stored lane by lane ([`TriBlock`]): position `p` of the id list is
//! lane `p % 4` of block `p / 4`, so a leaf (a range of ids) is a range of lanes over a
//! few blocks (one to three for the default eight primitives at most) and needs no index
//! of its own. A leaf's triangles are then tested four
//! at a time from memory laid out in leaf order: no lookup of each id in the primitive
//! set, no branch per primitive on its kind. The stream costs what the scene's own
//! triangle array does (36 bytes a triangle plus the block's ids), so the structure's
//! working set does not grow. Spheres keep their lane empty and are tested by id. The
//! blocks answer exactly as the scalar kernel does ([`TriBlock::watertight`]); the
//! Möller–Trumbore kernel has no lane version and is tested by id.

use crate::prims::PrimitiveSet;
use raylab_geom::block::{LANES, TriBlock};
use rayon::prelude::*;

/// Four positions of the leaves' id list: their triangles and ids.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LeafBlock {
    pub tris: TriBlock,
    /// The primitive ids at the four positions (the last repeated past the list's end).
    pub ids: [u32; LANES],
    /// Bit `i` set when position `i` holds a triangle (not a sphere, not past the end).
    pub triangles: u32,
}

/// The blocks of an id list.
#[derive(Clone, Debug, Default)]
pub struct Blocks {
    pub blocks: Vec<LeafBlock>,
}

impl Blocks {
    /// The blocks of `prim_ids`, in its order, made on the caller's rayon pool.
    pub fn new(prim_ids: &[u32], prims: &PrimitiveSet) -> Self {
        let triangles = prims.triangles();
        // Each block is made from its own ids alone, so making them on the caller's pool
        // gives the same blocks in the same order.
        let blocks = prim_ids
            .par_chunks(LANES)
            .map(|ids| {
                let tri = |&id: &u32| triangles.get(id as usize).copied();
                // A sphere's lane holds a triangle of the block (or of the scene) that its
                // mask hides; `TriBlock::new` pads past the end the same way.
                let filler = ids
                    .iter()
                    .rev()
                    .find_map(tri)
                    .or_else(|| triangles.first().copied())
                    .unwrap_or(raylab_geom::Triangle {
                        v: [raylab_geom::Vec3::ZERO; 3],
                    });
                let stored: [_; LANES] =
                    std::array::from_fn(|l| ids.get(l).and_then(tri).unwrap_or(filler));
                LeafBlock {
                    tris: TriBlock::new(&stored[..ids.len()]),
                    ids: std::array::from_fn(|l| ids[l.min(ids.len() - 1)]),
                    triangles: (0..ids.len())
                        .filter(|&l| tri(&ids[l]).is_some())
                        .fold(0, |m, l| m | 1 << l),
                }
            })
            .collect();
        Blocks { blocks }
    }

    /// Bytes of the blocks.
    pub fn bytes(&self) -> usize {
        std::mem::size_of_val(self.blocks.as_slice())
    }
}
