//! The top-down build shared by every split rule, and the two rules that need no cost
//! model: object median and spatial midpoint.
//!
//! The recursion runs on an explicit work list, so a degenerate input that makes a deep
//! tree cannot overflow the thread's stack while building.
//!
//! The binned, median and midpoint rules build in parallel on the caller's rayon pool
//! ([`build_parallel`]), and the tree is the same, bit for bit, on any number of threads:
//! where the work is divided depends only on primitive counts measured against
//! constants, never on the pool, and every result computed in pieces is put together in
//! a fixed order. The sweep rule needs its per-axis orders over the whole set and stays
//! serial ([`top_down`]).

use super::build_binned::Binned;
use super::build_sweep::Sweep;
use super::node::BuildNode;
use super::{BvhBuilder, BvhConfig};
use crate::prims::PrimitiveSet;
use crate::sah::SahConstants;
use raylab_geom::{Aabb, Vec3};
use rayon::prelude::*;
use std::ops::Range;

/// The costs the SAH builders split with: pbrt-v4's `BVHAggregate::buildRecursive`
/// (split cost `1/2 + Σ count·SA/SA(node)` against a leaf cost of `count`). Scoring
/// uses [`SahConstants::SCORING`] instead, the same for every tree.
pub const BUILD_COST: SahConstants = SahConstants {
    traversal: 0.5,
    intersection: 1.0,
};

/// What the split rules read about one primitive.
#[derive(Clone, Copy, Debug)]
pub struct PrimInfo {
    pub bounds: Aabb,
    /// Centre of its bounds.
    pub centroid: Vec3,
    /// Its id in the primitive set.
    pub id: u32,
}

/// The build form: an arena of nodes and the primitive order the leaves index.
#[derive(Clone, Debug, Default)]
pub struct BuildTree {
    /// Nodes; the root is at 0 when there is any. The parallel builds leave slots that
    /// no link reaches (see `subtree`), holding empty leaves.
    pub nodes: Vec<BuildNode>,
    /// How many nodes the tree has, the slots no link reaches aside.
    pub len: usize,
    /// Primitive ids in leaf order: a leaf holds `prim_ids[first..first + count]`.
    pub prim_ids: Vec<u32>,
}

/// A split rule that keeps state over the whole primitive set (the sweep's per-axis
/// orders), for [`top_down`]: decides, for a range of primitives, between a leaf and two
/// children.
pub trait Splitter {
    /// Number of primitives being built over.
    fn prim_count(&self) -> usize;

    /// Bounds of the primitives in `range`, and of their centroids.
    fn bounds(&self, range: Range<usize>) -> (Aabb, Aabb);

    /// `None` for a leaf; otherwise reorders `range` so that `range.start..mid` is the
    /// child with the smaller centroids on `axis`, and returns `(axis, mid)` with both
    /// sides non-empty.
    fn split(
        &mut self,
        range: Range<usize>,
        bounds: &Aabb,
        centroids: &Aabb,
    ) -> Option<(u8, usize)>;

    /// The final primitive order.
    fn into_ids(self) -> Vec<u32>;
}

/// A split rule that reads and reorders only the primitives of the node it splits, so
/// the two children of a node, disjoint halves of the order, can be built at once.
pub trait SliceSplitter: Sync {
    /// Working memory that one thread reuses from node to node.
    type Scratch;

    fn scratch(&self) -> Self::Scratch;

    /// `None` for a leaf; otherwise reorders `items` so that `..mid` is the child with
    /// the smaller centroids on `axis`, and returns the [`Split`], both sides non-empty.
    /// `bounds` and `centroids` are those of `items`.
    fn split(
        &self,
        items: &mut [PrimInfo],
        bounds: &Aabb,
        centroids: &Aabb,
        scratch: &mut Self::Scratch,
    ) -> Option<Split>;
}

/// Where a [`SliceSplitter`] split a node, with each child's bounds and centroid bounds
/// (as [`bounds_of`] gives them), which the rule learns on the way and would otherwise
/// cost the child a pass over its primitives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Split {
    pub axis: u8,
    pub mid: usize,
    pub children: [(Aabb, Aabb); 2],
}

impl Split {
    /// The split of `items` at `mid`, each child's bounds gathered from its primitives.
    pub fn measured(items: &[PrimInfo], axis: u8, mid: usize) -> Self {
        let (low, high) = items.split_at(mid);
        Self {
            axis,
            mid,
            children: [bounds_of(low), bounds_of(high)],
        }
    }
}

/// The two children of a node are built at once (`rayon::join`) only when each holds at
/// least this many primitives: a smaller subtree does not repay handing it to another
/// thread. Since a subtree built apart is written straight into its own slots, a join
/// costs only its scratch, and a threshold this low lets a scene of a few thousand
/// primitives (the teapot) build on two threads too. A constant, never derived from the
/// pool, though where the joins fall no longer changes the arena either.
pub const PAR_SUBTREE: usize = 1024;

