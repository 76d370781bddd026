//! The three queries: ordered depth-first traversal with an explicit stack, over either
//! traversal form. The queries' leaf logic is written once, over the [`BvhWalk`] trait; the
//! binary walk is here and the wide ones in `traverse_wide`.
//!
//! At an interior node of the binary form both children's boxes are tested (so a missed
//! child is never pushed, and a pushed one carries its entry distance for culling when
//! popped); when both are hit, the child on the near side of the split plane (the first
//! child when the ray's direction is positive on the split axis, the second otherwise;
//! pbrt-v4's `dirIsNeg[axis]`) is visited first and the other is pushed. Boxes are tested
//! with the robust slab test of [`RayBoxTest`], its three axes computed at once in glam's
//! four-lane `Vec3A`, clipped to `(tmin, best t)` widened by [`SLAB_T_SLACK`]: a node is
//! culled only when it starts after the best hit so far, so a primitive at exactly the
//! same `t` with a smaller id is still found. The widening is needed because the kernel's
//! `t` and the slab test's entry are rounded differently: for a primitive lying in its
//! box's face (every flat leaf) the computed entry can exceed the kernel's `t` of that
//! very primitive by an ulp or two.
//!
//! The binary walk is generic over its node ([`BinaryNode`]), so the forms with oriented
//! boxes or 14-DOPs (`bounded`) walk the same tree the same way, only each node's test
//! being theirs; the box form's monomorphised walk is the one above.
//!
//! The binary walk's stack never holds more entries than the tree's depth (at a node of
//! depth `d` it holds at most the far siblings of the `d` nodes above), a `W`-wide walk's
//! no more than `W - 1` per level; [`NodeStack`] keeps the usual few in an array and
//! spills the rest of a deep tree's to the heap.
//!
//! [`RayBoxTest`]: raylab_geom::aabb::RayBoxTest

use super::blocks::LeafBlock;
use super::bounded::{Bound, BoundedNode, BoundedPair};
use super::node::{LinearNode, NodePair};
use crate::prims::{PreparedRay, PrimitiveSet};
use crate::stats::Stats;
use glam::{BVec3A, Vec3A};
use raylab_geom::TriangleKernel;
use raylab_geom::aabb::FAR_SCALE;
use raylab_geom::block::{LANES, lanes};
use raylab_geom::triangle::TriHit;
use raylab_geom::{Aabb, Hit, Ray};
use std::ops::ControlFlow;

/// Relative widening of the slab test's interval beyond the kernel's `t` values: far
/// above the few-ulp disagreement of two roundings (2⁻²³ each), and too small to
/// visit noticeably more nodes.
pub const SLAB_T_SLACK: f32 = 1.0 / 4096.0;

/// The interval `(lo, hi)` widened by [`SLAB_T_SLACK`] on both sides (`t` is never negative).
#[inline(always)]
pub(super) fn widen(lo: f32, hi: f32) -> (f32, f32) {
    (lo * (1.0 - SLAB_T_SLACK), hi * (1.0 + SLAB_T_SLACK))
}

/// Entries the traversal stack keeps in a fixed array on the thread's stack. Binned SAH
/// trees over 10M triangles are about 30 deep, and a query rarely has more than a few
/// dozen nodes pending even in an 8-wide tree; beyond this the stack spills to the heap.
pub(super) const ARRAY_STACK: usize = 64;

/// A pending node and the entry distance its box test gave: the binary walk's node index,
/// or the wide walk's packed `Entry`.
pub(super) type Pending = (u32, f32);

/// The traversal stack of pending nodes: the most recent up to [`ARRAY_STACK`] in an
/// array, older ones of a deep tree's walk moved to a vector in whole arrays.
///
/// One type serves every form and depth, so each walk is compiled once rather than once
/// per stack type (an array for shallow trees, a larger one, a vector for deep ones),
/// which multiplied raylab-accel's compile time. The hot path is the array's: a push
/// onto a full array first moves it to the vector, and a pop from an empty one refills
/// it, so a query pays no more compares than a bounds-checked array and allocates only
/// when it needs more than the array. No input overflows it.
pub(super) struct NodeStack {
    items: [Pending; ARRAY_STACK],
    /// Entries held in the array.
    len: usize,
    /// Older entries, a whole array at a time.
    spill: Vec<Pending>,
}

