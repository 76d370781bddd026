//! Front-to-back traversal of the flat tree (pbrt-v3 `KdTreeAccel::Intersect`, but with
//! the near child chosen by the sign of the ray's direction rather than by the side of
//! the plane its origin lies on), with the care that makes its answers exactly the naive
//! structure's.
//!
//! Exactness rests on three rules:
//! - Every kernel hit of the original ray is kept, whichever leaf it was found in. The
//!   kernel does not depend on the leaf, so a hit is never wrong; a hit whose rounded `t`
//!   falls outside the computed interval of every leaf holding its primitive (a grazing
//!   triangle, a hit on an edge in a split plane) would be lost by a filter on the leaf
//!   interval, and keeping it costs nothing.
//! - A node is skipped only when the best hit so far is strictly nearer than the node's
//!   entry (`best.t < t_enter`), so a hit of smaller id at exactly the boundary `t` in
//!   the next leaf is still seen and the tie rule holds.
//! - Child intervals overlap by a relative [`PLANE_MARGIN`] around the plane crossing, so
//!   a leaf the ray clips by a rounding error is visited rather than skipped. A ray lying
//!   in a split plane (`0·∞ = NaN` crossing) visits both children over its whole interval.
//!
//! The pending far children on the stack never enter later than the ones below them, so
//! once the top one starts beyond the best hit every one does, and the walk ends there.
//! Front to back, a far child pushed deeper lies inside the near half of every node
//! above it, but the margin lets its entry pass an outer far child's by up to twice the
//! margin, and a ray in a split plane pushes its far child at the current entry, which
//! may lie past them all; so each push lowers its entry to the one below it. A lower
//! entry only makes the walk visit more, so the rules above still hold.

use super::{KdTree, MAX_DEPTH_LIMIT};
use crate::prims::PreparedRay;
use crate::spatial::Reported;
use crate::stats::Stats;
use raylab_geom::{Hit, Ray};
use std::ops::ControlFlow;

/// Relative widening of each side of a plane crossing: the crossing `t` carries about
/// three roundings (`split − o`, the reciprocal, the product) and the intervals it is
/// compared with as many again; 2^-16 covers them with a wide margin and costs an extra
/// child only for rays that cross within that fraction of an interval's end.
const PLANE_MARGIN: f32 = 1.0 / 65536.0;

/// A far child waiting on the stack with its ray interval.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Pending {
    node: u32,
    t_enter: f32,
    t_exit: f32,
}

/// The far children waiting, front to back. No entry's `t_enter` is above the one below
/// it, so when the top one starts beyond the best hit, every one does.
struct Stack {
    // Slot 0 is a sentinel entering at +∞, so that a push finds an entry below it without
    // a test. Above it, one pending entry per level at most, and the build never goes
    // deeper than the limit.
    entries: [Pending; MAX_DEPTH_LIMIT as usize + 1],
    len: usize,
}

impl Stack {
    fn new() -> Self {
        let mut entries = [Pending::default(); MAX_DEPTH_LIMIT as usize + 1];
        entries[0].t_enter = f32::INFINITY;
        Self { entries, len: 1 }
    }

    /// Pushes `p` with its `t_enter` lowered to the top entry's when it lies beyond it
    /// (the module doc says when it can).
    #[inline(always)]
    fn push(&mut self, mut p: Pending) {
        p.t_enter = p.t_enter.min(self.entries[self.len - 1].t_enter);
        self.entries[self.len] = p;
        self.len += 1;
    }

    #[inline(always)]
    fn pop(&mut self) -> Option<Pending> {
        if self.len == 1 {
            return None;
        }
        self.len -= 1;
        Some(self.entries[self.len])
    }
}

/// Slots of the per-ray mailbox: the most recently tested ids, by id modulo the size.
const MAILBOX_SLOTS: usize = 8;

/// Remembers recently tested primitives so that one straddling several leaves on the ray
/// is tested once (Amanatides & Woo 1987; per ray, so it needs no ray ids). A slot that was
/// overwritten only costs a repeated test, never a wrong answer.
/// The grid's and the octree's `CellMailbox` has more slots, chosen by a hash of the id.
struct KdMailbox([u32; MAILBOX_SLOTS]);

impl KdMailbox {
    fn new() -> Self {
        // u32::MAX is never an id: the primitive set refuses that many primitives.
        Self([u32::MAX; MAILBOX_SLOTS])
    }

    /// True when `id` was already tested on this ray; otherwise records it.
    #[inline(always)]
    fn seen(&mut self, id: u32) -> bool {
        let slot = &mut self.0[id as usize % MAILBOX_SLOTS];
        let seen = *slot == id;
        *slot = id;
        seen
    }
}

