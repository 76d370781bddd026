//! The wide traversal forms: the binary build tree collapsed into nodes of up to `W`
//! children (4 or 8) whose boxes are stored lane by lane, so each operation of the slab
//! test runs on all children at once, as in Embree's BVH4 and BVH8 and Wald, Benthin &
//! Boulos (2008). The lanes are plain arrays that the compiler vectorises: SSE for four
//! lanes on any x86-64, one AVX register for eight when the walk runs under
//! [`crate::simd::Simd`] (`unsafe` is forbidden here, so no intrinsics).
//!
//! The collapse keeps the binary tree's leaves and drops interior levels: a wide node
//! starts from a binary node's two children and repeatedly opens the interior child of
//! largest surface area (the one a random ray is likeliest to enter) until it holds `W`
//! or only leaves remain. The children of a node are written side by side, so a
//! subtree's nodes are contiguous, as in [`super::flatten`].

use super::build::BuildTree;
use super::node::BuildNode;
use raylab_geom::{Aabb, Vec3};

/// One `W`-wide node, aligned to a cache line: 128 bytes for four lanes, 256 for eight.
///
/// Lane `i` is child `i` of [`Children`], its box `bounds[0][a][i]..bounds[1][a][i]` on
/// axis `a`. Unused lanes hold empty boxes and are masked off by `len` as well.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct WideNode<const W: usize> {
    /// `bounds[0]` the lower and `bounds[1]` the upper corners, one lane array per axis.
    pub bounds: [[[f32; W]; 3]; 2],
    pub children: Children<W>,
}

/// What the lanes of a wide node hold, exact or quantized: lane `i < len` is a leaf when
/// `count[i] > 0`, with primitives `prim_ids[child[i]..][..count[i]]`, an interior node
/// at `child[i]` otherwise.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Children<const W: usize> {
    /// Leaf: first index into the primitive ids. Interior: node index.
    pub child: [u32; W],
    /// Primitives in a leaf lane; 0 for an interior lane.
    pub count: [u8; W],
    /// Lanes in use, 1 to `W` (only a root over one leaf has 1).
    pub len: u8,
}

/// A wide node as the walk reads it: each lane's planes, and what each lane holds.
pub trait LaneNode<const W: usize>: Copy {
    /// The planes of every lane on `axis`: the lower ones for `corner` 0, the upper for 1.
    fn planes(&self, corner: usize, axis: usize) -> [f32; W];
    fn children(&self) -> &Children<W>;

    /// The box of lane `i` as the walk tests it.
    fn lane_bounds(&self, i: usize) -> Aabb {
        let corner = |c: usize| {
            Vec3::new(
                self.planes(c, 0)[i],
                self.planes(c, 1)[i],
                self.planes(c, 2)[i],
            )
        };
        Aabb {
            min: corner(0),
            max: corner(1),
        }
    }

    /// The union of the lanes' boxes.
    fn bounds(&self) -> Aabb {
        (0..self.children().len as usize).fold(Aabb::EMPTY, |b, i| b.union(self.lane_bounds(i)))
    }
}

impl<const W: usize> LaneNode<W> for WideNode<W> {
    #[inline(always)]
    fn planes(&self, corner: usize, axis: usize) -> [f32; W] {
        self.bounds[corner][axis]
    }
    #[inline(always)]
    fn children(&self) -> &Children<W> {
        &self.children
    }
}

impl<const W: usize> WideNode<W> {
    /// A node with no lanes in use.
    pub(super) const EMPTY: Self = Self {
        bounds: [[[f32::INFINITY; W]; 3], [[f32::NEG_INFINITY; W]; 3]],
        children: Children {
            child: [0; W],
            count: [0; W],
            len: 0,
        },
    };

    pub(super) fn set_lane(&mut self, i: usize, b: Aabb, child: u32, count: u8) {
        for a in 0..3 {
            self.bounds[0][a][i] = b.min[a];
            self.bounds[1][a][i] = b.max[a];
        }
        self.children.child[i] = child;
        self.children.count[i] = count;
    }
}

