//! The uniform grid: a resolution from the density rule, compact cell lists, and the
//! 3D-DDA of Amanatides & Woo 1987 ("A Fast Voxel Traversal Algorithm for Ray Tracing").
//! With `levels > 1` it is a hierarchical grid: each dense cell holds a grid of its own,
//! walked by the same DDA over the ray's interval in that cell (Jevans & Wyvill 1989,
//! "Adaptive voxel subdivision for ray tracing"; Kalojanni et al. 2009 build two-level
//! grids the same way on the GPU), so that a small dense object in a large sparse scene
//! (the teapot in a stadium) is not tested as a handful of crowded cells.
//!
//! [`build`] turns the primitive set into cells; [`traverse`] walks them. Exactness
//! against the naive structure rests on the margin of [`crate::spatial`].

mod build;
mod traverse;

use crate::accelerator::{Accelerator, BuildInfo};
use crate::prims::PrimitiveSet;
use crate::spatial::{self, Tolerance};
use crate::stats::Stats;
use raylab_geom::{Aabb, Hit, Ray, Vec3};
use std::ops::ControlFlow;
use std::time::Duration;

pub use build::resolution;

/// Default cells per primitive λ of the density rule, chosen with the `spatial_params`
/// example (one thread):
///
/// ```text
/// cargo run --release -p raylab-tests --features tools --example spatial_params -- --accel \
///     grid:lambda=0.5,grid:lambda=1,grid:lambda=2,grid:lambda=4,grid:lambda=8,grid:lambda=16
/// ```
///
/// λ = 2 was the fastest on `builtin:soup?n=100000` for every ray kind; a scene of a few
/// large triangles (`builtin:soup?n=300&seed=7&size=6`, among the example's default
/// scenes) prefers a finer grid, by little in absolute time per ray. The default suite's
/// `params` experiment repeats the sweep (`results/default/params.csv`,
/// `params-grid.png`).
pub const DEFAULT_LAMBDA: f32 = 2.0;

/// Whether mailboxing is on by default: at the default λ on the same soup it cut
/// primitive tests and time per ray for every kind, and at other λ it made no
/// difference beyond the noise (the same example with
/// `--accel grid:lambda=2,grid:lambda=2,mailbox=off`; the default suite's `params`
/// experiment has both rows).
pub const DEFAULT_MAILBOX: bool = true;

/// Default number of levels: one, the uniform grid.
pub const DEFAULT_LEVELS: u32 = 1;

/// The most levels a hierarchical grid may have.
pub const MAX_LEVELS: u32 = 4;

/// A cell holding more primitives than this gets a grid of its own when levels remain:
/// fewer would make sub-grids of one or two cells per axis, which cost a DDA setup and
/// save no test.
pub const DENSE_CELL: usize = 16;

/// The `sub_of` entry of a cell that has no grid of its own.
const NO_SUB: u32 = u32::MAX;

/// The most cells a grid may have, whatever λ asks for: 2^24 cells keep the offsets
/// array at 64 MiB.
pub const MAX_CELLS: usize = 1 << 24;

/// The most primitive references a grid stores per primitive; a finer grid that needs
/// more is halved on each axis until it fits. Cells far smaller than the primitives
/// (100k copies of one triangle across the scene) put each primitive in thousands of
/// cells, 5 GB of references; this keeps build memory within a fixed number of bytes
/// per primitive (the stress suite's `build-memory` rows check it). No built-in scene
/// at its defaults comes near it.
pub const MAX_REFS_PER_PRIM: usize = 64;

/// A uniform grid over a [`PrimitiveSet`].
///
/// Layout: cell `(x, y, z)` has index `x + nx·(y + ny·z)`; its primitive ids are
/// `ids[offsets[c]..offsets[c + 1]]`, ascending. Cell boundaries are stored per axis
/// (`planes[a]`, `n_a + 1` values) so that building and walking compare against the
/// very same numbers. A cell refined by a grid of its own (`subs[sub_of[c]]`, whose
/// boundaries start and end on the cell's) has an empty list here.
#[derive(Clone, Debug)]
pub struct Grid<'p> {
    prims: &'p PrimitiveSet,
    tol: Tolerance,
    /// The primitives' bounds padded by the margin; empty when there are no primitives.
    bounds: Aabb,
    res: [u32; 3],
    /// Cells per unit length on each axis, to find the cell of a point.
    inv_cell: Vec3,
    planes: [Vec<f32>; 3],
    offsets: Vec<u32>,
    ids: Vec<u32>,
    mailbox: bool,
    /// Per cell, the index in `subs` of the grid refining it, or `NO_SUB`; empty when
    /// no cell is refined.
    sub_of: Vec<u32>,
    subs: Vec<Grid<'p>>,
}

