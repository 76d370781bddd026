//! Build form to traversal form: the arena tree written out depth first, each node's
//! two children side by side in one [`NodePair`] (the pair allocated when the parent is
//! written, so a subtree's pairs are contiguous), on an explicit stack.

use super::build::BuildTree;
use super::node::{BuildNode, LinearNode, NodePair};

/// The flattened nodes and the depth of the deepest leaf.
#[derive(Clone, Debug, Default)]
pub struct Flat {
    /// Sibling pairs; node `i` is `pairs[i / 2].0[i % 2]`, the root is node 0 and node 1
    /// is padding.
    pub pairs: Vec<NodePair>,
    /// Depth of the deepest leaf, the root at 0.
    pub depth: u32,
}

/// Writes `tree` out: an interior node's `offset` names its first (left) child, the
/// second follows it in the same pair.
pub fn flatten(tree: &BuildTree) -> Flat {
    let mut pairs: Vec<NodePair> = Vec::with_capacity(tree.len.div_ceil(2) + 1);
    let mut depth = 0;
    if tree.nodes.is_empty() {
        return Flat { pairs, depth };
    }
    pairs.push(NodePair([LinearNode::PAD; 2]));
    let mut work = vec![(0u32, 0usize, 0u32)];
    while let Some((b, here, d)) = work.pop() {
        let node = match tree.nodes[b as usize] {
            BuildNode::Leaf {
                bounds,
                first,
                count,
            } => {
                depth = depth.max(d);
                LinearNode {
                    bounds,
                    offset: first,
                    count: u16::try_from(count).expect("a leaf's count fits the node's u16"),
                    axis: 0,
                    pad: 0,
                }
            }
            BuildNode::Interior {
                bounds,
                axis,
                left,
                right,
            } => {
                let first = 2 * pairs.len();
                pairs.push(NodePair([LinearNode::PAD; 2]));
                work.push((right, first + 1, d + 1));
                work.push((left, first, d + 1));
                LinearNode {
                    bounds,
                    offset: first as u32,
                    count: 0,
                    axis,
                    pad: 0,
                }
            }
        };
        pairs[here / 2].0[here % 2] = node;
    }
    Flat { pairs, depth }
}
