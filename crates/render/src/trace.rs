//! The recursion: `trace(ray, depth, strength)` of Whitted 1980, with the three
//! termination criteria and the zero-coefficient skip rule.

use crate::options::{OriginOffset, RenderError, RenderOptions, validate_scene};
use crate::stats::RenderStats;
use glam::Vec3;
use raylab_accel::{Accelerator, Stats};
use raylab_geom::optics::{reflect, refract, schlick};
use raylab_geom::{Ray, offset_fixed, offset_ray_origin};
use raylab_scene::Scene;

/// A scene, a structure built over its primitives, and the render options: everything
/// that stays fixed while rays are traced, shared by all worker threads.
#[derive(Debug)]
pub struct Tracer<'a, A: Accelerator> {
    pub(crate) scene: &'a Scene,
    pub(crate) accel: &'a A,
    pub(crate) options: RenderOptions,
    /// Whether shadow rays must filter through transparent blockers: when no material
    /// is transparent (and the skip rules are on) an any-hit query answers them.
    pub(crate) filter_shadows: bool,
}

/// What one worker changes while it traces: the counts, the accelerator's work counter
/// and a scratch list for shadow rays. One per tile, so nothing is shared between threads.
#[derive(Debug, Default)]
pub struct TraceContext<S> {
    /// Rays by kind and what the rules saved.
    pub stats: RenderStats,
    /// The accelerator's work; `NoStats` for timed renders, `Counters` for heat maps.
    pub work: S,
    /// Transparent blockers met by the current shadow ray: (material, how many),
    /// sorted by material so the product of transmissions does not depend on the
    /// order the structure visits them in.
    pub(crate) crossings: Vec<(u32, u32)>,
}

impl<S: Stats + Default> TraceContext<S> {
    pub fn new() -> Self {
        Self::default()
    }
}

impl<'a, A: Accelerator> Tracer<'a, A> {
    /// Checks the options and the scene, and prepares to trace.
    pub fn new(
        scene: &'a Scene,
        accel: &'a A,
        options: RenderOptions,
    ) -> Result<Self, RenderError> {
        options.validate()?;
        validate_scene(scene)?;
        if accel.prims().len() != scene.prims.len() {
            return Err(RenderError::PrimitiveCount {
                accel: accel.prims().len(),
                scene: scene.prims.len(),
            });
        }
        Ok(Self {
            scene,
            accel,
            options,
            filter_shadows: scene.has_transparency() || !options.skips.unfiltered,
        })
    }

    /// Traces a camera ray (counted as primary) at depth 0 with full strength.
    pub fn trace_primary<S: Stats>(&self, ray: &Ray, ctx: &mut TraceContext<S>) -> Vec3 {
        ctx.stats.primary += 1;
        self.trace(ray, 0, 1.0, ctx)
    }

    /// The colour seen along `ray`: the background on a miss, else the local colour
    /// (with shadow rays) plus the reflected and refracted colours weighted by the
    /// material's coefficients. `depth` is the number of bounces that led here and
    /// `strength` the product of the weights along the path; the caller has counted
    /// `ray` itself.
    pub fn trace<S: Stats>(
        &self,
        ray: &Ray,
        depth: u32,
        strength: f32,
        ctx: &mut TraceContext<S>,
    ) -> Vec3 {
        let closest = self.accel.closest_hit(ray, &mut ctx.work);
        let Some(hit) = self.scene.intersect(ray, closest) else {
            return self.scene.background;
        };
        let m = &self.scene.materials[hit.material as usize];
        let d = ray.dir.normalize();
        // The normal is outward (as the primitive defines it): a ray against it enters
        // the material, a ray along it leaves. `n` is turned to face the ray.
        let entering = d.dot(hit.normal) < 0.0;
        let n = if entering { hit.normal } else { -hit.normal };
        let mut colour = self.shade(&hit, n, d, m, ctx);

        let (n1, n2) = if entering { (1.0, m.ior) } else { (m.ior, 1.0) };
        let refracted = refract(d, n, n1 / n2);
        let (mut kr, mut kt) = (m.reflectance, m.transmission);
        if self.options.fresnel && kt > 0.0 {
            let f = schlick(-d.dot(n), n1, n2);
            kr += kt * f;
            kt *= 1.0 - f;
        }
        if refracted.is_none() && m.transmission > 0.0 {
            // Total internal reflection: what would have been refracted is reflected.
            ctx.stats.total_internal_reflections += 1;
            kr += kt;
            kt = 0.0;
        }

        if let Some(s) = self.spawn(kr, depth, strength, &mut ctx.stats) {
            ctx.stats.reflection += 1;
            let r = Ray::new(self.offset(hit.point, n), reflect(d, n));
            colour += kr * self.trace(&r, depth + 1, s, ctx);
        }
        if let Some(t) = refracted
            && let Some(s) = self.spawn(kt, depth, strength, &mut ctx.stats)
        {
            ctx.stats.refraction += 1;
            let r = Ray::new(self.offset(hit.point, -n), t);
            colour += kt * self.trace(&r, depth + 1, s, ctx);
        }
        colour
    }

    /// The strength of a secondary ray of weight `weight` from a ray at `depth`, or
    /// `None` when a rule or criterion says not to trace it (counted by which).
    ///
    /// A zero weight is the skip rule, checked first; with the skip rules off such a ray
    /// is traced (and its colour multiplied by 0), which the ablation measures, and the
    /// strength threshold does not stop it since it applies to rays that could matter.
    fn spawn(
        &self,
        weight: f32,
        depth: u32,
        strength: f32,
        stats: &mut RenderStats,
    ) -> Option<f32> {
        if weight == 0.0 && self.options.skips.zero_coefficient {
            stats.skipped_zero_coefficient += 1;
            return None;
        }
        if depth >= self.options.max_depth {
            stats.terminated_max_depth += 1;
            return None;
        }
        let s = strength * weight;
        if weight > 0.0 && s < self.options.min_strength {
            stats.terminated_min_strength += 1;
            return None;
        }
        Some(s)
    }

    /// Moves a secondary ray's origin off the surface at `p`, to the side of `n`.
    pub(crate) fn offset(&self, p: Vec3, n: Vec3) -> Vec3 {
        match self.options.offset {
            OriginOffset::ErrorBounded => offset_ray_origin(p, n),
            OriginOffset::Fixed(eps) => offset_fixed(p, n, eps),
        }
    }
}