impl<'p> Grid<'p> {
    /// Builds a grid with about `lambda` cells per primitive, mailboxing on or off, and
    /// `levels` levels (1 for a uniform grid; clamped to [`MAX_LEVELS`]).
    pub fn build(prims: &'p PrimitiveSet, lambda: f32, mailbox: bool, levels: u32) -> Self {
        build::build(prims, lambda, mailbox, levels.clamp(1, MAX_LEVELS))
    }

    /// Cells on each axis.
    pub fn resolution(&self) -> [u32; 3] {
        self.res
    }

    /// Cells of the top level.
    pub fn cells(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// The grids refining dense cells (empty for a uniform grid).
    pub fn subgrids(&self) -> &[Grid<'p>] {
        &self.subs
    }

    /// The sub-grid refining cell index `c`, if any.
    #[inline]
    fn sub(&self, c: usize) -> Option<&Grid<'p>> {
        match self.sub_of.get(c) {
            Some(&s) if s != NO_SUB => Some(&self.subs[s as usize]),
            _ => None,
        }
    }

    /// Cells, non-empty leaf cells, primitive references, levels and bytes of this
    /// grid and every grid below it.
    fn totals(&self) -> (u64, u64, u64, u32, u64) {
        let planes: usize = self.planes.iter().map(Vec::len).sum();
        let own = 4 * (self.offsets.len() + self.ids.len() + planes + self.sub_of.len());
        let mut t = (
            self.cells() as u64,
            self.offsets.windows(2).filter(|w| w[1] > w[0]).count() as u64,
            self.ids.len() as u64,
            1,
            (std::mem::size_of::<Self>() + own) as u64,
        );
        for s in &self.subs {
            let (cells, leaves, refs, levels, bytes) = s.totals();
            t.0 += cells;
            t.1 += leaves;
            t.2 += refs;
            t.3 = t.3.max(levels + 1);
            t.4 += bytes;
        }
        t
    }

    /// The primitive ids of top-level cell `(x, y, z)` (empty for a refined cell).
    pub fn cell(&self, x: u32, y: u32, z: u32) -> &[u32] {
        let c = (x + self.res[0] * (y + self.res[1] * z)) as usize;
        &self.ids[self.offsets[c] as usize..self.offsets[c + 1] as usize]
    }
}

impl Accelerator for Grid<'_> {
    fn prims(&self) -> &PrimitiveSet {
        self.prims
    }

    fn closest_hit<S: Stats>(&self, ray: &Ray, stats: &mut S) -> Option<Hit> {
        if self.mailbox {
            spatial::closest_hit::<_, _, true>(self, ray, stats)
        } else {
            spatial::closest_hit::<_, _, false>(self, ray, stats)
        }
    }

    fn for_each_hit<S: Stats, F: FnMut(Hit) -> ControlFlow<()>>(
        &self,
        ray: &Ray,
        stats: &mut S,
        f: F,
    ) -> ControlFlow<()> {
        if self.mailbox {
            spatial::for_each_hit::<_, _, true>(self, ray, stats, f)
        } else {
            spatial::for_each_hit::<_, _, false>(self, ray, stats, f)
        }
    }

    fn any_hit<S: Stats>(&self, ray: &Ray, stats: &mut S) -> bool {
        if self.mailbox {
            spatial::any_hit::<_, _, true>(self, ray, stats)
        } else {
            spatial::any_hit::<_, _, false>(self, ray, stats)
        }
    }

    fn info(&self) -> BuildInfo {
        let (cells, leaves, prim_refs, levels, bytes) = self.totals();
        BuildInfo {
            nodes: cells,
            leaves,
            prim_refs,
            max_depth: levels - 1,
            bytes,
            build_time: Duration::ZERO,
            sah_cost: None,
            isa: None,
            parallel_build: false,
        }
    }
}

#[cfg(test)]
mod tests;
