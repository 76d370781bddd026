//! The k-d tree: one tree, three ways to choose the split (midpoint, median, SAH), so the
//! harness can show what the surface area heuristic buys.
//!
//! - [`build_simple`]: spatial middle or object median of the longest axis.
//! - [`build_sah`]: the O(N log N) SAH build with perfect splits (Wald & Havran 2006).
//! - [`node`]: the flat 8-byte-node layout both builders write (pbrt-v3 `KdAccelNode`).
//! - [`traverse`]: front-to-back traversal with a bounded stack (pbrt-v3 `KdTreeAccel`).
//!
//! A primitive is put in every leaf whose cell its exact clipped bounds
//! ([`PrimitiveSet::clipped_bounds`]) overlap; one that only touches a split plane from
//! one side stays on that side. The tree stores ids only and tests them with the same
//! kernels as every other structure.

mod build_sah;
mod build_simple;
mod node;
mod traverse;

#[cfg(test)]
mod tests;

pub use build_sah::SAH_MAX_PRIMS;
pub use node::KdNode;

use crate::accelerator::{Accelerator, BuildInfo};
use crate::prims::PrimitiveSet;
use crate::sah::{SahConstants, tree_cost};
use crate::stats::Stats;
use node::FlatTree;
use raylab_geom::{Aabb, Hit, Ray};
use std::ops::ControlFlow;
use std::time::Duration;

/// The deepest tree any build may make, and so the size of the traversal stack: a ray
/// has at most one pending far child per level, so 64 entries can never overflow. The
/// default depth rule stays below it for any `u32` primitive count (8 + 1.3·32 < 50).
pub const MAX_DEPTH_LIMIT: u32 = 64;

/// Bad refines allowed on one root-to-leaf path before a leaf is forced (pbrt-v3
/// `KdTreeAccel::buildTree`; Mitsuba's `maxBadRefines` is the same 3).
const MAX_BAD_REFINES: u32 = 3;

/// The two children of a node are built at once (`rayon::join`) only when each holds at
/// least this many primitives: a smaller subtree does not repay handing it to another
/// thread. A constant rather than anything derived from the pool, like the BVH's; and
/// since every subtree built apart is appended in depth-first order, the tree is the
/// serial build's wherever the cuts fall. Joins nest no deeper than the tree, at most
/// [`MAX_DEPTH_LIMIT`], so unlike the BVH's build no separate bound on their nesting is
/// needed.
const PAR_SUBTREE: usize = 4096;

/// How a node's split plane is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum KdSplit {
    /// The spatial middle of the cell's longest axis.
    Midpoint,
    /// The object median of the primitives' clipped-bounds centres on the cell's longest
    /// axis (the spatial middle when that median lies on the cell's boundary).
    Median,
    /// The cheapest plane of all three axes under the SAH, from perfect splits.
    Sah(SahCosts),
}

/// The SAH build's cost model: a split costs
/// `ct + ci·(1 − empty_bonus·[one side empty])·(P_L·N_L + P_R·N_R)` against `ci·N` for a
/// leaf, with `P = SA(child)/SA(node)`. Only the ratio `ci/ct` and the bonus shape the tree.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SahCosts {
    /// Cost of one traversal step.
    pub ct: f32,
    /// Cost of one primitive test.
    pub ci: f32,
    /// Fraction of the cost forgiven when a split cuts off empty space, in `[0, 1]`.
    pub empty_bonus: f32,
}

impl SahCosts {
    /// Defaults, chosen by measurement on `builtin:soup?n=100000` with the `kd_bench`
    /// example (`cargo run --release -p raylab-tests --features tools --example kd_bench
    /// -- sweep 'builtin:soup?n=100000' kd-sah:ci=0.5 kd-sah:ci=0.8 ...`, which ranks the configs
    /// by time per ray); the default suite's `params` experiment repeats a few of them
    /// (`results/default/params.csv`, `params-kd-sah.png`):
    /// - `ci/ct = 0.8`: a least-squares fit of traced CPU time per ray on node visits and
    ///   primitive tests per ray, over SAH trees built with many parameters and all four
    ///   ray kinds, weighs a primitive test at about 0.8 of a node visit (pbrt-v3 assumes
    ///   80, Mitsuba and Wald & Havran 1.33, pbrt-v4 5).
    /// - `empty_bonus = 0.2`, Wald & Havran's λ = 0.8: smaller bonuses were no faster,
    ///   and pbrt-v3's 0.5 was clearly slower, because cutting off thin empty slabs then
    ///   beats every real split and the depth limit is spent on them.
    pub const DEFAULT: Self = Self {
        ct: 1.0,
        ci: 0.8,
        empty_bonus: 0.2,
    };
}

