//! Acceleration structures behind one trait.
//!
//! Every structure is built over one [`PrimitiveSet`], stores only primitive ids, and
//! answers the same three queries with the same kernels, so that a difference in time or
//! in the [`Counters`] measures the structure and nothing else. The [`Registry`] holds
//! one entry per structure (its name, parameters and build function); [`AccelConfig`]
//! is an entry with its parameter values; [`AnyAccel::build`] builds it.

pub mod accelerator;
pub mod any;
pub mod bvh;
pub mod config;
#[cfg(feature = "embree")]
pub mod embree;
pub mod grid;
pub mod kdtree;
pub mod naive;
pub mod obvhs;
pub mod octree;
pub mod registry;
pub mod sah;
pub mod simd;
mod spatial;
#[cfg(test)]
mod stats_tests;
#[cfg(test)]
mod testing;
pub mod two_level;
pub mod verify;

pub use accelerator::{Accelerator, BuildInfo};
pub use any::{AnyAccel, BuildError, Built, DynAccel};
pub use config::{AccelConfig, ConfigError, ParamValue};
pub use kdtree::{KdLimits, KdSplit, KdTree, SahCosts};
// The primitive set and the parameter parser live in raylab-geom (scene data, not
// algorithms); re-exported so that a structure's code and its users name them in one place.
pub use raylab_geom::{ParamError, Params, PreparedRay, PrimRef, PrimitiveError, PrimitiveSet};
pub use raylab_geom::{clip, params, prims, stats};
pub use registry::{Entry, ParamKind, ParamSpec, Registry};
pub use sah::{SahConstants, SahNode, tree_cost};
pub use simd::{Isa, Job, Simd};
pub use stats::{Counted, Counters, NoStats, Stats};
pub use verify::{Answers, Disagreement};
