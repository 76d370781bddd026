//! The ray sets every structure is measured on (primary, shadow, reflection, refraction,
//! secondary, random), made once per scene from a seed so that every structure traces the
//! same rays. All but random are the rays a Whitted renderer traces for the scene's
//! camera: they start at its primary hits.

use crate::scene::Scene;
use glam::Vec3;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use raylab_geom::optics::{reflect, refract};
use raylab_geom::{ClosestHit, Ray, offset_ray_origin};
use serde::{Deserialize, Serialize};

/// Which workload a ray set models.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
// The discriminants seed each kind's generator (see `generate_rays`): they are fixed so
// that a kind added later leaves every other kind's rays as they were.
pub enum RayKind {
    /// Camera rays through pixel centres: coherent.
    Primary = 0,
    /// From primary hits to each light, ending just before it: any-hit queries.
    Shadow = 1,
    /// From primary hits, the mirror direction: what the renderer traces from a
    /// reflective surface, whatever the surface's own material.
    Reflection = 4,
    /// From primary hits, through the surface as if it were glass of index 1.5 (or the
    /// material's own index where it transmits), the mirror direction where total
    /// internal reflection leaves no refracted ray.
    Refraction = 5,
    /// From primary hits, alternately mirror-reflected and cosine-distributed bounces.
    Secondary = 2,
    /// Origins uniform in the scene bounds, directions uniform on the sphere: incoherent.
    Random = 3,
}

impl RayKind {
    /// Every kind, in report order.
    pub const ALL: [RayKind; 6] = [
        RayKind::Primary,
        RayKind::Shadow,
        RayKind::Reflection,
        RayKind::Refraction,
        RayKind::Secondary,
        RayKind::Random,
    ];

    /// The name used on the command line and in the CSV.
    pub fn name(self) -> &'static str {
        match self {
            RayKind::Primary => "primary",
            RayKind::Shadow => "shadow",
            RayKind::Reflection => "reflection",
            RayKind::Refraction => "refraction",
            RayKind::Secondary => "secondary",
            RayKind::Random => "random",
        }
    }
}

impl std::fmt::Display for RayKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for RayKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        RayKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| {
                let valid: Vec<&str> = RayKind::ALL.iter().map(|k| k.name()).collect();
                format!("unknown ray kind '{s}' (valid: {})", valid.join(", "))
            })
    }
}