impl NodeStack {
    #[inline(always)]
    pub(super) fn new() -> Self {
        Self {
            items: [(0, 0.0); ARRAY_STACK],
            len: 0,
            spill: Vec::new(),
        }
    }

    #[inline(always)]
    pub(super) fn push(&mut self, node: Pending) {
        if self.len == ARRAY_STACK {
            self.spill_array();
        }
        self.items[self.len] = node;
        self.len += 1;
    }

    #[cold]
    #[inline(never)]
    fn spill_array(&mut self) {
        self.spill.extend_from_slice(&self.items);
        self.len = 0;
    }

    /// Pops the most recent pending node.
    #[inline(always)]
    pub(super) fn pop(&mut self) -> Option<Pending> {
        if self.len == 0 {
            if self.spill.is_empty() {
                return None;
            }
            self.refill_array();
        }
        self.len -= 1;
        Some(self.items[self.len])
    }

    #[cold]
    #[inline(never)]
    fn refill_array(&mut self) {
        let start = self.spill.len() - ARRAY_STACK;
        self.items.copy_from_slice(&self.spill[start..]);
        self.spill.truncate(start);
        self.len = ARRAY_STACK;
    }

    /// Pops pending nodes until one starts within the culling distance, and returns it;
    /// `None` when the stack runs out.
    #[inline(always)]
    pub(super) fn pop_within(&mut self, mut t_cull: impl FnMut() -> f32) -> Option<u32> {
        loop {
            let (node, entry) = self.pop()?;
            if entry <= t_cull() {
                return Some(node);
            }
        }
    }
}

/// [`RayBoxTest`]'s slab test on glam's four-lane `Vec3A`: the same operations in the
/// same order on the same inputs, so the same intervals. The `0·∞ = NaN` of a ray lying
/// in a slab's plane is dropped as `f32::max`/`f32::min` drop it: `_mm_max_ps` and
/// `_mm_min_ps` return their second operand, the interval end, when either is NaN.
///
/// [`RayBoxTest`]: raylab_geom::aabb::RayBoxTest
#[derive(Clone, Copy, Debug)]
pub(super) struct BoxRay {
    origin: Vec3A,
    inv_dir: Vec3A,
    neg: BVec3A,
}

impl BoxRay {
    #[inline(always)]
    fn new(pr: &PreparedRay) -> Self {
        let neg = pr.boxes.neg();
        Self {
            origin: Vec3A::from(pr.ray.origin),
            inv_dir: Vec3A::from(pr.boxes.inv_dir()),
            neg: BVec3A::new(neg[0], neg[1], neg[2]),
        }
    }

    /// The entry distance into `b` within `[tmin, tmax]`, or `None`.
    #[inline(always)]
    fn entry(&self, b: &Aabb, tmin: f32, tmax: f32) -> Option<f32> {
        let (lo, hi) = (Vec3A::from(b.min), Vec3A::from(b.max));
        let near = Vec3A::select(self.neg, hi, lo);
        let far = Vec3A::select(self.neg, lo, hi);
        let t_near = ((near - self.origin) * self.inv_dir).max(Vec3A::splat(tmin));
        let t_far = ((far - self.origin) * self.inv_dir * FAR_SCALE).min(Vec3A::splat(tmax));
        let (t0, t1) = (t_near.max_element(), t_far.min_element());
        (t0 <= t1).then_some(t0)
    }
}

/// A visited leaf's primitives as a walk hands them to a query.
#[derive(Clone, Copy, Debug)]
pub(super) struct Leaf<'a> {
    /// Every primitive of the leaf, by id.
    pub ids: &'a [u32],
    /// The form's blocks and where the leaf's ids start in the id list, when the form
    /// keeps blocks (then the leaf's triangles are tested from them).
    pub blocks: Option<(&'a [LeafBlock], usize)>,
}

impl<'a> Leaf<'a> {
    /// A leaf whose primitives are tested by id.
    pub fn by_id(ids: &'a [u32]) -> Self {
        Self { ids, blocks: None }
    }

