//! The midpoint and median builds: split the longest axis of the cell at its spatial
//! middle, or at the median of the primitives' clipped-bounds centres, until a node is
//! small enough or deep enough. They are the baselines the SAH build is compared with.
//!
//! Like the SAH build, they build the two children of a node that both hold at least
//! [`PAR_SUBTREE`] primitives at once on the caller's rayon pool, each into a tree of its
//! own appended in depth-first order: the tree is the serial one on any number of threads.

use super::node::FlatTree;
use super::{MAX_BAD_REFINES, PAR_SUBTREE};
use crate::prims::PrimitiveSet;
use raylab_geom::Aabb;

/// A primitive in a node, with its bounds clipped to the node's cell.
#[derive(Clone, Copy, Debug)]
struct Item {
    prim: u32,
    bounds: Aabb,
}

/// Builds the flat tree; `median` picks the object median instead of the midpoint.
pub(super) fn build(prims: &PrimitiveSet, median: bool, max_depth: u32, leaf: usize) -> FlatTree {
    let items = (0..prims.len() as u32)
        .map(|prim| Item {
            prim,
            bounds: prims.prim_bounds(prim),
        })
        .collect();
    let b = Builder {
        prims,
        median,
        max_depth,
        leaf,
    };
    b.subtree(prims.bounds(), items, 0, 0)
}

struct Builder<'a> {
    prims: &'a PrimitiveSet,
    median: bool,
    max_depth: u32,
    leaf: usize,
}

impl Builder<'_> {
    /// Builds the subtree of a node into a tree of its own, its root at index 0.
    fn subtree(&self, cell: Aabb, items: Vec<Item>, depth: u32, bad_refines: u32) -> FlatTree {
        let mut out = FlatTree::default();
        self.node(&mut out, cell, items, depth, bad_refines);
        out
    }

    fn node(
        &self,
        out: &mut FlatTree,
        cell: Aabb,
        mut items: Vec<Item>,
        depth: u32,
        bad_refines: u32,
    ) {
        let axis = cell.longest_axis();
        let (lo, hi) = (cell.min[axis], cell.max[axis]);
        if items.len() <= self.leaf || depth >= self.max_depth || !(lo < hi) {
            return leaf(out, &items, depth);
        }
        let mut split = 0.5 * (lo + hi);
        if self.median {
            let mid = items.len() / 2;
            let centre = |i: &Item| i.bounds.min[axis] + i.bounds.max[axis];
            items.select_nth_unstable_by(mid, |a, b| centre(a).total_cmp(&centre(b)));
            let m = 0.5 * centre(&items[mid]);
            // A median on the cell's boundary would cut off nothing.
            if lo < m && m < hi {
                split = m;
            }
        }
        if !(lo < split && split < hi) {
            // The cell is a few ulps wide: no plane lies strictly inside it.
            return leaf(out, &items, depth);
        }
        let (below_cell, above_cell) = cell.split_at(axis, split);
        let mut below = Vec::new();
        let mut above = Vec::new();
        for item in items.iter() {
            // Touching the plane from one side keeps a primitive on that side; one lying in
            // the plane goes below. Straddlers are clipped again to each half (perfect splits).
            if item.bounds.max[axis] <= split {
                below.push(*item);
            } else if item.bounds.min[axis] >= split {
                above.push(*item);
            } else {
                for (cell, side) in [(&below_cell, &mut below), (&above_cell, &mut above)] {
                    let bounds = self.prims.clipped_bounds(item.prim, cell);
                    if !bounds.is_empty() {
                        side.push(Item {
                            prim: item.prim,
                            bounds,
                        });
                    }
                }
            }
        }
        // A split after which one child still holds every primitive only shrinks cells
        // (around coincident primitives, a shared vertex, or the line where two
        // triangles cross, no plane ever separates them). Allow a few on a path, as
        // pbrt-v3 does for splits that do not pay, so that such places cannot grow the
        // tree exponentially. Cutting off empty space is not counted, nor cutting off a
        // sixteenth of the primitives or fewer: a ground far larger than the objects on
        // it straddles every midpoint plane across it, and the first planes cut away
        // nothing but ground; counted, three of them made one leaf of every sphere of
        // `balls`. The sixteenth leaves every tree of the coincident-face lattice in the
        // tests as it was.
        let n = items.len();
        let kept_all = below.len().max(above.len()) == n;
        let bad_refines =
            bad_refines + u32::from(kept_all && 16 * below.len().min(above.len()) > n);
        if bad_refines >= MAX_BAD_REFINES {
            return leaf(out, &items, depth);
        }
        drop(items);
        let index = out.push_interior(axis, split);
        let depth = depth + 1;
        if below.len() >= PAR_SUBTREE && above.len() >= PAR_SUBTREE {
            let (below, above) = rayon::join(
                || self.subtree(below_cell, below, depth, bad_refines),
                || self.subtree(above_cell, above, depth, bad_refines),
            );
            out.append(below);
            out.link_above(index);
            out.append(above);
        } else {
            self.node(out, below_cell, below, depth, bad_refines);
            out.link_above(index);
            self.node(out, above_cell, above, depth, bad_refines);
        }
    }
}

fn leaf(out: &mut FlatTree, items: &[Item], depth: u32) {
    out.push_leaf(items.iter().map(|i| i.prim), depth);
}
