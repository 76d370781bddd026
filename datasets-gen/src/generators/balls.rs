//! `balls`: Haines's sphereflake (SPD, 1987). A sphere carries nine spheres of a third of
//! its radius touching it (six around its equator, three at 45° from its pole, the pole
//! pointing away from the parent), recursively: `(9^(level+1) − 1)/8` spheres, on a
//! ground square of two triangles, with the SPD's three lights.
//!
//! `materials=glass-mirror` keeps every primitive and id and changes only what the
//! spheres are made of: the spheres of even recursion depth (the centre, its
//! grandchildren, ...) glass of index 1.5, those of odd depth mirrors, so that every
//! glass sphere is seen in mirrors and every mirror through glass and the ray trees grow
//! deep (the scene of the `render-termination` study).

use super::{Built, check_size};
use crate::{Args, Generator, ParamDoc, ResolveError};
use glam::Vec3;
use raylab_geom::{Aabb, ParamError};
use raylab_scene::{Material, PointLight, Scene};

/// `builtin:balls`.
pub const BALLS: Generator = Generator {
    name: "balls",
    about: "Haines's sphereflake (SPD balls): (9^(level+1)-1)/8 spheres over a 2-triangle ground",
    params: &[
        ParamDoc {
            name: "level",
            default: "4",
            about: "recursion depth (0..=7; 4 gives 7381 spheres, 7 gives 5380840)",
        },
        ParamDoc {
            name: "materials",
            default: "shiny",
            about: "shiny (the SPD's one material) or glass-mirror (glass and mirror by depth)",
        },
    ],
    small: "level=3",
    build: balls,
};

/// Appends the sphereflake of `depth` levels at `c` with radius `r`, pole along `axis`,
/// its spheres of material `m[0]`, their children of `m[1]`, alternating.
fn flake(b: &mut Built, c: Vec3, r: f32, axis: Vec3, depth: u32, m: [u32; 2]) {
    b.sphere(c, r, m[0]);
    if depth == 0 {
        return;
    }
    let (t, s) = axis.any_orthonormal_pair();
    let child = r / 3.0;
    for k in 0..9 {
        // Polar angle from the pole and azimuth, in degrees.
        let (polar, azimuth) = if k < 6 {
            (90f32, 60.0 * k as f32)
        } else {
            (45.0, 30.0 + 120.0 * (k - 6) as f32)
        };
        let (sp, cp) = polar.to_radians().sin_cos();
        let (sa, ca) = azimuth.to_radians().sin_cos();
        let dir = (axis * cp + (t * ca + s * sa) * sp).normalize();
        flake(
            b,
            c + dir * (r + child),
            child,
            dir,
            depth - 1,
            [m[1], m[0]],
        );
    }
}

fn balls(args: &mut Args) -> Result<Scene, ResolveError> {
    let level: u32 = args.get_in("level", 0..=7)?;
    let materials: String = args.get("materials")?;
    check_size(args, (9u64.pow(level + 1) - 1) / 8 + 2)?;
    let mut b = Built::default();
    let ground = b.material(Material::matte(Vec3::new(0.75, 0.7, 0.6)));
    let spheres = match materials.as_str() {
        "shiny" => {
            let shiny = b.material(Material {
                specular: 0.5,
                reflectance: 0.5,
                ..Material::matte(Vec3::new(0.9, 0.75, 0.6))
            });
            [shiny; 2]
        }
        "glass-mirror" => [
            b.material(Material::glass(1.5)),
            b.material(Material::mirror()),
        ],
        other => {
            return Err(ParamError::BadValue {
                owner: args.name.clone(),
                key: "materials".into(),
                value: other.into(),
                reason: "must be shiny or glass-mirror".into(),
            }
            .into());
        }
    };
    let y = -1.0;
    let g = 8.0;
    b.quad(
        Vec3::new(-g, y, g),
        Vec3::new(g, y, g),
        Vec3::new(g, y, -g),
        Vec3::new(-g, y, -g),
        ground,
    );
    flake(&mut b, Vec3::ZERO, 1.0, Vec3::Y, level, spheres);
    b.lights = [
        Vec3::new(4.0, 3.0, 2.0),
        Vec3::new(1.0, 4.0, -4.0),
        Vec3::new(-3.0, 6.0, 5.0),
    ]
    .map(|position| PointLight {
        position,
        intensity: Vec3::splat(0.5),
    })
    .to_vec();
    // Frame the flake, not the ground.
    b.frame = Some(Aabb::new(Vec3::splat(-2.0), Vec3::splat(2.0)));
    b.finish(args)
}