    /// Tests every primitive of the leaf against `pr`, calling `hit` with each hit:
    /// triangles four at a time from the blocks when the form has them and the set uses
    /// the watertight kernel (the lane kernel is that kernel), everything else by id.
    ///
    /// `EVERY` asks an instance for every hit of its object, not only its closest.
    #[inline(always)]
    pub fn intersect<S: Stats, const EVERY: bool>(
        self,
        prims: &PrimitiveSet,
        pr: &PreparedRay,
        stats: &mut S,
        mut hit: impl FnMut(Hit) -> ControlFlow<()>,
    ) -> ControlFlow<()> {
        let (blocks, start) = match self.blocks {
            Some(b) if prims.kernel() == TriangleKernel::Watertight => b,
            _ => return by_id::<S, EVERY>(prims, pr, stats, self.ids.iter().copied(), hit),
        };
        let end = start + self.ids.len();
        let mut spheres = false;
        let first_block = start / LANES;
        for (i, block) in blocks[first_block..end.div_ceil(LANES)].iter().enumerate() {
            let b = first_block + i;
            // The leaf's positions within this block.
            let first = start.max(b * LANES) - b * LANES;
            let last = end.min((b + 1) * LANES) - b * LANES;
            let leaf_lanes = ((1u32 << last) - 1) & !((1u32 << first) - 1);
            let live = leaf_lanes & block.triangles;
            spheres |= live != leaf_lanes;
            if live == 0 {
                continue;
            }
            for _ in 0..live.count_ones() {
                stats.prim_tested();
            }
            let h = block
                .tris
                .watertight(&pr.watertight, pr.ray.tmin, pr.ray.tmax, live);
            for l in lanes(h.mask) {
                let TriHit { t, u, v } = h.hits[l];
                hit(Hit {
                    t,
                    prim: block.ids[l],
                    u,
                    v,
                })?;
            }
        }
        if spheres {
            let triangles = prims.triangles().len() as u32;
            let ids = self.ids.iter().copied().filter(|&id| id >= triangles);
            by_id::<S, EVERY>(prims, pr, stats, ids, hit)?;
        }
        ControlFlow::Continue(())
    }
}

/// Tests `ids` one at a time with the set's own kernels, calling `hit` with each hit
/// (with each of an instance's hits when `EVERY`, else with its closest).
#[inline(always)]
fn by_id<S: Stats, const EVERY: bool>(
    prims: &PrimitiveSet,
    pr: &PreparedRay,
    stats: &mut S,
    ids: impl Iterator<Item = u32>,
    mut hit: impl FnMut(Hit) -> ControlFlow<()>,
) -> ControlFlow<()> {
    for id in ids {
        stats.prim_tested();
        if EVERY {
            prims.each_hit(id, pr, stats, &mut hit)?;
        } else if let Some(h) = prims.intersect(id, pr, stats) {
            hit(h)?;
        }
    }
    ControlFlow::Continue(())
}

/// What a query does with the leaves a walk visits, and how far it still looks.
///
/// A trait rather than two closures so that both are `#[inline(always)]`: a query runs
/// under an instruction set only as far as its code is inlined into the walk
/// ([`crate::simd`]), and the compiler did not inline the leaf closure, which holds the
/// triangle kernel.
pub(super) trait Visitor<S> {
    /// The culling distance: a node that starts beyond it is skipped. It may shrink as
    /// leaves are visited.
    fn t_cull(&self) -> f32;
    /// Tests a visited leaf's primitives; a break ends the walk.
    fn leaf(&mut self, leaf: Leaf<'_>, stats: &mut S) -> ControlFlow<()>;
}

/// A traversal form: visits, depth first and near child first, every leaf whose box
/// meets `(t_min, visitor.t_cull())`; stops when the visitor breaks.
pub(super) trait BvhWalk {
    /// Hands each visited leaf to `visitor`.
    fn walk<S: Stats, V: Visitor<S>>(
        &self,
        pr: &PreparedRay,
        stats: &mut S,
        t_min: f32,
        visitor: &mut V,
    ) -> ControlFlow<()>;

