//! `obvhs-bvh2`: obvhs's binary BVH, traced by its `ray_traverse_dynamic` with a stack
//! sized from the built tree.

use super::ObvhsConfig;
use super::frame::Handed;
use super::group::{Common, build_over};
use super::sah::bvh2_sah;
use crate::accelerator::{Accelerator, BuildInfo};
use crate::prims::{PreparedRay, PrimitiveSet};
use crate::stats::{Counted, Stats};
use ::obvhs::bvh2::Bvh2;
use ::obvhs::bvh2::node::Bvh2Node;
use ::obvhs::faststack::{HeapStack, StackStack};
use ::obvhs::ray::{Ray as ORay, RayHit};
use raylab_geom::{Hit, Ray};
use std::ops::ControlFlow;
use std::time::Duration;

/// obvhs's binary BVH over a [`PrimitiveSet`].
#[derive(Clone)]
pub struct ObvhsBvh2<'p> {
    common: Common<'p>,
    bvh: Option<Bvh2>,
    /// Depth of the deepest leaf (root at 0), which bounds the traversal stack.
    depth: u32,
    config: ObvhsConfig,
}

impl std::fmt::Debug for ObvhsBvh2<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // obvhs's Bvh2 has no Debug; its size says enough.
        f.debug_struct("ObvhsBvh2")
            .field("nodes", &self.bvh.as_ref().map_or(0, |b| b.nodes.len()))
            .field("depth", &self.depth)
            .field("config", &self.config)
            .finish()
    }
}

/// Largest stack need for which a fixed array is used (obvhs's own first size, 96).
const BVH2_ARRAY_STACK: u32 = 95;

impl<'p> ObvhsBvh2<'p> {
    /// Builds over `prims` with obvhs's `build_bvh2`.
    pub fn build(prims: &'p PrimitiveSet, config: ObvhsConfig) -> Result<Self, String> {
        let (common, bvh) = build_over(
            prims,
            |boxes| {
                ::obvhs::bvh2::builder::build_bvh2(
                    boxes,
                    config.preset.params(),
                    &mut Duration::default(),
                )
            },
            |bvh| &bvh.primitive_indices,
        )?;
        let depth = bvh.as_ref().map_or(0, bvh2_depth);
        Ok(Self {
            common,
            bvh,
            depth,
            config,
        })
    }

    /// The parameters it was built with.
    pub fn config(&self) -> ObvhsConfig {
        self.config
    }

    /// Depth of the deepest leaf.
    pub fn depth(&self) -> u32 {
        self.depth
    }

    /// obvhs's `ray_traverse_dynamic` with a stack of room for the tree's depth; `prim`
    /// is called for each candidate primitive id and returns `Break` to stop.
    #[inline(always)]
    fn traverse<S: Stats>(
        &self,
        handed: &Handed,
        stats: &mut S,
        mut prim: impl FnMut(u32, &mut ORay, &mut S) -> ControlFlow<()>,
    ) -> ControlFlow<()> {
        let Some(bvh) = &self.bvh else {
            return ControlFlow::Continue(());
        };
        let common = &self.common;
        let mut flow = ControlFlow::Continue(());
        let mut leaf = |node: &Bvh2Node, ray: &mut ORay, _: &mut RayHit| -> bool {
            stats.leaf_visited();
            for slot in node.first_index..node.first_index + node.prim_count {
                let index = bvh.primitive_indices[slot as usize];
                if common
                    .each_prim(index, |id| prim(id, ray, stats))
                    .is_break()
                {
                    flow = ControlFlow::Break(());
                    return false;
                }
            }
            true
        };
        let need = self.depth + 1;
        let mut hit = RayHit::none();
        if need <= BVH2_ARRAY_STACK {
            let mut stack = StackStack::<u32, 96>::default();
            bvh.ray_traverse_dynamic(&mut stack, handed.ray, &mut hit, &mut leaf);
        } else {
            let mut stack = HeapStack::<u32>::new_with_capacity(need as usize);
            bvh.ray_traverse_dynamic(&mut stack, handed.ray, &mut hit, &mut leaf);
        }
        flow
    }
}

/// Depth of the deepest leaf of a BVH2, the root at 0.
fn bvh2_depth(bvh: &Bvh2) -> u32 {
    let mut deepest = 0;
    let mut work = vec![(0u32, 0u32)];
    while let Some((i, d)) = work.pop() {
        let node = &bvh.nodes[i as usize];
        if node.is_leaf() {
            deepest = deepest.max(d);
        } else {
            work.push((node.first_index, d + 1));
            work.push((node.first_index + 1, d + 1));
        }
    }
    deepest
}

impl Accelerator for ObvhsBvh2<'_> {
    fn prims(&self) -> &PrimitiveSet {
        self.common.prims
    }

    fn closest_hit<S: Stats>(&self, ray: &Ray, stats: &mut S) -> Option<Hit> {
        let pr = PreparedRay::new(ray);
        let handed = match self.common.frame.hand(ray) {
            Ok(Some(h)) => h,
            Ok(None) => return None,
            Err(()) => return self.common.closest_exhaustive(&pr, stats),
        };
        let prims = self.common.prims;
        let mut best: Option<Hit> = None;
        let _ = self.traverse(&handed, stats, |id, oray, stats| {
            stats.prim_tested();
            if let Some(h) = prims.intersect(id, &pr, stats) {
                Hit::keep_closest(&mut best, h);
                let t = best.map_or(h.t, |b| b.t);
                oray.tmax = handed.cull(t);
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
        let handed = match self.common.frame.hand(ray) {
            Ok(Some(h)) => h,
            Ok(None) => return ControlFlow::Continue(()),
            Err(()) => return self.common.each_exhaustive(&pr, stats, &mut f),
        };
        let prims = self.common.prims;
        self.traverse(&handed, stats, |id, _, stats| {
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
        let (sah, leaves) = bvh2_sah(bvh, &self.common);
        let nodes = bvh.nodes.len() as u64;
        BuildInfo {
            nodes: nodes - leaves,
            leaves,
            prim_refs: self
                .common
                .prim_count(bvh.primitive_indices.iter().copied()) as u64,
            max_depth: self.depth,
            bytes: (std::mem::size_of::<Self>()
                + bvh.nodes.len() * std::mem::size_of::<Bvh2Node>()
                + (bvh.primitive_indices.len() + bvh.parents.len() + bvh.primitives_to_nodes.len())
                    * 4
                + self.common.groups_bytes()) as u64,
            build_time: Duration::ZERO,
            sah_cost: Some(sah),
            isa: None,
            parallel_build: false,
        }
    }

    fn counted(&self) -> Counted {
        Counted {
            nodes: false,
            boxes: false,
            prims: true,
            leaves: true,
        }
    }
}