/// The wide nodes (the root at 0) and how many lie on the longest root-to-leaf path.
#[derive(Clone, Debug, Default)]
pub struct Wide<const W: usize> {
    /// Nodes, the root first; empty for an empty tree.
    pub nodes: Vec<WideNode<W>>,
    /// Wide nodes on the longest path from the root to a leaf lane.
    pub depth: u32,
}

/// The children a wide node made from binary node `b` gets: its two children, with the
/// largest interior one opened while fewer than `W`.
/// In an array, so that the collapse allocates nothing per node.
fn gather<const W: usize>(tree: &BuildTree, b: u32) -> ([u32; W], usize) {
    let mut lanes = [0; W];
    match tree.nodes[b as usize] {
        BuildNode::Interior { left, right, .. } => [lanes[0], lanes[1]] = [left, right],
        BuildNode::Leaf { .. } => {
            lanes[0] = b;
            return (lanes, 1);
        }
    }
    let mut len = 2;
    while len < W {
        let widest = lanes[..len]
            .iter()
            .enumerate()
            .filter_map(|(i, &n)| match tree.nodes[n as usize] {
                BuildNode::Interior {
                    bounds,
                    left,
                    right,
                    ..
                } => Some((i, bounds.surface_area(), left, right)),
                BuildNode::Leaf { .. } => None,
            })
            .max_by(|x, y| x.1.total_cmp(&y.1));
        let Some((i, _, left, right)) = widest else {
            break;
        };
        lanes.copy_within(i + 1..len, i + 2);
        [lanes[i], lanes[i + 1]] = [left, right];
        len += 1;
    }
    (lanes, len)
}

/// Collapses `tree` into `W`-wide nodes.
pub fn collapse<const W: usize>(tree: &BuildTree) -> Wide<W> {
    let mut nodes = Vec::new();
    let mut depth = 0;
    if tree.nodes.is_empty() {
        return Wide { nodes, depth };
    }
    // Leaf lanes are named `node · W + lane` below bit 31 while traversing, and there are
    // fewer wide nodes than binary ones.
    assert!(
        tree.len < (1 << 31) / W,
        "a BVH of more than 2^29 nodes is beyond the wide form"
    );
    nodes.push(WideNode::EMPTY);
    // (binary node, wide slot it becomes, wide nodes from the root to it)
    let mut work = vec![(0u32, 0usize, 1u32)];
    while let Some((b, here, d)) = work.pop() {
        depth = depth.max(d);
        let (lanes, len) = gather::<W>(tree, b);
        let lanes = &lanes[..len];
        let mut node = WideNode::EMPTY;
        node.children.len = lanes.len() as u8;
        // Interior lanes get consecutive slots, so siblings are neighbours in memory.
        let interior = lanes
            .iter()
            .filter(|&&n| matches!(tree.nodes[n as usize], BuildNode::Interior { .. }))
            .count();
        let mut next = nodes.len();
        nodes.resize(nodes.len() + interior, WideNode::EMPTY);
        for (i, &n) in lanes.iter().enumerate() {
            match tree.nodes[n as usize] {
                BuildNode::Leaf {
                    bounds,
                    first,
                    count,
                } => {
                    let count = u8::try_from(count).expect("leaves hold at most 255 primitives");
                    node.set_lane(i, bounds, first, count);
                }
                BuildNode::Interior { bounds, .. } => {
                    node.set_lane(i, bounds, next as u32, 0);
                    work.push((n, next, d + 1));
                    next += 1;
                }
            }
        }
        nodes[here] = node;
    }
    Wide { nodes, depth }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wide_nodes_fill_whole_cache_lines() {
        assert_eq!(std::mem::size_of::<WideNode<4>>(), 128);
        assert_eq!(std::mem::offset_of!(WideNode<4>, children), 96);
        assert_eq!(std::mem::size_of::<WideNode<8>>(), 256);
        assert_eq!(std::mem::offset_of!(WideNode<8>, children), 192);
        assert_eq!(std::mem::align_of::<WideNode<8>>(), 64);
    }
}
