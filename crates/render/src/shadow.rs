//! Shadow rays: how much of a point light reaches a point, through transparent
//! blockers, stopping at the first opaque one.

use crate::trace::{TraceContext, Tracer};
use glam::Vec3;
use raylab_accel::{Accelerator, Stats};
use raylab_geom::Ray;
use std::ops::ControlFlow;

/// Below this transmittance a point counts as in shadow: about half of one 8-bit
/// quantisation step (1/255/2), so the light it would let through cannot show.
pub const SHADOW_CUTOFF: f32 = 0.002;

impl<A: Accelerator> Tracer<'_, A> {
    /// The fraction of the light at `light` that reaches `origin` (already offset off its
    /// surface): 1 unblocked, 0 behind an opaque blocker or when the product of the
    /// transparent blockers' transmissions is below [`SHADOW_CUTOFF`], that product
    /// otherwise. One shadow ray over `(0, 1)` in units of `light − origin`: the offset
    /// origin stands in for the classic ε, and `t = 1` is the light itself.
    ///
    /// The accelerator is asked through `for_each_hit`, which visits hits in any order;
    /// the scene's planes, which no structure holds, are tested first. The product is
    /// taken in material order over how often each material was crossed, never in visit
    /// order, so every structure gives the same bits. Because every factor is at most 1
    /// and rounding is monotone, the product over the blockers seen so far never falls
    /// below the final one: stopping as soon as it is below the cut-off gives the same
    /// answer as visiting every hit.
    pub(crate) fn transmittance<S: Stats>(
        &self,
        origin: Vec3,
        light: Vec3,
        ctx: &mut TraceContext<S>,
    ) -> f32 {
        let ray = Ray::segment(origin, light - origin, 0.0, 1.0);
        let TraceContext {
            stats,
            work,
            crossings,
        } = ctx;
        stats.shadow += 1;
        let planes = &self.scene.planes;
        if !self.filter_shadows {
            // Nothing is transparent: any blocker is opaque, the first one found decides.
            stats.shadow_unfiltered += 1;
            let blocked = planes.iter().any(|p| p.plane.intersect(&ray).is_some())
                || self.accel.any_hit(&ray, work);
            return if blocked { 0.0 } else { 1.0 };
        }

        let skip = self.options.skips.early_exit;
        let materials = &self.scene.materials;
        crossings.clear();
        let mut opaque = false;
        let mut visit = |material: u32| -> ControlFlow<()> {
            let t = materials[material as usize].transmission;
            if t == 0.0 {
                opaque = true;
                return if skip {
                    ControlFlow::Break(())
                } else {
                    ControlFlow::Continue(())
                };
            }
            match crossings.binary_search_by_key(&material, |&(m, _)| m) {
                Ok(i) => crossings[i].1 += 1,
                Err(i) => crossings.insert(i, (material, 1)),
            }
            if skip && product(crossings, materials) < SHADOW_CUTOFF {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        };
        let mut flow = ControlFlow::Continue(());
        for p in planes {
            if p.plane.intersect(&ray).is_some() {
                flow = visit(p.material);
                if flow.is_break() {
                    break;
                }
            }
        }
        if flow.is_continue() {
            let scene = self.scene;
            flow = self
                .accel
                .for_each_hit(&ray, work, |h| visit(scene.material_of(h.prim)));
        }
        if opaque {
            if flow.is_break() {
                stats.shadow_opaque_stops += 1;
            }
            return 0.0;
        }
        let v = product(crossings, &self.scene.materials);
        if v < SHADOW_CUTOFF {
            stats.shadow_below_cutoff += 1;
            return 0.0;
        }
        v
    }
}

/// `Π tᵐ` over the crossed materials in material order, by repeated multiplication so
/// that adding a factor can only lower the result (see [`Tracer::transmittance`]).
fn product(crossings: &[(u32, u32)], materials: &[raylab_scene::Material]) -> f32 {
    let mut v = 1.0f32;
    for &(m, count) in crossings {
        let t = materials[m as usize].transmission;
        for _ in 0..count {
            v *= t;
        }
    }
    v
}
