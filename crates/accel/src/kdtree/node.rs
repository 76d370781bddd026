//! The traversal form of a k-d tree: 8-byte nodes in depth-first order and one array of
//! primitive ids, as pbrt-v3's `KdAccelNode`. Both builders write through [`FlatTree`], so
//! the layout is decided in this file only.

use crate::sah::SahNode;
use raylab_geom::Aabb;

/// The largest child index or leaf primitive count the 30-bit field of a node can hold.
const MAX_FIELD: usize = (1 << 30) - 1;

/// The low two bits of `tag` on a leaf; interior nodes store their split axis there.
const LEAF_TAG: u32 = 3;

/// One node of the flat tree: 8 bytes, two `u32` words (pbrt-v3 `KdAccelNode`).
///
/// - `tag`: bits 0–1 are the split axis (0, 1, 2) of an interior node or 3 for a leaf;
///   bits 2–31 are the index of the above child (interior; the below child is always
///   the next node) or the number of primitives (leaf).
/// - `data`: the split position as `f32` bits (interior); the primitive id itself when a
///   leaf holds exactly one (pbrt-v3's `onePrimitive`, which saves an indirection);
///   otherwise the offset of the leaf's first id in the tree's id array.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct KdNode {
    data: u32,
    tag: u32,
}

impl KdNode {
    /// Whether this is a leaf.
    #[inline(always)]
    pub fn is_leaf(&self) -> bool {
        self.tag & 3 == LEAF_TAG
    }

    /// The split axis of an interior node.
    #[inline(always)]
    pub fn axis(&self) -> usize {
        (self.tag & 3) as usize
    }

    /// The split position of an interior node.
    #[inline(always)]
    pub fn split(&self) -> f32 {
        f32::from_bits(self.data)
    }

    /// Index of the above child of an interior node (the below child is the next node).
    #[inline(always)]
    pub fn above_child(&self) -> u32 {
        self.tag >> 2
    }

    /// Number of primitives in a leaf.
    #[inline(always)]
    pub fn prim_count(&self) -> u32 {
        self.tag >> 2
    }

    /// The primitive ids of a leaf, from the node itself or from the tree's id array.
    #[inline(always)]
    pub fn leaf_prims<'a>(&'a self, ids: &'a [u32]) -> &'a [u32] {
        match self.prim_count() {
            1 => std::slice::from_ref(&self.data),
            n => &ids[self.data as usize..self.data as usize + n as usize],
        }
    }

    /// Both words as stored, for tests that fingerprint a tree's exact layout.
    #[cfg(test)]
    pub(super) fn words(&self) -> [u32; 2] {
        [self.tag, self.data]
    }
}

/// The flat tree under construction and, once built, as traversed: nodes in depth-first
/// order with the below child of every interior node right after it.
#[derive(Clone, Debug, Default)]
pub(super) struct FlatTree {
    /// The nodes; the root is node 0.
    pub nodes: Vec<KdNode>,
    /// Primitive ids of leaves with two or more primitives.
    pub ids: Vec<u32>,
    pub interiors: u64,
    pub leaves: u64,
    /// Primitive references stored in leaves.
    pub prim_refs: u64,
    /// Depth of the deepest leaf (the root is at depth 0).
    pub depth: u32,
}

impl FlatTree {
    /// Appends a leaf holding the primitives `prims` yields, sorted so that the layout is
    /// deterministic. They are collected in the id array itself, so a leaf allocates
    /// nothing of its own.
    pub fn push_leaf(&mut self, prims: impl IntoIterator<Item = u32>, depth: u32) {
        let offset = self.ids.len();
        self.ids.extend(prims);
        let count = self.ids.len() - offset;
        assert!(
            count <= MAX_FIELD,
            "a k-d tree leaf holds at most 2^30 - 1 primitives"
        );
        let data = match count {
            0 => 0,
            1 => self.ids.pop().expect("the leaf's one id"),
            _ => {
                assert!(
                    self.ids.len() <= u32::MAX as usize,
                    "k-d tree id array overflow"
                );
                self.ids[offset..].sort_unstable();
                offset as u32
            }
        };
        self.nodes.push(KdNode {
            data,
            tag: (count as u32) << 2 | LEAF_TAG,
        });
        self.leaves += 1;
        self.prim_refs += count as u64;
        self.depth = self.depth.max(depth);
    }

    /// Appends an interior node whose below child is written next; returns its index for
    /// [`FlatTree::link_above`] once the below subtree is complete.
    pub fn push_interior(&mut self, axis: usize, split: f32) -> usize {
        debug_assert!(axis < 3);
        self.nodes.push(KdNode {
            data: split.to_bits(),
            tag: axis as u32,
        });
        self.interiors += 1;
        self.nodes.len() - 1
    }

    /// Makes the next node written the above child of interior node `index`.
    pub fn link_above(&mut self, index: usize) {
        let above = self.nodes.len();
        assert!(above <= MAX_FIELD, "a k-d tree holds at most 2^30 nodes");
        self.nodes[index].tag |= (above as u32) << 2;
    }

