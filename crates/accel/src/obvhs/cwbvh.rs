//! `obvhs-cwbvh`: obvhs's compressed 8-wide BVH, traced through its `traverse!` macro with
//! the adapter's own stack and counts.

use super::ObvhsConfig;
use super::frame::Handed;
use super::group::{Common, build_over};
use super::sah::cw_sah;
use crate::accelerator::{Accelerator, BuildInfo};
use crate::prims::{PreparedRay, PrimitiveSet};
use crate::stats::Stats;
use ::obvhs::cwbvh::CwBvh;
use ::obvhs::cwbvh::node::CwBvhNode;
use ::obvhs::faststack::{FastStack, HeapStack, StackStack};
use ::obvhs::traverse;
use glam::{UVec2, Vec3A, uvec2};
use raylab_geom::{Hit, Ray};
use std::ops::ControlFlow;
use std::time::Duration;

/// obvhs's compressed wide BVH over a [`PrimitiveSet`].
#[derive(Clone, Debug)]
pub struct ObvhsCwbvh<'p> {
    common: Common<'p>,
    bvh: Option<CwBvh>,
    /// Levels of CWBVH nodes (1 for a root only), which bounds the traversal stack.
    levels: u32,
    config: ObvhsConfig,
}

/// Largest stack need for which obvhs's own 32-entry `StackStack` is used: it keeps 31
/// entries and overwrites on the 32nd push.
const CWBVH_ARRAY_STACK: u32 = 30;

/// The traversal state the `traverse!` macro works on: obvhs's `Traversal` with a
/// stack chosen by the adapter.
struct CwState<St> {
    stack: St,
    current_group: UVec2,
    primitive_group: UVec2,
    oct_inv4: u32,
    primitive_id: u32,
    hitmask: u32,
}

impl<St: FastStack<UVec2>> CwState<St> {
    fn new(stack: St, dir: Vec3A) -> Self {
        // obvhs's private `ray_get_octant_inv4` (cwbvh/mod.rs), which orders children.
        let oct_inv4 = (if dir.x < 0.0 { 0 } else { 0x0404_0404 })
            | (if dir.y < 0.0 { 0 } else { 0x0202_0202 })
            | (if dir.z < 0.0 { 0 } else { 0x0101_0101 });
        Self {
            stack,
            current_group: uvec2(0, 0x8000_0000),
            primitive_group: UVec2::ZERO,
            oct_inv4,
            primitive_id: 0,
            hitmask: 0,
        }
    }
}

/// Counts the work of one CWBVH node whose children were tested with result `hitmask`.
#[inline(always)]
fn count_cw_node<S: Stats>(node: &CwBvhNode, hitmask: u32, stats: &mut S) {
    stats.node_visited();
    for ch in 0..8 {
        let meta = node.child_meta[ch];
        if meta == 0 {
            continue;
        }
        stats.box_tested();
        // A leaf slot's primitives occupy hitmask bits from `meta & 31` on.
        if node.is_leaf(ch) && hitmask & (1 << (meta & 0b1_1111)) != 0 {
            stats.leaf_visited();
        }
    }
}

impl<'p> ObvhsCwbvh<'p> {
    /// Builds over `prims` with obvhs's `build_cwbvh`.
    pub fn build(prims: &'p PrimitiveSet, config: ObvhsConfig) -> Result<Self, String> {
        let (common, bvh) = build_over(
            prims,
            |boxes| {
                ::obvhs::cwbvh::builder::build_cwbvh(
                    boxes,
                    config.preset.params(),
                    &mut Duration::default(),
                )
            },
            |bvh| &bvh.primitive_indices,
        )?;
        let levels = bvh.as_ref().map_or(0, cw_levels);
        Ok(Self {
            common,
            bvh,
            levels,
            config,
        })
    }

    /// The parameters it was built with.
    pub fn config(&self) -> ObvhsConfig {
        self.config
    }

    /// Levels of CWBVH nodes.
    pub fn levels(&self) -> u32 {
        self.levels
    }

    /// The obvhs tree, if any primitive was given.
    pub fn tree(&self) -> Option<&CwBvh> {
        self.bvh.as_ref()
    }

    /// Runs `traverse!` with a stack of room for the tree's depth, calling `prim` for
    /// each candidate primitive id; `prim` returns `Break` to stop.
    #[inline(always)]
    fn traverse<S: Stats>(
        &self,
        handed: &mut Handed,
        stats: &mut S,
        prim: impl FnMut(u32, &mut Handed, &mut S) -> ControlFlow<()>,
    ) -> ControlFlow<()> {
        let Some(bvh) = &self.bvh else {
            return ControlFlow::Continue(());
        };
        let common = &self.common;
        let mut prim = prim;
        let prim = |index: u32, handed: &mut Handed, stats: &mut S| {
            common.each_prim(index, |id| prim(id, handed, stats))
        };
        let need = self.levels + 1;
        if need <= CWBVH_ARRAY_STACK {
            cw_traverse(bvh, StackStack::<UVec2, 32>::default(), handed, stats, prim)
        } else {
            let stack = HeapStack::<UVec2>::new_with_capacity(need as usize);
            cw_traverse(bvh, stack, handed, stats, prim)
        }
    }
}