/// Makes up to `count` rays of `kind` for `scene`. The same scene, kind, count and seed
/// always give the same rays. Shadow and secondary rays start at primary hits, found with
/// `accel` (any structure gives the same hits: pass a built structure, or a closure); a scene whose camera sees little yields
/// fewer than `count` of them, and none when it has no lights (shadow).
pub fn generate_rays<A: ClosestHit + ?Sized>(
    scene: &Scene,
    accel: &A,
    kind: RayKind,
    count: usize,
    seed: u64,
) -> Vec<Ray> {
    let mut rng = Pcg64Mcg::seed_from_u64(seed ^ (kind as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    match kind {
        RayKind::Primary => primary(scene, count),
        RayKind::Random => random(scene, count, &mut rng),
        RayKind::Shadow => {
            let mut out = Vec::with_capacity(count);
            for h in primary_hits(scene, accel, count) {
                for light in &scene.lights {
                    let to_light = light.position - h.point;
                    let side = if h.normal.dot(to_light) >= 0.0 {
                        h.normal
                    } else {
                        -h.normal
                    };
                    let origin = offset_ray_origin(h.point, side);
                    // dir spans the whole way to the light, so t = 1 is the light itself,
                    // which the open interval excludes.
                    out.push(Ray::segment(origin, light.position - origin, 0.0, 1.0));
                }
            }
            out.truncate(count);
            out
        }
        RayKind::Reflection => primary_hits(scene, accel, count)
            .into_iter()
            .map(|h| {
                Ray::new(
                    offset_ray_origin(h.point, h.facing),
                    reflect(h.dir, h.facing),
                )
            })
            .collect(),
        RayKind::Refraction => primary_hits(scene, accel, count)
            .into_iter()
            .map(|h| {
                let material = &scene.materials[h.material as usize];
                let ior = if material.transmission > 0.0 {
                    material.ior
                } else {
                    GLASS_IOR
                };
                // Entering when the geometric normal faces the ray, as the renderer decides.
                let eta = if h.entering { 1.0 / ior } else { ior };
                match refract(h.dir, h.facing, eta) {
                    Some(t) => Ray::new(offset_ray_origin(h.point, -h.facing), t),
                    None => Ray::new(
                        offset_ray_origin(h.point, h.facing),
                        reflect(h.dir, h.facing),
                    ),
                }
            })
            .collect(),
        RayKind::Secondary => primary_hits(scene, accel, count)
            .into_iter()
            .enumerate()
            .map(|(i, h)| {
                let dir = if i % 2 == 0 {
                    reflect(h.dir, h.facing)
                } else {
                    cosine_hemisphere(h.facing, &mut rng)
                };
                Ray::new(offset_ray_origin(h.point, h.facing), dir)
            })
            .collect(),
    }
}

/// Image size with about `count` pixels at the camera's 4:3 aspect.
fn resolution(count: usize) -> (u32, u32) {
    let w = ((count as f64 * 4.0 / 3.0).sqrt().round() as u32).max(1);
    let h = (count as u32).div_ceil(w).max(1);
    (w, h)
}

fn primary(scene: &Scene, count: usize) -> Vec<Ray> {
    let (w, h) = resolution(count);
    (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .take(count)
        .map(|(x, y)| scene.camera.primary_ray(x, y, w, h))
        .collect()
}

/// The index of refraction of the refraction set's surfaces that do not transmit:
/// common glass, as in Whitted's (1980) scenes.
const GLASS_IOR: f32 = 1.5;

/// Where a primary ray meets a surface, as the secondary ray sets need it.
struct PrimaryHit {
    point: Vec3,
    /// Unit geometric normal, as the primitive defines it.
    normal: Vec3,
    /// The normal turned against the incoming ray.
    facing: Vec3,
    /// Whether the ray arrives from the side the normal points to (enters the solid).
    entering: bool,
    /// Unit incoming direction.
    dir: Vec3,
    material: u32,
}

/// Each primary ray's hit, for the primary rays that hit something.
fn primary_hits<A: ClosestHit + ?Sized>(scene: &Scene, accel: &A, count: usize) -> Vec<PrimaryHit> {
    primary(scene, count)
        .iter()
        .filter_map(|r| {
            let h = scene.intersect(r, accel.closest(r))?;
            // Camera rays have unit directions already.
            let dir = r.dir;
            let entering = h.normal.dot(dir) < 0.0;
            (h.normal != Vec3::ZERO).then_some(PrimaryHit {
                point: h.point,
                normal: h.normal,
                facing: if entering { h.normal } else { -h.normal },
                entering,
                dir,
                material: h.material,
            })
        })
        .collect()
}

fn random(scene: &Scene, count: usize, rng: &mut Pcg64Mcg) -> Vec<Ray> {
    let b = scene.prims.bounds();
    let (lo, ext) = if b.is_empty() {
        (Vec3::splat(-1.0), Vec3::splat(2.0))
    } else {
        (b.min, b.extent())
    };
    (0..count)
        .map(|_| {
            let o = lo + ext * Vec3::new(rng.random(), rng.random(), rng.random());
            Ray::new(o, uniform_sphere(rng))
        })
        .collect()
}

fn uniform_sphere(rng: &mut Pcg64Mcg) -> Vec3 {
    let z: f32 = rng.random_range(-1.0..=1.0);
    let phi = rng.random_range(0.0..std::f32::consts::TAU);
    let r = (1.0 - z * z).max(0.0).sqrt();
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

fn cosine_hemisphere(n: Vec3, rng: &mut Pcg64Mcg) -> Vec3 {
    let (u1, u2): (f32, f32) = (rng.random(), rng.random());
    let r = u1.sqrt();
    let phi = std::f32::consts::TAU * u2;
    let (t, b) = n.any_orthonormal_pair();
    // A tiny normal component keeps the bounce strictly off the tangent plane.
    (t * (r * phi.cos()) + b * (r * phi.sin()) + n * (1.0 - u1).max(1e-6).sqrt()).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolution_covers_the_count() {
        for n in [1usize, 7, 100, 1000, 12345] {
            let (w, h) = resolution(n);
            assert!(
                (w * h) as usize >= n && ((w * h) as usize) < n + w as usize,
                "{n}: {w}x{h}"
            );
        }
    }

    #[test]
    fn kinds_parse_and_print() {
        for k in RayKind::ALL {
            assert_eq!(k.name().parse::<RayKind>(), Ok(k));
        }
        assert!("diffuse".parse::<RayKind>().unwrap_err().contains("valid"));
    }

    #[test]
    fn sphere_and_hemisphere_samples_are_unit_and_on_the_right_side() {
        let mut rng = Pcg64Mcg::seed_from_u64(7);
        let n = Vec3::new(0.0, 0.6, 0.8);
        for _ in 0..1000 {
            assert!((uniform_sphere(&mut rng).length() - 1.0).abs() < 1e-5);
            let d = cosine_hemisphere(n, &mut rng);
            assert!((d.length() - 1.0).abs() < 1e-5 && d.dot(n) > 0.0);
        }
    }
}