/// When the builds stop splitting.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KdLimits {
    /// Deepest leaf; `None` for round(8 + 1.3·log2 N) (pbrt-v3).
    pub max_depth: Option<u32>,
    /// A node with at most this many primitives becomes a leaf.
    pub leaf: usize,
}

impl KdLimits {
    /// Defaults of every split rule: the pbrt-v3 depth rule, and leaves of up
    /// to 4 primitives (pbrt-v4's BVH leaf size), which among leaf sizes 1, 2, 4 and 8 on
    /// `builtin:soup?n=100000` was the best of both rules by nodes + 0.8 · primitive tests
    /// per ray and close to the fastest of each (`cargo run --release -p raylab-tests
    /// --features tools --example kd_bench -- sweep 'builtin:soup?n=100000'
    /// kd-median:leaf=1 ...`).
    pub const DEFAULT: Self = Self {
        max_depth: None,
        leaf: 4,
    };
}

impl Default for KdLimits {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// pbrt-v3's default depth bound, round(8 + 1.3·log2 N).
pub fn default_max_depth(prims: usize) -> u32 {
    (8.0 + 1.3 * (prims.max(1) as f64).log2()).round() as u32
}

/// A k-d tree over a [`PrimitiveSet`], built with one [`KdSplit`] and traversed
/// front to back; answers are identical to the naive structure's, bit for bit.
#[derive(Clone, Debug)]
pub struct KdTree<'p> {
    prims: &'p PrimitiveSet,
    bounds: Aabb,
    nodes: Vec<KdNode>,
    ids: Vec<u32>,
    info: BuildInfo,
}

impl<'p> KdTree<'p> {
    /// Builds the tree over `prims` with `rule`, stopping at `limits`, on the caller's
    /// rayon pool; the tree is the same on any number of threads.
    ///
    /// # Panics
    /// With [`KdSplit::Sah`], when `prims` holds [`SAH_MAX_PRIMS`] or more primitives.
    pub fn build(prims: &'p PrimitiveSet, rule: KdSplit, limits: KdLimits) -> Self {
        let max_depth = limits
            .max_depth
            .unwrap_or_else(|| default_max_depth(prims.len()))
            .min(MAX_DEPTH_LIMIT);
        let leaf = limits.leaf.max(1);
        let bounds = prims.bounds();
        let flat = match rule {
            KdSplit::Midpoint | KdSplit::Median => {
                build_simple::build(prims, rule == KdSplit::Median, max_depth, leaf)
            }
            KdSplit::Sah(costs) => build_sah::build(prims, costs, max_depth, leaf),
        };
        debug_assert!(flat.depth <= max_depth);
        let sah_cost = tree_cost(
            bounds.surface_area() as f64,
            flat.sah_nodes(bounds),
            SahConstants::SCORING,
        );
        let bytes = size_of::<Self>() as u64 + flat.bytes();
        let FlatTree {
            nodes,
            ids,
            interiors,
            leaves,
            prim_refs,
            depth,
        } = flat;
        Self {
            prims,
            bounds,
            nodes,
            ids,
            info: BuildInfo {
                nodes: interiors,
                leaves,
                prim_refs,
                max_depth: depth,
                bytes,
                build_time: Duration::ZERO,
                sah_cost: Some(sah_cost),
                isa: None,
                parallel_build: true,
            },
        }
    }

    /// The flat nodes, root first, depth-first with each below child after its parent.
    pub fn nodes(&self) -> &[KdNode] {
        &self.nodes
    }
}

impl Accelerator for KdTree<'_> {
    fn prims(&self) -> &PrimitiveSet {
        self.prims
    }

    #[inline]
    fn closest_hit<S: Stats>(&self, ray: &Ray, stats: &mut S) -> Option<Hit> {
        traverse::closest_hit(self, ray, stats)
    }

    #[inline]
    fn for_each_hit<S: Stats, F: FnMut(Hit) -> ControlFlow<()>>(
        &self,
        ray: &Ray,
        stats: &mut S,
        f: F,
    ) -> ControlFlow<()> {
        traverse::for_each_hit(self, ray, stats, f)
    }

    fn info(&self) -> BuildInfo {
        self.info.clone()
    }
}
