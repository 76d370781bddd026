//! Embree 3 as a second external baseline (`embree`, cargo feature `embree`): Intel's
//! production BVH and its own triangle and sphere kernels, through `raylab-embree`.
//!
//! Unlike the obvhs adapters, this one cannot put our kernel in the loop (that would take
//! user geometry, which measures a callback, not Embree), so its answers are Embree's:
//! `t`, `u`, `v` round differently from ours, and at exactly equal `t` Embree keeps
//! whichever primitive it meets first instead of applying the tie rule. Its agreement
//! with naive is therefore compared by primitive ids ([`crate::verify::differs`]) and
//! reported, not required, and it is not among [`AccelConfig::all`].
//!
//! - The open interval `(tmin, tmax)` is handed over as `[next_up(tmin), next_down(tmax)]`,
//!   since Embree accepts hits at both ends.
//! - `for_each_hit` repeats `rtcIntersect1` from just beyond each hit found: a second
//!   primitive at exactly the same `t` (coincident triangles) is not reported. Shadow
//!   rays that stop at the first opaque blocker use `rtcOccluded1` instead.
//! - Embree exposes no traversal counts, so every counter is unavailable (empty in the
//!   CSV, not 0), and its memory is not visible to us: `bytes` counts only the adapter.
//! - Build threads: `threads=1` (the default) makes the build single-threaded, for
//!   per-core comparisons; tracing is always on the caller's threads.
//! - A failure inside Embree (it could not make a device, say) is a build error with
//!   Embree's message ([`AnyAccel::build`](crate::AnyAccel::build) returns it); no input
//!   the loaders accept is known to trigger one.
//!
//! [`AccelConfig::all`]: crate::AccelConfig::all

use crate::accelerator::{Accelerator, BuildInfo};
use crate::prims::PrimitiveSet;
use crate::stats::{Counted, Stats};
use raylab_embree::{EmbreeScene, Quality};
use raylab_geom::{Hit, Ray};
use std::ops::ControlFlow;

/// Embree's build quality, as `embree:quality=low|medium|high` names it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EmbreeQuality {
    /// `RTC_BUILD_QUALITY_LOW`: Morton-code build.
    Low,
    /// `RTC_BUILD_QUALITY_MEDIUM`: binned SAH, Embree's default.
    Medium,
    /// `RTC_BUILD_QUALITY_HIGH`: binned SAH with spatial splits.
    High,
}

impl EmbreeQuality {
    /// Every quality, in the order the CLI lists them.
    pub const ALL: [Self; 3] = [Self::Low, Self::Medium, Self::High];

    /// The names of [`EmbreeQuality::ALL`], in order.
    pub const NAMES: [&'static str; 3] = [Self::Low.name(), Self::Medium.name(), Self::High.name()];

    /// The name used in `embree:quality=...`.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Low => "low",
            Self::Medium => "medium",
            Self::High => "high",
        }
    }
}

/// Build parameters of [`Embree`]: `embree:quality=medium,threads=1,robust=off`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EmbreeConfig {
    pub quality: EmbreeQuality,
    /// Build threads; 0 lets Embree use every core.
    pub threads: u32,
    /// `RTC_SCENE_FLAG_ROBUST`: the mode closest to our watertight kernel.
    pub robust: bool,
}

impl Default for EmbreeConfig {
    fn default() -> Self {
        Self {
            quality: EmbreeQuality::Medium,
            threads: 1,
            robust: false,
        }
    }
}

/// An Embree scene over a [`PrimitiveSet`].
#[derive(Debug)]
pub struct Embree<'p> {
    prims: &'p PrimitiveSet,
    scene: EmbreeScene,
}

impl<'p> Embree<'p> {
    /// Builds over `prims` with `config`, or returns Embree's error.
    pub fn build(prims: &'p PrimitiveSet, config: EmbreeConfig) -> Result<Self, String> {
        if prims.has_instances() {
            return Err("Embree holds triangles and spheres here, not instances: it can be a bottom level over objects without instances".into());
        }
        if !prims.shapes().is_empty() {
            return Err(
                "Embree holds triangles and spheres here, not cones, disks or blobs".into(),
            );
        }
        let tris: Vec<[[f32; 3]; 3]> = prims
            .triangles()
            .iter()
            .map(|t| t.v.map(|v| v.to_array()))
            .collect();
        let spheres: Vec<([f32; 3], f32)> = prims
            .spheres()
            .iter()
            .map(|s| (s.center.to_array(), s.radius))
            .collect();
        let quality = match config.quality {
            EmbreeQuality::Low => Quality::Low,
            EmbreeQuality::Medium => Quality::Medium,
            EmbreeQuality::High => Quality::High,
        };
        let scene = EmbreeScene::new(&tris, &spheres, config.threads, quality, config.robust)
            .map_err(|e| e.to_string())?;
        Ok(Self { prims, scene })
    }

    /// Embree's nearest hit in the open interval `(tmin, tmax)`.
    fn nearest(&self, ray: &Ray, tmin: f32) -> Option<Hit> {
        let h = self.scene.intersect(
            ray.origin.to_array(),
            ray.dir.to_array(),
            tmin.next_up(),
            ray.tmax.next_down(),
        )?;
        Some(Hit {
            t: h.t,
            prim: h.prim,
            u: h.u,
            v: h.v,
        })
    }
}

impl Accelerator for Embree<'_> {
    fn prims(&self) -> &PrimitiveSet {
        self.prims
    }

    fn closest_hit<S: Stats>(&self, ray: &Ray, _stats: &mut S) -> Option<Hit> {
        self.nearest(ray, ray.tmin)
    }

    fn for_each_hit<S: Stats, F: FnMut(Hit) -> ControlFlow<()>>(
        &self,
        ray: &Ray,
        _stats: &mut S,
        mut f: F,
    ) -> ControlFlow<()> {
        let mut from = ray.tmin;
        while let Some(h) = self.nearest(ray, from) {
            // Embree's kernels may return a hit at or before the `tnear` they were given
            // (seen on an AVX2 machine): such a hit was reported already, and taking its
            // `t` as the next start would ask for it again forever.
            if h.t > from {
                f(h)?;
                from = h.t;
            } else {
                from = from.next_up();
            }
        }
        ControlFlow::Continue(())
    }

    fn any_hit<S: Stats>(&self, ray: &Ray, _stats: &mut S) -> bool {
        self.scene.occluded(
            ray.origin.to_array(),
            ray.dir.to_array(),
            ray.tmin.next_up(),
            ray.tmax.next_down(),
        )
    }

    fn info(&self) -> BuildInfo {
        BuildInfo {
            prim_refs: self.prims.len() as u64,
            bytes: std::mem::size_of::<Self>() as u64,
            ..BuildInfo::default()
        }
    }

    fn own_kernels(&self) -> bool {
        false
    }

    fn counted(&self) -> Counted {
        Counted {
            nodes: false,
            boxes: false,
            prims: false,
            leaves: false,
        }
    }
}
