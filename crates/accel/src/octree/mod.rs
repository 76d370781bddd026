//! The octree: a top-down build over a cubic root, and the parametric traversal of
//! Revelles, Ureña & Lastra 2000 ("An Efficient Parametric Algorithm for Octree
//! Traversal", WSCG), front to back.
//!
//! [`build`] subdivides; [`traverse`] walks. Exactness against the naive structure rests
//! on the margin of [`crate::spatial`].

mod build;
mod traverse;

use crate::accelerator::{Accelerator, BuildInfo};
use crate::prims::PrimitiveSet;
use crate::spatial::{self, Tolerance};
use crate::stats::Stats;
use raylab_geom::{Aabb, Hit, Ray};
use std::ops::ControlFlow;
use std::time::Duration;

/// Default depth limit, chosen with the `spatial_params` example:
///
/// ```text
/// cargo run --release -p raylab-tests --features tools --example spatial_params -- --accel \
///     octree:max_depth=8,octree:max_depth=10,octree:max_depth=12,octree:max_depth=16
/// ```
///
/// On `builtin:soup?n=100000` every limit from 8 up gives the same tree (it stops
/// subdividing on its own); on the example's teapot-in-a-stadium stand-in (a dense unit
/// cube of triangles inside a sparse 100-unit one) primitive tests per primary ray keep
/// falling up to depth 12, and deeper limits gain nothing but build time.
pub const DEFAULT_MAX_DEPTH: u32 = 12;

/// Default most primitives a node may hold before it is subdivided, chosen with the same
/// example and `--accel octree:leaf=4,octree:leaf=8,octree:leaf=16,octree:leaf=32`: on
/// the 100k soup 8 was the fastest on random rays and within a few percent of the best
/// on the other kinds, and on the stadium stand-in it did about as little work as 4. The default suite's
/// `params` experiment repeats the sweep (`results/default/params.csv`,
/// `params-octree.png`).
pub const DEFAULT_LEAF: usize = 8;

/// The deepest an octree may be. Cells of depth 16 are 2^-16 of the root's side, no
/// larger than the assignment margin (2^-15 of the largest coordinate, see
/// [`crate::spatial`]): deeper cells would all hold the same primitives. It also sizes
/// the traversal stack, which holds one frame per interior level.
pub const MAX_DEPTH: u32 = 16;

/// Whether the queries skip primitives already tested in an earlier leaf: with the
/// mailbox the same example counted fewer primitive tests on the 100k soup and on the
/// stadium stand-in, at the same time per ray within the noise (measured by flipping
/// this constant and rerunning the example).
const MAILBOX: bool = true;

/// One node, 8 bytes: a leaf holds `ids[first..first + count]`; an interior node has
/// `count == INTERIOR` and its eight children in sibling group `first`, child `i` being the
/// octant with the upper half in x if `i & 4`, in y if `i & 2`, in z if `i & 1`
/// (Revelles et al.'s numbering).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct OctreeNode {
    first: u32,
    count: u32,
}

/// The `count` that marks an interior node.
const INTERIOR: u32 = u32::MAX;

impl OctreeNode {
    /// A leaf with no primitives, what every node is until the build decides.
    const EMPTY: Self = Self { first: 0, count: 0 };

    #[inline]
    fn is_interior(&self) -> bool {
        self.count == INTERIOR
    }
}

/// The eight children of one interior node, in one 64-byte cache line, since the walk
/// visits up to four of them in a row (`first` of an interior node indexes these
/// groups). Aligning the groups changed no measured time on the 100k soup.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(C, align(64))]
struct Siblings([OctreeNode; 8]);

/// The midpoint of `[lo, hi]`: build and walk both split with this, so they agree on
/// every boundary to the bit.
#[inline]
fn mid(lo: f32, hi: f32) -> f32 {
    0.5 * (lo + hi)
}

/// An octree over a [`PrimitiveSet`].
#[derive(Clone, Debug)]
pub struct Octree<'p> {
    prims: &'p PrimitiveSet,
    tol: Tolerance,
    /// The cube around the primitives' bounds padded by the margin.
    root: Aabb,
    /// The root node; `None` when there are no primitives.
    top: Option<OctreeNode>,
    groups: Vec<Siblings>,
    ids: Vec<u32>,
    depth: u32,
    sah_cost: f64,
}

impl<'p> Octree<'p> {
    /// Builds an octree at most `max_depth` (clamped to [`MAX_DEPTH`]) deep whose nodes
    /// are subdivided while they hold more than `leaf` primitives.
    pub fn build(prims: &'p PrimitiveSet, max_depth: u32, leaf: usize) -> Self {
        build::build(prims, max_depth.min(MAX_DEPTH), leaf)
    }

    /// Depth of the deepest leaf.
    pub fn depth(&self) -> u32 {
        self.depth
    }
}

impl Accelerator for Octree<'_> {
    fn prims(&self) -> &PrimitiveSet {
        self.prims
    }

    fn closest_hit<S: Stats>(&self, ray: &Ray, stats: &mut S) -> Option<Hit> {
        spatial::closest_hit::<_, _, MAILBOX>(self, ray, stats)
    }

    fn for_each_hit<S: Stats, F: FnMut(Hit) -> ControlFlow<()>>(
        &self,
        ray: &Ray,
        stats: &mut S,
        f: F,
    ) -> ControlFlow<()> {
        spatial::for_each_hit::<_, _, MAILBOX>(self, ray, stats, f)
    }

    fn any_hit<S: Stats>(&self, ray: &Ray, stats: &mut S) -> bool {
        spatial::any_hit::<_, _, MAILBOX>(self, ray, stats)
    }

    fn info(&self) -> BuildInfo {
        let all = self.top.iter().chain(self.groups.iter().flat_map(|g| &g.0));
        let (interior, total) = all.fold((0, 0), |(i, t), n| (i + n.is_interior() as u64, t + 1));
        BuildInfo {
            nodes: interior,
            leaves: total - interior,
            prim_refs: self.ids.len() as u64,
            max_depth: self.depth,
            bytes: (std::mem::size_of::<Self>()
                + std::mem::size_of::<Siblings>() * self.groups.len()
                + 4 * self.ids.len()) as u64,
            build_time: Duration::ZERO,
            sah_cost: Some(self.sah_cost),
            isa: None,
            parallel_build: false,
        }
    }
}

#[cfg(test)]
mod tests;
