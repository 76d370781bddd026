//! Local illumination: ambient, Lambert diffuse, Blinn–Phong specular and incandescence,
//! with one shadow ray per point light.

use crate::trace::{TraceContext, Tracer};
use glam::Vec3;
use raylab_accel::{Accelerator, Stats};
use raylab_scene::{Material, SurfaceHit};

impl<A: Accelerator> Tracer<'_, A> {
    /// The local colour at `hit` seen along the unit direction `d`, with `n` the unit
    /// normal turned towards the viewer: `ka·C + E + Σ I·V·(kd·C·max(0, n·l) + ks·(n·h)^s)`
    /// over the lights, where `V` is the light's transmittance ([`Tracer::transmittance`])
    /// and `h` the half vector (Blinn 1977, "Models of Light Reflection for Computer
    /// Synthesized Pictures"). Lights have no falloff, as in Whitted 1980.
    pub(crate) fn shade<S: Stats>(
        &self,
        hit: &SurfaceHit,
        n: Vec3,
        d: Vec3,
        m: &Material,
        ctx: &mut TraceContext<S>,
    ) -> Vec3 {
        let mut colour = m.color * m.ambient + m.incandescence;
        let skip = self.options.skips.light_behind;
        if self.scene.lights.is_empty() {
            if skip {
                ctx.stats.skipped_no_lights += 1;
            }
            return colour;
        }
        for light in &self.scene.lights {
            let l = (light.position - hit.point).normalize_or_zero();
            let n_dot_l = n.dot(l);
            // Both terms below are exactly 0 when n·l ≤ 0, so skipping the shadow ray
            // changes no bit of the image.
            if n_dot_l <= 0.0 && skip {
                ctx.stats.skipped_light_behind += 1;
                continue;
            }
            let side = if n_dot_l > 0.0 { n } else { -n };
            let v = self.transmittance(self.offset(hit.point, side), light.position, ctx);
            let diffuse = m.diffuse * n_dot_l.max(0.0);
            let specular = if n_dot_l > 0.0 {
                let h = (l - d).normalize_or_zero();
                m.specular * n.dot(h).max(0.0).powf(m.shininess)
            } else {
                0.0
            };
            colour += light.intensity * (v * (m.color * diffuse + Vec3::splat(specular)));
        }
        colour
    }
}