/// Joins nested deeper than this build their children serially. Each nested join holds
/// a frame on some thread's stack: balanced splits nest only about log2(n /
/// [`PAR_SUBTREE`]) deep, but a chain of lopsided splits that each peel off
/// [`PAR_SUBTREE`] primitives would nest n / [`PAR_SUBTREE`] deep, so without a cap a
/// degenerate input could overflow a stack after all. A constant, like the threshold.
const MAX_JOIN_DEPTH: u32 = 32;

/// Nodes of at least this many primitives scan them (for their bounds, and the binned
/// rule for its bins) in chunks of [`SCAN_CHUNK`] on the pool.
pub const PAR_SCAN: usize = 65_536;

/// Chunk size of the parallel scans. The chunks' results are merged serially in chunk
/// order, not by a reduction whose order follows the scheduling: glam's min and max are
/// not commutative for -0.0 and +0.0, so the order decides the sign of a zero bound.
/// A constant, and the same chunks on one thread, so one thread and many agree bitwise.
pub const SCAN_CHUNK: usize = 16_384;

/// Per-primitive bounds, centroids and ids, in id order: each computed alone, so
/// computing them on the pool changes no bit.
pub fn prim_infos(prims: &PrimitiveSet) -> Vec<PrimInfo> {
    (0..prims.len() as u32)
        .into_par_iter()
        .map(|id| {
            let bounds = prims.prim_bounds(id);
            PrimInfo {
                bounds,
                centroid: bounds.center(),
                id,
            }
        })
        .collect()
}

/// Builds the tree `config` asks for.
pub fn build(prims: &PrimitiveSet, config: &BvhConfig) -> BuildTree {
    let infos = prim_infos(prims);
    let leaf = config.leaf as usize;
    let min_leaf = config.min_leaf.clamp(1, config.leaf) as usize;
    match config.builder {
        BvhBuilder::Binned => {
            build_parallel(&Binned::new(config.bins as usize, leaf, min_leaf), infos)
        }
        BvhBuilder::Sweep => top_down(Sweep::new(infos, leaf, min_leaf)),
        BvhBuilder::Median => build_parallel(
            &Simple {
                leaf,
                midpoint: false,
            },
            infos,
        ),
        BvhBuilder::Midpoint => build_parallel(
            &Simple {
                leaf,
                midpoint: true,
            },
            infos,
        ),
    }
}

/// An arena slot not yet written.
const PLACEHOLDER: BuildNode = BuildNode::Leaf {
    bounds: Aabb::EMPTY,
    first: 0,
    count: 0,
};

/// Builds with `rule` over `infos` on the caller's rayon pool.
pub fn build_parallel<R: SliceSplitter>(rule: &R, mut infos: Vec<PrimInfo>) -> BuildTree {
    // A tree over n primitives has at most 2n - 1 nodes, one leaf per primitive.
    let mut nodes = Vec::new();
    nodes.par_extend(rayon::iter::repeat_n(
        PLACEHOLDER,
        (2 * infos.len()).saturating_sub(1),
    ));
    let leaves = if infos.is_empty() {
        0
    } else {
        let root = node_bounds(&infos);
        subtree(rule, &mut infos, root, &mut nodes, 0, 0, 0)
    };
    BuildTree {
        nodes,
        len: (2 * leaves).saturating_sub(1),
        prim_ids: infos.iter().map(|p| p.id).collect(),
    }
}

/// Builds the subtree over `items`, whose bounds and centroid bounds are `node`,
/// positions `start..start + items.len()` of the primitive order, into `slots`, arena
/// positions `base..base + slots.len()`, inside `joins` nested joins; returns its leaves.
///
/// A node over m primitives owns 2m - 1 slots, as many as a tree over them could need:
/// its own first, then its left child's over `mid` primitives, then its right child's.
/// Where every node goes thus follows from the split positions alone, and the two
/// children of a node whose children both hold at least [`PAR_SUBTREE`] primitives are
/// built by `rayon::join` straight into their own slots, with nothing copied after; the
/// slots of a leaf over several primitives beyond its first are never reached. Below
/// that, depth first on an explicit work list, so that a degenerate tree cannot overflow
/// the stack.
fn subtree<R: SliceSplitter>(
    rule: &R,
    items: &mut [PrimInfo],
    node: (Aabb, Aabb),
    slots: &mut [BuildNode],
    base: usize,
    start: usize,
    joins: u32,
) -> usize {
    let mut scratch = rule.scratch();
    let mut leaves = 0;
    let mut work = vec![(slots, base, start, items, node)];
    while let Some((slots, base, start, items, (bounds, centroids))) = work.pop() {
        debug_assert_eq!(slots.len(), 2 * items.len() - 1);
        let (here, below) = slots.split_first_mut().expect("a node has a slot");
        *here = match rule.split(items, &bounds, &centroids, &mut scratch) {
            None => {
                leaves += 1;
                BuildNode::Leaf {
                    bounds,
                    first: start as u32,
                    count: items.len() as u32,
                }
            }
            Some(Split {
                axis,
                mid,
                children: [low_node, high_node],
            }) => {
                debug_assert!(0 < mid && mid < items.len());
                let (low, high) = items.split_at_mut(mid);
                let (low_slots, high_slots) = below.split_at_mut(2 * mid - 1);
                let (left, right) = (base + 1, base + 2 * mid);
                if joins < MAX_JOIN_DEPTH && low.len() >= PAR_SUBTREE && high.len() >= PAR_SUBTREE {
                    let (l, r) = rayon::join(
                        || subtree(rule, low, low_node, low_slots, left, start, joins + 1),
                        || {
                            let at = start + mid;
                            subtree(rule, high, high_node, high_slots, right, at, joins + 1)
                        },
                    );
                    leaves += l + r;
                } else {
                    work.push((high_slots, right, start + mid, high, high_node));
                    work.push((low_slots, left, start, low, low_node));
                }
                BuildNode::Interior {
                    bounds,
                    axis,
                    left: left as u32,
                    right: right as u32,
                }
            }
        };
    }
    leaves
}