    /// [`BvhWalk::walk`] in any order, for queries whose culling distance never shrinks
    /// (every hit, any hit): a form may then skip ordering the children it enters.
    #[inline(always)]
    fn walk_unordered<S: Stats, V: Visitor<S>>(
        &self,
        pr: &PreparedRay,
        stats: &mut S,
        t_min: f32,
        visitor: &mut V,
    ) -> ControlFlow<()> {
        self.walk(pr, stats, t_min, visitor)
    }
}

/// What the binary walk reads of a node: its links and the test of its bound. The
/// binary form's [`LinearNode`] tests its box; a [`BoundedNode`] its oriented box or
/// 14-DOP; each walk is monomorphised for its node type.
pub(super) trait BinaryNode {
    /// The ray as the bound test reads it, made once per query.
    type BoundRay;
    fn bound_ray(pr: &PreparedRay) -> Self::BoundRay;
    /// The entry distance into the node's bound within `[tmin, tmax]`, or `None`.
    fn entry(&self, ray: &Self::BoundRay, tmin: f32, tmax: f32) -> Option<f32>;
    /// A leaf's first index into the primitive ids, or an interior node's first child.
    fn offset(&self) -> u32;
    /// Primitives in a leaf; 0 for an interior node.
    fn count(&self) -> u16;
    /// Split axis of an interior node, which orders the walk.
    fn axis(&self) -> u8;
}

impl BinaryNode for LinearNode {
    type BoundRay = BoxRay;

    #[inline(always)]
    fn bound_ray(pr: &PreparedRay) -> BoxRay {
        BoxRay::new(pr)
    }

    #[inline(always)]
    fn entry(&self, ray: &BoxRay, tmin: f32, tmax: f32) -> Option<f32> {
        ray.entry(&self.bounds, tmin, tmax)
    }

    #[inline(always)]
    fn offset(&self) -> u32 {
        self.offset
    }

    #[inline(always)]
    fn count(&self) -> u16 {
        self.count
    }

    #[inline(always)]
    fn axis(&self) -> u8 {
        self.axis
    }
}

impl<B: Bound> BinaryNode for BoundedNode<B> {
    type BoundRay = B::Ray;

    #[inline(always)]
    fn bound_ray(pr: &PreparedRay) -> B::Ray {
        B::prepare(pr)
    }

    #[inline(always)]
    fn entry(&self, ray: &B::Ray, tmin: f32, tmax: f32) -> Option<f32> {
        self.bound.entry(ray, tmin, tmax)
    }

    #[inline(always)]
    fn offset(&self) -> u32 {
        self.offset
    }

    #[inline(always)]
    fn count(&self) -> u16 {
        self.count
    }

    #[inline(always)]
    fn axis(&self) -> u8 {
        self.axis
    }
}

/// Two siblings stored together, as the binary walk reads them.
pub(super) trait SiblingPair {
    type Node: BinaryNode;
    fn nodes(&self) -> &[Self::Node; 2];
}

impl SiblingPair for NodePair {
    type Node = LinearNode;

    #[inline(always)]
    fn nodes(&self) -> &[LinearNode; 2] {
        &self.0
    }
}

impl<B: Bound> SiblingPair for BoundedPair<B> {
    type Node = BoundedNode<B>;

    #[inline(always)]
    fn nodes(&self) -> &[BoundedNode<B>; 2] {
        &self.0
    }
}

/// The binary form's walk over sibling pairs `P`.
pub(super) struct BinaryWalk<'a, P = NodePair> {
    /// Sibling pairs, the root first.
    pub pairs: &'a [P],
    pub prim_ids: &'a [u32],
}

