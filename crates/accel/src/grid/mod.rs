//! The uniform grid: a resolution from the density rule, compact cell lists, and the
//! 3D-DDA of Amanatides & Woo 1987 ("A Fast Voxel Traversal Algorithm for Ray Tracing").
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
/// cargo run --release -p raylab-tests --example spatial_params -- --accel \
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
/// very same numbers.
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
}

impl<'p> Grid<'p> {
    /// Builds a grid with about `lambda` cells per primitive, mailboxing on or off.
    pub fn build(prims: &'p PrimitiveSet, lambda: f32, mailbox: bool) -> Self {
        build::build(prims, lambda, mailbox)
    }

    /// Cells on each axis.
    pub fn resolution(&self) -> [u32; 3] {
        self.res
    }

    pub fn cells(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// The primitive ids of cell `(x, y, z)`.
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
        let non_empty = self.offsets.windows(2).filter(|w| w[1] > w[0]).count();
        let planes: usize = self.planes.iter().map(Vec::len).sum();
        BuildInfo {
            nodes: self.cells() as u64,
            leaves: non_empty as u64,
            prim_refs: self.ids.len() as u64,
            max_depth: 0,
            bytes: (std::mem::size_of::<Self>()
                + 4 * (self.offsets.len() + self.ids.len() + planes)) as u64,
            build_time: Duration::ZERO,
            sah_cost: None,
            isa: None,
        }
    }
}

#[cfg(test)]
mod tests;