/// obvhs's `traverse!` over `bvh`, with the adapter's stack, counts and primitive step.
#[inline(always)]
fn cw_traverse<S: Stats, St: FastStack<UVec2>>(
    bvh: &CwBvh,
    stack: St,
    handed: &mut Handed,
    stats: &mut S,
    mut prim: impl FnMut(u32, &mut Handed, &mut S) -> ControlFlow<()>,
) -> ControlFlow<()> {
    let mut state = CwState::new(stack, handed.ray.direction);
    let mut node: &CwBvhNode;
    let mut flow = ControlFlow::Continue(());
    'query: {
        traverse!(
            bvh,
            node,
            state,
            {
                let hitmask = node.intersect_ray(&handed.ray, state.oct_inv4);
                count_cw_node(node, hitmask, stats);
                hitmask
            },
            {
                let id = bvh.primitive_indices[state.primitive_id as usize];
                if prim(id, handed, stats).is_break() {
                    flow = ControlFlow::Break(());
                    break 'query;
                }
            }
        );
    }
    flow
}

/// Levels of CWBVH nodes below and including the root.
fn cw_levels(bvh: &CwBvh) -> u32 {
    let mut deepest = 0;
    let mut work = vec![(0u32, 1u32)];
    while let Some((i, level)) = work.pop() {
        deepest = deepest.max(level);
        let node = &bvh.nodes[i as usize];
        for ch in 0..8 {
            if node.child_meta[ch] != 0 && !node.is_leaf(ch) {
                work.push((node.child_node_index(ch), level + 1));
            }
        }
    }
    deepest
}

impl Accelerator for ObvhsCwbvh<'_> {
    fn prims(&self) -> &PrimitiveSet {
        self.common.prims
    }

    fn closest_hit<S: Stats>(&self, ray: &Ray, stats: &mut S) -> Option<Hit> {
        let pr = PreparedRay::new(ray);
        let mut handed = match self.common.frame.hand(ray) {
            Ok(Some(h)) => h,
            Ok(None) => return None,
            Err(()) => return self.common.closest_exhaustive(&pr, stats),
        };
        let prims = self.common.prims;
        let mut best: Option<Hit> = None;
        let _ = self.traverse(&mut handed, stats, |id, handed, stats| {
            stats.prim_tested();
            if let Some(h) = prims.intersect(id, &pr, stats) {
                Hit::keep_closest(&mut best, h);
                let t = best.map_or(h.t, |b| b.t);
                handed.ray.tmax = handed.cull(t);
            }
            ControlFlow::Continue(())
        });
        best
    }

    fn for_each_hit<S: Stats, F: FnMut(Hit) -> ControlFlow<()>>(
        &self,
        ray: &Ray,
        stats: &mut S,
        mut f: F,
    ) -> ControlFlow<()> {
        let pr = PreparedRay::new(ray);
        let mut handed = match self.common.frame.hand(ray) {
            Ok(Some(h)) => h,
            Ok(None) => return ControlFlow::Continue(()),
            Err(()) => return self.common.each_exhaustive(&pr, stats, &mut f),
        };
        let prims = self.common.prims;
        self.traverse(&mut handed, stats, |id, _, stats| {
            stats.prim_tested();
            prims.each_hit(id, &pr, stats, &mut f)
        })
    }

    fn info(&self) -> BuildInfo {
        let Some(bvh) = &self.bvh else {
            return BuildInfo {
                bytes: std::mem::size_of::<Self>() as u64,
                sah_cost: None,
                isa: None,
                ..BuildInfo::default()
            };
        };
        let (sah, leaves) = cw_sah(bvh, &self.common);
        BuildInfo {
            nodes: bvh.nodes.len() as u64,
            leaves,
            prim_refs: self
                .common
                .prim_count(bvh.primitive_indices.iter().copied()) as u64,
            max_depth: self.levels,
            bytes: (std::mem::size_of::<Self>()
                + bvh.nodes.len() * std::mem::size_of::<CwBvhNode>()
                + bvh.primitive_indices.len() * 4
                + self.common.groups_bytes()) as u64,
            build_time: Duration::ZERO,
            sah_cost: Some(sah),
            isa: None,
            parallel_build: false,
        }
    }
}