    /// Appends `piece`, a subtree built into a tree of its own with its root at index 0,
    /// so that its root is the next node: its above-child indices move by the nodes
    /// before it and its id offsets by the ids before it, which makes the layout exactly
    /// the one building it in place would have written.
    pub fn append(&mut self, piece: FlatTree) {
        let base = self.nodes.len();
        let id_base = self.ids.len();
        assert!(
            id_base <= u32::MAX as usize - piece.ids.len(),
            "k-d tree id array overflow"
        );
        self.nodes.extend(piece.nodes.into_iter().map(|mut node| {
            if !node.is_leaf() {
                let above = node.above_child() as usize + base;
                assert!(above <= MAX_FIELD, "a k-d tree holds at most 2^30 nodes");
                node.tag = (above as u32) << 2 | node.tag & 3;
            } else if node.prim_count() > 1 {
                // A leaf of one primitive holds the id itself, not an offset.
                node.data += id_base as u32;
            }
            node
        }));
        self.ids.extend(piece.ids);
        self.interiors += piece.interiors;
        self.leaves += piece.leaves;
        self.prim_refs += piece.prim_refs;
        self.depth = self.depth.max(piece.depth);
    }

    /// Every node with the surface area of its cell, as the shared SAH cost function
    /// sees it; `root` is the root's cell.
    pub fn sah_nodes(&self, root: Aabb) -> impl Iterator<Item = SahNode> + '_ {
        let mut stack = if self.nodes.is_empty() {
            vec![]
        } else {
            vec![(0u32, root)]
        };
        std::iter::from_fn(move || {
            let (index, cell) = stack.pop()?;
            let node = self.nodes[index as usize];
            let area = cell.surface_area() as f64;
            if node.is_leaf() {
                return Some(SahNode::Leaf {
                    area,
                    prims: node.prim_count() as usize,
                });
            }
            let (below, above) = cell.split_at(node.axis(), node.split());
            stack.push((node.above_child(), above));
            stack.push((index + 1, below));
            Some(SahNode::Interior { area, boxes: 1 })
        })
    }

    /// Bytes the nodes and ids occupy.
    pub fn bytes(&self) -> u64 {
        (self.nodes.len() * size_of::<KdNode>() + self.ids.len() * size_of::<u32>()) as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use raylab_geom::Vec3;

    #[test]
    fn a_node_is_eight_bytes() {
        assert_eq!(size_of::<KdNode>(), 8);
        assert_eq!(align_of::<KdNode>(), 4);
    }

    #[test]
    fn fields_round_trip_through_the_packing() {
        let mut t = FlatTree::default();
        let root = t.push_interior(2, -1.25);
        t.push_leaf([7], 1);
        t.link_above(root);
        t.push_leaf([9, 3, 5], 1);
        t.push_leaf([], 1);
        let n = t.nodes[root];
        assert!(!n.is_leaf());
        assert_eq!((n.axis(), n.split(), n.above_child()), (2, -1.25, 2));
        let one = t.nodes[1];
        assert!(one.is_leaf());
        assert_eq!(one.leaf_prims(&t.ids), &[7]);
        assert_eq!(t.nodes[2].leaf_prims(&t.ids), &[3, 5, 9]);
        assert_eq!(t.nodes[3].leaf_prims(&t.ids), &[] as &[u32]);
        assert_eq!((t.interiors, t.leaves, t.prim_refs, t.depth), (1, 3, 4, 1));
        assert_eq!(t.bytes(), 4 * 8 + 3 * 4);
    }

    /// Root, leaf, then an interior with a one-id and a three-id leaf: written in place
    /// in `whole`, or its two subtrees written apart and appended in `spliced`.
    #[test]
    fn appended_pieces_are_the_tree_written_in_place() {
        let subtree = |t: &mut FlatTree| {
            let index = t.push_interior(0, 0.5);
            t.push_leaf([4], 2);
            t.link_above(index);
            t.push_leaf([6, 1, 2], 2);
        };
        let mut whole = FlatTree::default();
        let root = whole.push_interior(1, 2.0);
        whole.push_leaf([8, 9], 1);
        whole.link_above(root);
        subtree(&mut whole);

        let mut spliced = FlatTree::default();
        let root = spliced.push_interior(1, 2.0);
        let mut below = FlatTree::default();
        below.push_leaf([8, 9], 1);
        spliced.append(below);
        spliced.link_above(root);
        let mut above = FlatTree::default();
        subtree(&mut above);
        spliced.append(above);

        assert_eq!(spliced.nodes, whole.nodes);
        assert_eq!(spliced.ids, whole.ids);
        assert_eq!(
            (
                spliced.interiors,
                spliced.leaves,
                spliced.prim_refs,
                spliced.depth
            ),
            (whole.interiors, whole.leaves, whole.prim_refs, whole.depth)
        );
        assert_eq!(spliced.nodes[2].above_child(), 4);
        assert_eq!(spliced.nodes[4].leaf_prims(&spliced.ids), &[1, 2, 6]);
    }

    #[test]
    fn the_largest_index_fits_beside_the_axis() {
        let n = KdNode {
            data: 0,
            tag: (MAX_FIELD as u32) << 2 | 1,
        };
        assert_eq!(n.above_child() as usize, MAX_FIELD);
        assert_eq!(n.axis(), 1);
        assert!(!n.is_leaf());
    }

    #[test]
    fn sah_nodes_carry_cell_areas() {
        let mut t = FlatTree::default();
        let root = t.push_interior(0, 0.25);
        t.push_leaf([0], 1);
        t.link_above(root);
        t.push_leaf([1, 2], 1);
        let cell = Aabb::new(Vec3::ZERO, Vec3::ONE);
        let nodes: Vec<_> = t.sah_nodes(cell).collect();
        assert_eq!(
            nodes,
            vec![
                SahNode::Interior {
                    area: 6.0,
                    boxes: 1
                },
                SahNode::Leaf {
                    area: 2.0 + 4.0 * 0.25,
                    prims: 1
                },
                SahNode::Leaf {
                    area: 2.0 + 4.0 * 0.75,
                    prims: 2
                },
            ]
        );
    }
}
