//! The midpoint and median builds: split the longest axis of the cell at its spatial
//! middle, or at the median of the primitives' clipped-bounds centres, until a node is
//! small enough or deep enough. They are the baselines the SAH build is compared with.

use super::MAX_BAD_REFINES;
use super::node::{FlatTree, split_cell};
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
    let mut b = Builder {
        prims,
        median,
        max_depth,
        leaf,
        out: FlatTree::default(),
    };
    b.node(prims.bounds(), items, 0, 0);
    b.out
}

struct Builder<'a> {
    prims: &'a PrimitiveSet,
    median: bool,
    max_depth: u32,
    leaf: usize,
    out: FlatTree,
}

impl Builder<'_> {
    fn node(&mut self, cell: Aabb, mut items: Vec<Item>, depth: u32, bad_refines: u32) {
        let axis = cell.longest_axis();
        let (lo, hi) = (cell.min[axis], cell.max[axis]);
        if items.len() <= self.leaf || depth >= self.max_depth || !(lo < hi) {
            return self.leaf(&items, depth);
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
            return self.leaf(&items, depth);
        }
        let (below_cell, above_cell) = split_cell(&cell, axis, split);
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
        // A split after which one non-empty child still holds every primitive only shrinks
        // cells (around coincident primitives, a shared vertex, or the line where two
        // triangles cross, no plane ever separates them). Allow a few on a path, as pbrt-v3
        // does for splits that do not pay, so that such places cannot grow the tree
        // exponentially; cutting off empty space is not counted.
        let n = items.len();
        let kept_all = below.len().max(above.len()) == n;
        let bad_refines = bad_refines + u32::from(kept_all && below.len().min(above.len()) > 0);
        if bad_refines >= MAX_BAD_REFINES {
            return self.leaf(&items, depth);
        }
        drop(items);
        let index = self.out.push_interior(axis, split);
        self.node(below_cell, below, depth + 1, bad_refines);
        self.out.link_above(index);
        self.node(above_cell, above, depth + 1, bad_refines);
    }

    fn leaf(&mut self, items: &[Item], depth: u32) {
        self.out.push_leaf(items.iter().map(|i| i.prim), depth);
    }
}