/// Walks the leaves the ray crosses in front-to-back order. `leaf` tests a leaf's ids
/// and returns the cutoff: nodes entered strictly after it are skipped (∞ to visit all).
#[inline(always)]
fn walk<S: Stats>(
    tree: &KdTree,
    pr: &PreparedRay,
    stats: &mut S,
    mut leaf: impl FnMut(&[u32], &mut S) -> ControlFlow<(), f32>,
) -> ControlFlow<()> {
    let ray = &pr.ray;
    stats.box_tested();
    let Some((mut t_enter, mut t_exit)) = tree.bounds.intersect(&pr.boxes, ray.tmin, ray.tmax)
    else {
        return ControlFlow::Continue(());
    };
    let inv_dir = pr.boxes.inv_dir();
    // The child a ray enters first is the one on the side its direction comes from: the
    // below child when the component is positive. That is fixed per ray and axis, where
    // pbrt-v3's test of the origin against the plane is as random as the rays.
    let neg = pr.boxes.neg();
    let neg_bits = u32::from(neg[0]) | u32::from(neg[1]) << 1 | u32::from(neg[2]) << 2;
    debug_assert!(tree.info.max_depth <= MAX_DEPTH_LIMIT);
    let mut stack = Stack::new();
    let mut index = 0u32;
    loop {
        stats.node_visited();
        let node = tree.nodes[index as usize];
        if !node.is_leaf() {
            // The plane test stands in a k-d tree for a BVH's box tests: counted as one,
            // so that box tests per ray mean one unit of traversal work everywhere.
            stats.box_tested();
            let axis = node.axis();
            let t_plane = (node.split() - ray.origin[axis]) * inv_dir[axis];
            // Integer masks rather than a lookup: the choice lies on the chain from one
            // node's fetch to the next.
            let (below, above) = (index + 1, node.above_child());
            let swap = ((neg_bits >> axis) & 1).wrapping_neg() & (below ^ above);
            let (near, far) = (below ^ swap, above ^ swap);
            let near_exit = t_plane * (1.0 + PLANE_MARGIN);
            let far_enter = t_plane * (1.0 - PLANE_MARGIN);
            // Near only when the plane lies beyond the interval; far only when it lies
            // before it, or behind or at the origin (the origin is then on the far side,
            // or on the plane and moving into the far child, as pbrt-v3 decides it). NaN
            // (a ray in the plane) fails every test and visits both children.
            if far_enter > t_exit {
                index = near;
            } else if t_plane <= 0.0 || near_exit < t_enter {
                index = far;
            } else {
                // `max` ignores the NaN of a ray in the plane: the far child's interval
                // is then the whole current one.
                stack.push(Pending {
                    node: far,
                    t_enter: t_enter.max(far_enter),
                    t_exit,
                });
                index = near;
                t_exit = t_exit.min(near_exit);
            }
            continue;
        }
        stats.leaf_visited();
        let cutoff = leaf(node.leaf_prims(&tree.ids), stats)?;
        let Some(next) = stack.pop() else {
            return ControlFlow::Continue(());
        };
        // Inclusive, and with the plane margin: a node entered at the best t may hold a
        // smaller id, and the kernel's rounded t of a hit exactly on the entry plane can
        // fall an ulp below the slab test's entry t (a ray through a shared edge lying
        // in a split plane; see the stress suite's shared-edges case). Visiting one node
        // too many never changes the answer. The entries below enter no earlier than
        // this one, so when it is skipped, so are they.
        if cutoff < next.t_enter * (1.0 - PLANE_MARGIN) {
            return ControlFlow::Continue(());
        }
        index = next.node;
        t_enter = next.t_enter;
        t_exit = next.t_exit;
    }
}

/// The closest hit under the tie rule.
pub(super) fn closest_hit<S: Stats>(tree: &KdTree, ray: &Ray, stats: &mut S) -> Option<Hit> {
    let pr = PreparedRay::new(ray);
    let mut best: Option<Hit> = None;
    let mut mailbox = KdMailbox::new();
    let _ = walk(tree, &pr, stats, |ids, stats| {
        for &id in ids {
            if mailbox.seen(id) {
                continue;
            }
            stats.prim_tested();
            if let Some(h) = tree.prims.intersect(id, &pr, stats) {
                Hit::keep_closest(&mut best, h);
            }
        }
        ControlFlow::Continue(best.map_or(f32::INFINITY, |b| b.t))
    });
    best
}

/// Calls `f` once for every primitive hit, in roughly front-to-back order.
pub(super) fn for_each_hit<S: Stats, F: FnMut(Hit) -> ControlFlow<()>>(
    tree: &KdTree,
    ray: &Ray,
    stats: &mut S,
    mut f: F,
) -> ControlFlow<()> {
    let pr = PreparedRay::new(ray);
    let mut mailbox = KdMailbox::new();
    // The mailbox may forget; the set of reported ids does not.
    let mut reported = Reported::new();
    walk(tree, &pr, stats, |ids, stats| {
        for &id in ids {
            if mailbox.seen(id) {
                continue;
            }
            stats.prim_tested();
            reported.each_once(tree.prims, id, &pr, stats, &mut f)?;
        }
        ControlFlow::Continue(f32::INFINITY)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_pcg::Pcg64Mcg;

    /// Pushed in any order, entries come out with `t_enter` never rising towards the top,
    /// each lowered to the one below it at most, never raised.
    #[test]
    fn the_stack_keeps_entries_ordered_by_lowering_them() {
        let mut rng = Pcg64Mcg::seed_from_u64(4);
        let mut stack = Stack::new();
        let mut pushed = Vec::new();
        for node in 0..10_000 {
            if pushed.len() == MAX_DEPTH_LIMIT as usize
                || (!pushed.is_empty() && rng.random::<f32>() < 0.45)
            {
                let want = pushed.pop();
                assert_eq!(stack.pop(), want);
                continue;
            }
            let p = Pending {
                node,
                t_enter: rng.random::<f32>() * 10.0,
                t_exit: 20.0,
            };
            let below = pushed.last().map_or(f32::INFINITY, |b: &Pending| b.t_enter);
            stack.push(p);
            pushed.push(Pending {
                t_enter: p.t_enter.min(below),
                ..p
            });
            let live = &stack.entries[..stack.len];
            assert!(live.windows(2).all(|w| w[1].t_enter <= w[0].t_enter));
        }
        while let Some(p) = stack.pop() {
            assert_eq!(Some(p), pushed.pop());
        }
        assert!(pushed.is_empty());
    }
}