impl<P: SiblingPair> BvhWalk for BinaryWalk<'_, P> {
    #[inline(always)]
    fn walk<S: Stats, V: Visitor<S>>(
        &self,
        pr: &PreparedRay,
        stats: &mut S,
        t_min: f32,
        visitor: &mut V,
    ) -> ControlFlow<()> {
        let bvh = self;
        let pairs = bvh.pairs;
        let Some(root) = pairs.first().map(|p| &p.nodes()[0]) else {
            return ControlFlow::Continue(());
        };
        let br = P::Node::bound_ray(pr);
        let neg = pr.boxes.neg();
        stats.box_tested();
        if root.entry(&br, t_min, visitor.t_cull()).is_none() {
            return ControlFlow::Continue(());
        }
        let mut stack = NodeStack::new();
        let mut index = 0;
        loop {
            let node = &pairs[index / 2].nodes()[index % 2];
            stats.node_visited();
            if node.count() > 0 {
                stats.leaf_visited();
                let start = node.offset() as usize;
                visitor.leaf(
                    Leaf::by_id(&bvh.prim_ids[start..start + node.count() as usize]),
                    stats,
                )?;
            } else {
                let first = node.offset() as usize;
                let pair = pairs[first / 2].nodes();
                // The near child: the first (smaller centroids) unless the ray runs backwards
                // along the split axis.
                let near_slot = usize::from(neg[node.axis() as usize]);
                let (near, far) = (first + near_slot, first + (1 - near_slot));
                let t_max = visitor.t_cull();
                stats.box_tested();
                stats.box_tested();
                let t_near = pair[near_slot].entry(&br, t_min, t_max);
                let t_far = pair[1 - near_slot].entry(&br, t_min, t_max);
                match (t_near, t_far) {
                    (Some(_), Some(tf)) => {
                        stack.push((far as u32, tf));
                        index = near;
                        continue;
                    }
                    (Some(_), None) => {
                        index = near;
                        continue;
                    }
                    (None, Some(_)) => {
                        index = far;
                        continue;
                    }
                    (None, None) => {}
                }
            }
            match stack.pop_within(|| visitor.t_cull()) {
                Some(next) => index = next as usize,
                None => return ControlFlow::Continue(()),
            }
        }
    }
}

/// The closest hit under the tie rule.
#[inline(always)]
pub(super) fn closest<S: Stats, W: BvhWalk>(
    prims: &PrimitiveSet,
    form: &W,
    ray: &Ray,
    stats: &mut S,
) -> Option<Hit> {
    let pr = PreparedRay::new(ray);
    let (t_min, t_max) = widen(ray.tmin, ray.tmax);
    let mut visitor = Nearest {
        prims,
        pr: &pr,
        best: None,
        cull: t_max,
    };
    let _ = form.walk(&pr, stats, t_min, &mut visitor);
    visitor.best
}

/// [`closest`]'s visitor: the best hit so far, and the culling distance it gives.
struct Nearest<'a> {
    prims: &'a PrimitiveSet,
    pr: &'a PreparedRay,
    best: Option<Hit>,
    cull: f32,
}

impl<S: Stats> Visitor<S> for Nearest<'_> {
    #[inline(always)]
    fn t_cull(&self) -> f32 {
        self.cull
    }

    #[inline(always)]
    fn leaf(&mut self, leaf: Leaf<'_>, stats: &mut S) -> ControlFlow<()> {
        let (best, cull) = (&mut self.best, &mut self.cull);
        leaf.intersect::<S, false>(self.prims, self.pr, stats, |h| {
            Hit::keep_closest(best, h);
            // keep_closest leaves the least t in `best`.
            *cull = cull.min(widen(0.0, h.t).1);
            ControlFlow::Continue(())
        })
    }
}

/// Every hit, until `f` breaks.
#[inline(always)]
pub(super) fn each<S: Stats, W: BvhWalk, F: FnMut(Hit) -> ControlFlow<()>>(
    prims: &PrimitiveSet,
    form: &W,
    ray: &Ray,
    stats: &mut S,
    f: F,
) -> ControlFlow<()> {
    let pr = PreparedRay::new(ray);
    let (t_min, t_max) = widen(ray.tmin, ray.tmax);
    let mut visitor = Every {
        prims,
        pr: &pr,
        t_max,
        f,
    };
    form.walk_unordered(&pr, stats, t_min, &mut visitor)
}

/// [`each`]'s visitor: every hit to `f`, the culling distance fixed.
struct Every<'a, F> {
    prims: &'a PrimitiveSet,
    pr: &'a PreparedRay,
    t_max: f32,
    f: F,
}

impl<S: Stats, F: FnMut(Hit) -> ControlFlow<()>> Visitor<S> for Every<'_, F> {
    #[inline(always)]
    fn t_cull(&self) -> f32 {
        self.t_max
    }

    #[inline(always)]
    fn leaf(&mut self, leaf: Leaf<'_>, stats: &mut S) -> ControlFlow<()> {
        leaf.intersect::<S, true>(self.prims, self.pr, stats, &mut self.f)
    }
}
