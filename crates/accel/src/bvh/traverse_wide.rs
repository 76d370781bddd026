//! The walk of the wide forms.
//!
//! A node's `W` slab tests run lane-parallel (loops over lane arrays that the compiler
//! turns into one vector operation each), with the same operations on the same inputs
//! as the binary form's test, so each lane's entry distance is the one the binary walk
//! computes for that box. Hit lanes are visited nearest entry first:
//! the nearest is entered at once, the others pushed farthest first (ties by lane, for a
//! deterministic order). A popped entry is skipped when it starts beyond the culling
//! distance, exactly as in the binary walk.
//!
//! Only an interior node pushes, at most `W - 1` entries, and only while one of its
//! children is being walked, so the stack never holds more than
//! `(W - 1) · depth` entries: it is sized from the depth as in the binary walk.

use super::blocks::Blocks;
use super::traverse::{BvhWalk, Leaf, NodeStack, Visitor};
use super::wide::LaneNode;
use crate::prims::PreparedRay;
use crate::stats::Stats;
use raylab_geom::aabb::FAR_SCALE;
use std::ops::ControlFlow;

/// What the walk visits next: a node, or one leaf lane of a node (the node holds the
/// lane's primitive range). Packed in one `u32`, so that a pending entry is the binary
/// walk's 8-byte `(u32, f32)` and the two walks share their stacks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Entry<const W: usize>(u32);

/// An [`Entry`] unpacked.
enum Target {
    /// The node at this index.
    Node(u32),
    /// Lane `lane` of the node at index `node`, a leaf.
    Leaf { node: usize, lane: usize },
}

impl<const W: usize> Entry<W> {
    /// Set for a leaf lane, whose low bits are then its position `node · W + lane`.
    const LEAF: u32 = 1 << 31;

    /// The root node.
    const ROOT: Self = Self(0);

    /// The node at `index`.
    #[inline(always)]
    fn node(index: u32) -> Self {
        debug_assert!(index & Self::LEAF == 0, "node index {index} overflows");
        Self(index)
    }

    /// Leaf lane `lane` of the node at `node`.
    #[inline(always)]
    fn leaf(node: u32, lane: usize) -> Self {
        Self(Self::LEAF | (node * W as u32 + lane as u32))
    }

    #[inline(always)]
    fn target(self) -> Target {
        if self.0 & Self::LEAF != 0 {
            let position = (self.0 & !Self::LEAF) as usize;
            Target::Leaf {
                node: position / W,
                lane: position % W,
            }
        } else {
            Target::Node(self.0)
        }
    }
}

/// The walk of a `W`-wide form of nodes `N` (exact or quantized).
pub(super) struct WideWalk<'a, N, const W: usize> {
    /// Nodes, the root first.
    pub nodes: &'a [N],
    pub prim_ids: &'a [u32],
    /// The leaves' triangles in blocks.
    pub blocks: &'a Blocks,
}

/// The ray as the lane-parallel slab test reads it: origin and reciprocal direction per
/// axis, and per axis which corner (0 lower, 1 upper) is the near plane.
struct BoxRay {
    origin: [f32; 3],
    inv_dir: [f32; 3],
    near: [usize; 3],
}

impl BoxRay {
    #[inline(always)]
    fn new(pr: &PreparedRay) -> Self {
        let (o, inv, neg) = (pr.ray.origin, pr.boxes.inv_dir(), pr.boxes.neg());
        Self {
            origin: o.to_array(),
            inv_dir: inv.to_array(),
            near: neg.map(usize::from),
        }
    }

    /// Entry distances of the `W` lanes within `[tmin, tmax]`, and the mask of lanes
    /// whose box the ray meets.
    ///
    /// Each running maximum is `if lo > t0 { lo } else { t0 }`, which is what
    /// `maxps(lo, t0)` computes (and the running minimum `minps`): when `lo` is the
    /// `0·∞ = NaN` of a ray in a slab's plane the comparison fails and the running value
    /// stays, as `f32::max` drops a NaN in the scalar test.
    #[inline(always)]
    fn entries<const W: usize>(
        &self,
        n: &impl LaneNode<W>,
        tmin: f32,
        tmax: f32,
    ) -> ([f32; W], u32) {
        let mut t0 = [tmin; W];
        let mut t1 = [tmax; W];
        for a in 0..3 {
            let near = self.near[a] & 1;
            let (o, inv) = (self.origin[a], self.inv_dir[a]);
            let (lo_planes, hi_planes) = (n.planes(near, a), n.planes(near ^ 1, a));
            for i in 0..W {
                let lo = (lo_planes[i] - o) * inv;
                let hi = (hi_planes[i] - o) * inv * FAR_SCALE;
                t0[i] = if lo > t0[i] { lo } else { t0[i] };
                t1[i] = if hi < t1[i] { hi } else { t1[i] };
            }
        }
        let mut mask = 0;
        for i in 0..W {
            mask |= u32::from(t0[i] <= t1[i]) << i;
        }
        let used = (1u32 << n.children().len) - 1;
        (t0, mask & used)
    }
}

