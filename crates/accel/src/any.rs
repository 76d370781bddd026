//! One built structure of any registered kind, and dispatching to it without generics
//! leaking into the runner.

use crate::accelerator::{Accelerator, BuildInfo};
use crate::bvh::Bvh;
use crate::config::AccelConfig;
use crate::grid::Grid;
use crate::kdtree::KdTree;
use crate::naive::Naive;
use crate::obvhs::{ObvhsBvh2, ObvhsCwbvh};
use crate::octree::Octree;
use crate::prims::PrimitiveSet;
use crate::stats::{Counted, Counters, NoStats, Stats};
use raylab_geom::{ClosestHit, Hit, Ray};
use std::fmt::Debug;
use std::ops::ControlFlow;
use std::time::Instant;

/// One built structure of any kind. The trait's generic methods are not object-safe, so
/// the runner and renderer hold this enum; each call is one predictable match. The
/// structures that ship with raylab have a variant each, so their calls are static;
/// a structure registered from outside the crate (a research prototype, or a test's
/// extra structure) is held as a [`DynAccel`] trait object.
#[derive(Debug)]
pub enum AnyAccel<'p> {
    Naive(Naive<'p>),
    Grid(Grid<'p>),
    Octree(Octree<'p>),
    /// One variant for all three split rules.
    KdTree(KdTree<'p>),
    Bvh(Bvh<'p>),
    ObvhsCwbvh(ObvhsCwbvh<'p>),
    ObvhsBvh2(ObvhsBvh2<'p>),
    #[cfg(feature = "embree")]
    Embree(crate::embree::Embree<'p>),
    /// A top level over instances and a bottom level per object.
    TwoLevel(Box<crate::two_level::TwoLevel>),
    /// A structure registered outside this crate.
    Dyn(Box<dyn DynAccel + 'p>),
}

/// A built structure with the config it came from and its measured build time.
#[derive(Debug)]
pub struct Built<'p> {
    /// What was asked for.
    pub config: AccelConfig,
    pub accel: AnyAccel<'p>,
    /// Its build report, with the wall time measured around the build call.
    pub info: BuildInfo,
}

impl<'p> Built<'p> {
    /// The naive structure over `prims`, which cannot fail to build: the reference that
    /// checks, ray generation and samples start from.
    pub fn naive(prims: &'p PrimitiveSet) -> Built<'p> {
        AnyAccel::build(&AccelConfig::naive(), prims).expect("naive builds over any set")
    }
}

/// Why a structure could not be built over a primitive set.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("cannot build {structure}: {reason}")]
pub struct BuildError {
    /// The structure's label (`name:params`).
    pub structure: String,
    /// What went wrong, in one line.
    pub reason: String,
}

impl<'p> AnyAccel<'p> {
    /// Builds the configured structure over `prims` through its registry entry, and
    /// times the build. Over a set with instances, a structure that is not two-level
    /// already is built as both levels of one (`kd-sah` as
    /// `two-level:top=kd-sah,bottom=kd-sah`), since a structure alone would answer each
    /// instance by testing all of its object.
    pub fn build(config: &AccelConfig, prims: &'p PrimitiveSet) -> Result<Built<'p>, BuildError> {
        let start = Instant::now();
        let accel = if prims.has_instances() && !config.is_two_level() {
            crate::two_level::TwoLevel::build(prims, config, config)
                .map(|t| AnyAccel::TwoLevel(Box::new(t)))
        } else {
            (config.entry().build)(config, prims)
        }
        .map_err(|reason| BuildError {
            structure: config.label(),
            reason,
        })?;
        let build_time = start.elapsed();
        let info = BuildInfo {
            build_time,
            ..accel.info()
        };
        Ok(Built {
            config: config.clone(),
            accel,
            info,
        })
    }
}

/// The object-safe face of an [`Accelerator`], for structures registered outside this
/// crate. Every `Accelerator` is one. Each query has a counted and an uncounted entry
/// point, both monomorphised from the structure's one generic traversal, so holding a
/// structure behind this trait costs one virtual call per query, not one per counter.
pub trait DynAccel: Send + Sync + Debug {
    fn dyn_prims(&self) -> &PrimitiveSet;
    /// [`Accelerator::closest_hit`] with `NoStats`, or with `Counters` when given.
    fn dyn_closest_hit(&self, ray: &Ray, counters: Option<&mut Counters>) -> Option<Hit>;
    /// [`Accelerator::for_each_hit`], likewise.
    fn dyn_for_each_hit(
        &self,
        ray: &Ray,
        counters: Option<&mut Counters>,
        f: &mut dyn FnMut(Hit) -> ControlFlow<()>,
    ) -> ControlFlow<()>;
    /// [`Accelerator::any_hit`], likewise.
    fn dyn_any_hit(&self, ray: &Ray, counters: Option<&mut Counters>) -> bool;
    fn dyn_info(&self) -> BuildInfo;
    fn dyn_own_kernels(&self) -> bool;
    fn dyn_counted(&self) -> Counted;
}

impl<A: Accelerator + Debug> DynAccel for A {
    fn dyn_prims(&self) -> &PrimitiveSet {
        self.prims()
    }

    fn dyn_closest_hit(&self, ray: &Ray, counters: Option<&mut Counters>) -> Option<Hit> {
        match counters {
            Some(c) => closest_of(self, ray, c),
            None => closest_of(self, ray, &mut NoStats),
        }
    }

    fn dyn_for_each_hit(
        &self,
        ray: &Ray,
        counters: Option<&mut Counters>,
        f: &mut dyn FnMut(Hit) -> ControlFlow<()>,
    ) -> ControlFlow<()> {
        match counters {
            Some(c) => each_of(self, ray, c, f),
            None => each_of(self, ray, &mut NoStats, f),
        }
    }

    fn dyn_any_hit(&self, ray: &Ray, counters: Option<&mut Counters>) -> bool {
        match counters {
            Some(c) => any_of(self, ray, c),
            None => any_of(self, ray, &mut NoStats),
        }
    }

    fn dyn_info(&self) -> BuildInfo {
        self.info()
    }

    fn dyn_own_kernels(&self) -> bool {
        self.own_kernels()
    }

    fn dyn_counted(&self) -> Counted {
        self.counted()
    }
}

/// Matches every variant: `$body` for the built-in ones (static calls), `$dyn_body` for
/// [`AnyAccel::Dyn`].
macro_rules! dispatch {
    ($self:ident, $a:ident => $body:expr, $d:ident => $dyn_body:expr) => {
        match $self {
            AnyAccel::Naive($a) => $body,
            AnyAccel::Grid($a) => $body,
            AnyAccel::Octree($a) => $body,
            AnyAccel::KdTree($a) => $body,
            AnyAccel::Bvh($a) => $body,
            AnyAccel::ObvhsCwbvh($a) => $body,
            AnyAccel::ObvhsBvh2($a) => $body,
            #[cfg(feature = "embree")]
            AnyAccel::Embree($a) => $body,
            AnyAccel::TwoLevel(boxed) => {
                let $a: &crate::two_level::TwoLevel = boxed;
                $body
            }
            AnyAccel::Dyn($d) => $dyn_body,
        }
    };
}

/// The queries of every variant, compiled in this crate once, counted and uncounted,
/// rather than in every crate that holds an `AnyAccel`: the generic methods below only
/// pick one of these, so a caller's crate does not monomorphise every structure's walk
/// (under every instruction set) for its own `Stats` and callback types again. The cost is
/// one call per query, and a virtual call per hit of `for_each_hit`, which reports few.
impl AnyAccel<'_> {
    #[inline(never)]
    fn closest_erased(&self, ray: &Ray, counters: Option<&mut Counters>) -> Option<Hit> {
        dispatch!(self, a => a.dyn_closest_hit(ray, counters), d => d.dyn_closest_hit(ray, counters))
    }

    #[inline(never)]
    fn for_each_erased(
        &self,
        ray: &Ray,
        counters: Option<&mut Counters>,
        f: &mut dyn FnMut(Hit) -> ControlFlow<()>,
    ) -> ControlFlow<()> {
        dispatch!(self, a => a.dyn_for_each_hit(ray, counters, f), d => d.dyn_for_each_hit(ray, counters, f))
    }

    #[inline(never)]
    fn any_erased(&self, ray: &Ray, counters: Option<&mut Counters>) -> bool {
        dispatch!(self, a => a.dyn_any_hit(ray, counters), d => d.dyn_any_hit(ray, counters))
    }
}

// One function per structure and `Stats`, instantiated only by the blanket `DynAccel`
// methods, which the entry points above call statically for the built-in variants: with
// every walk inlined into one of them, the k-d tree's walk was compiled worse.
#[inline(never)]
fn closest_of<A: Accelerator, S: Stats>(a: &A, ray: &Ray, stats: &mut S) -> Option<Hit> {
    a.closest_hit(ray, stats)
}

#[inline(never)]
fn each_of<A: Accelerator, S: Stats>(
    a: &A,
    ray: &Ray,
    stats: &mut S,
    f: &mut dyn FnMut(Hit) -> ControlFlow<()>,
) -> ControlFlow<()> {
    a.for_each_hit(ray, stats, f)
}

#[inline(never)]
fn any_of<A: Accelerator, S: Stats>(a: &A, ray: &Ray, stats: &mut S) -> bool {
    a.any_hit(ray, stats)
}

/// Counts reach the structure when `stats` is [`Counters`] (its [`Stats::counters`]), as
/// for a [`DynAccel`]; any other `Stats` runs the uncounted walk.
impl Accelerator for AnyAccel<'_> {
    fn prims(&self) -> &PrimitiveSet {
        dispatch!(self, a => a.prims(), d => d.dyn_prims())
    }

    #[inline]
    fn closest_hit<S: Stats>(&self, ray: &Ray, stats: &mut S) -> Option<Hit> {
        self.closest_erased(ray, stats.counters())
    }

    #[inline]
    fn for_each_hit<S: Stats, F: FnMut(Hit) -> ControlFlow<()>>(
        &self,
        ray: &Ray,
        stats: &mut S,
        mut f: F,
    ) -> ControlFlow<()> {
        self.for_each_erased(ray, stats.counters(), &mut f)
    }

    #[inline]
    fn any_hit<S: Stats>(&self, ray: &Ray, stats: &mut S) -> bool {
        self.any_erased(ray, stats.counters())
    }

    fn info(&self) -> BuildInfo {
        dispatch!(self, a => a.info(), d => d.dyn_info())
    }

    fn own_kernels(&self) -> bool {
        dispatch!(self, a => a.own_kernels(), d => d.dyn_own_kernels())
    }

    fn counted(&self) -> Counted {
        dispatch!(self, a => a.counted(), d => d.dyn_counted())
    }
}

/// Ray generation and surface lookups in raylab-scene ask only for the closest hit.
impl ClosestHit for AnyAccel<'_> {
    fn closest(&self, ray: &Ray) -> Option<Hit> {
        self.closest_hit(ray, &mut NoStats)
    }
}
