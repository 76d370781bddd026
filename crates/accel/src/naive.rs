//! The naive structure: every primitive against every ray.

use crate::accelerator::{Accelerator, BuildInfo};
use crate::prims::{PreparedRay, PrimitiveSet};
use crate::stats::Stats;
use raylab_geom::{Hit, Ray};
use std::ops::ControlFlow;
use std::time::Duration;

/// Tests every primitive in id order. It is the reference every other structure must
/// match, and the baseline that shows what a structure buys.
#[derive(Clone, Copy, Debug)]
pub struct Naive<'p> {
    prims: &'p PrimitiveSet,
}

impl<'p> Naive<'p> {
    /// "Builds" over `prims`: nothing to do.
    pub fn build(prims: &'p PrimitiveSet) -> Self {
        Self { prims }
    }
}

impl Accelerator for Naive<'_> {
    fn prims(&self) -> &PrimitiveSet {
        self.prims
    }

    fn closest_hit<S: Stats>(&self, ray: &Ray, stats: &mut S) -> Option<Hit> {
        self.prims.closest_exhaustive(&PreparedRay::new(ray), stats)
    }

    fn for_each_hit<S: Stats, F: FnMut(Hit) -> ControlFlow<()>>(
        &self,
        ray: &Ray,
        stats: &mut S,
        mut f: F,
    ) -> ControlFlow<()> {
        self.prims
            .each_exhaustive(&PreparedRay::new(ray), stats, &mut f)
    }

    fn info(&self) -> BuildInfo {
        BuildInfo {
            nodes: 0,
            leaves: 1,
            prim_refs: 0,
            max_depth: 0,
            bytes: std::mem::size_of::<Self>() as u64,
            build_time: Duration::ZERO,
            sah_cost: None,
            isa: None,
            parallel_build: false,
        }
    }
}