impl<N: LaneNode<W>, const W: usize> WideWalk<'_, N, W> {
    /// The walk, entering the children a node's ray meets nearest first when `SORTED`,
    /// in lane order otherwise.
    #[inline(always)]
    fn walk_in<S: Stats, V: Visitor<S>, const SORTED: bool>(
        &self,
        pr: &PreparedRay,
        stats: &mut S,
        t_min: f32,
        visitor: &mut V,
    ) -> ControlFlow<()> {
        if self.nodes.is_empty() {
            return ControlFlow::Continue(());
        }
        let br = BoxRay::new(pr);
        let mut stack = NodeStack::new();
        let mut next = Entry::<W>::ROOT;
        loop {
            match next.target() {
                Target::Leaf { node, lane } => {
                    let n = &self.nodes[node];
                    let start = n.children().child[lane] as usize;
                    stats.node_visited();
                    stats.leaf_visited();
                    visitor.leaf(
                        Leaf {
                            ids: &self.prim_ids[start..][..n.children().count[lane] as usize],
                            blocks: Some((&self.blocks.blocks, start)),
                        },
                        stats,
                    )?;
                }
                Target::Node(index) => {
                    let n = &self.nodes[index as usize];
                    stats.node_visited();
                    for _ in 0..n.children().len {
                        stats.box_tested();
                    }
                    let (t, mut mask) = br.entries(n, t_min, visitor.t_cull());
                    if mask != 0 {
                        let entry = |lane: usize| {
                            if n.children().count[lane] > 0 {
                                Entry::leaf(index, lane)
                            } else {
                                Entry::node(n.children().child[lane])
                            }
                        };
                        if !SORTED {
                            let first = mask.trailing_zeros() as usize;
                            mask &= mask - 1;
                            while mask != 0 {
                                let lane = mask.trailing_zeros() as usize;
                                mask &= mask - 1;
                                stack.push((entry(lane).0, t[lane]));
                            }
                            next = entry(first);
                            continue;
                        }
                        // Hit lanes, nearest last, by insertion (at most `W`).
                        let mut hits = [(Entry::<W>::ROOT, 0.0f32); W];
                        let mut k = 0;
                        while mask != 0 {
                            let lane = mask.trailing_zeros() as usize;
                            mask &= mask - 1;
                            let item = (entry(lane), t[lane]);
                            let mut j = k;
                            while j > 0 && hits[j - 1].1 < item.1 {
                                hits[j] = hits[j - 1];
                                j -= 1;
                            }
                            hits[j] = item;
                            k += 1;
                        }
                        for &(pending, entry_t) in &hits[..k - 1] {
                            stack.push((pending.0, entry_t));
                        }
                        next = hits[k - 1].0;
                        continue;
                    }
                }
            }
            match stack.pop_within(|| visitor.t_cull()) {
                Some(packed) => next = Entry(packed),
                None => return ControlFlow::Continue(()),
            }
        }
    }
}

impl<N: LaneNode<W>, const W: usize> BvhWalk for WideWalk<'_, N, W> {
    #[inline(always)]
    fn walk<S: Stats, V: Visitor<S>>(
        &self,
        pr: &PreparedRay,
        stats: &mut S,
        t_min: f32,
        visitor: &mut V,
    ) -> ControlFlow<()> {
        self.walk_in::<S, V, true>(pr, stats, t_min, visitor)
    }

    /// The children a node's ray meets are entered in lane order, unsorted: with a fixed
    /// culling distance the order changes which leaves come first, never which are
    /// visited, and shadow rays, which stop at the first hit, gain nothing from sorting
    /// that pays for itself (Embree's and tinybvh's occlusion walks do the same).
    #[inline(always)]
    fn walk_unordered<S: Stats, V: Visitor<S>>(
        &self,
        pr: &PreparedRay,
        stats: &mut S,
        t_min: f32,
        visitor: &mut V,
    ) -> ControlFlow<()> {
        self.walk_in::<S, V, false>(pr, stats, t_min, visitor)
    }
}