/// Runs `splitter` from the root down, depth first, on an explicit work list, on the
/// calling thread.
pub fn top_down<S: Splitter>(mut splitter: S) -> BuildTree {
    let len = splitter.prim_count();
    let mut nodes = Vec::new();
    if len > 0 {
        nodes.push(PLACEHOLDER);
        let mut work = vec![(0usize, 0..len)];
        while let Some((slot, range)) = work.pop() {
            let (bounds, centroids) = splitter.bounds(range.clone());
            nodes[slot] = match splitter.split(range.clone(), &bounds, &centroids) {
                None => BuildNode::Leaf {
                    bounds,
                    first: range.start as u32,
                    count: range.len() as u32,
                },
                Some((axis, mid)) => {
                    debug_assert!(range.start < mid && mid < range.end);
                    let left = nodes.len();
                    nodes.extend([PLACEHOLDER; 2]);
                    work.push((left + 1, mid..range.end));
                    work.push((left, range.start..mid));
                    BuildNode::Interior {
                        bounds,
                        axis,
                        left: left as u32,
                        right: left as u32 + 1,
                    }
                }
            };
        }
    }
    BuildTree {
        len: nodes.len(),
        nodes,
        prim_ids: splitter.into_ids(),
    }
}

/// Bounds and centroid bounds of `infos`.
pub fn bounds_of(infos: &[PrimInfo]) -> (Aabb, Aabb) {
    infos.iter().fold((Aabb::EMPTY, Aabb::EMPTY), |(b, c), p| {
        (b.union(p.bounds), c.grow(p.centroid))
    })
}

/// [`bounds_of`] a node's primitives, in chunks on the pool at large nodes.
pub fn node_bounds(items: &[PrimInfo]) -> (Aabb, Aabb) {
    if items.len() < PAR_SCAN {
        return bounds_of(items);
    }
    let chunks: Vec<(Aabb, Aabb)> = items.par_chunks(SCAN_CHUNK).map(bounds_of).collect();
    chunks
        .into_iter()
        .fold((Aabb::EMPTY, Aabb::EMPTY), |(b, c), (cb, cc)| {
            (b.union(cb), c.union(cc))
        })
}

/// Moves the elements satisfying `left` to the front; returns how many there are. Calls
/// `left` exactly once on each element, so a caller may gather what each side holds.
pub fn partition<T>(items: &mut [T], mut left: impl FnMut(&T) -> bool) -> usize {
    let (mut i, mut j) = (0, items.len());
    while i < j {
        if left(&items[i]) {
            i += 1;
        } else {
            j -= 1;
            items.swap(i, j);
        }
    }
    i
}

/// Puts the median by centroid on `axis` at `items.len() / 2`, smaller ones before it
/// (ties by id, so the result does not depend on the input order); returns that index.
pub fn median_split(items: &mut [PrimInfo], axis: usize) -> usize {
    let mid = items.len() / 2;
    items.select_nth_unstable_by(mid, |a, b| {
        a.centroid[axis]
            .total_cmp(&b.centroid[axis])
            .then(a.id.cmp(&b.id))
    });
    mid
}

/// Object median or spatial midpoint: split until at most `leaf` primitives remain.
struct Simple {
    leaf: usize,
    midpoint: bool,
}

impl SliceSplitter for Simple {
    type Scratch = ();

    fn scratch(&self) {}

    fn split(
        &self,
        items: &mut [PrimInfo],
        _bounds: &Aabb,
        centroids: &Aabb,
        _scratch: &mut (),
    ) -> Option<Split> {
        if items.len() <= self.leaf {
            return None;
        }
        let axis = centroids.longest_axis();
        let mut mid = 0;
        if self.midpoint {
            let m = centroids.center()[axis];
            mid = partition(items, |p| p.centroid[axis] < m);
        }
        // The midpoint falls back to the median when every centroid is on one side
        // (coincident centroids, or bounds so thin that the midpoint rounds to an end).
        if mid == 0 || mid == items.len() {
            mid = median_split(items, axis);
        }
        Some(Split::measured(items, axis as u8, mid))
    }
}
