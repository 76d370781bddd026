//! `contacts`: surfaces that touch or nearly touch, where an offset ray origin can pass
//! a blocker the exact origin would hit: the scene of the offset experiment.

use super::{Built, icosphere};
use crate::{Args, Generator, ParamDoc, ResolveError};
use glam::Vec3;
use raylab_scene::{Camera, Material, PointLight, Scene};

/// `builtin:contacts`.
pub const CONTACTS: Generator = Generator {
    name: "contacts",
    about: "contacts and thin objects on a triangle floor: a sphere resting on it, a box \
            standing on it, two interpenetrating icospheres, and glass slabs from 1e-1 \
            down to 1e-5 thick",
    params: &[ParamDoc {
        name: "level",
        default: "3",
        about: "subdivisions of the two icospheres (0..=7)",
    }],
    small: "level=2",
    build: contacts,
};

/// Thicknesses of the glass slabs, in scene units (the floor is 8 wide).
const SLABS: [f32; 5] = [1e-1, 1e-2, 1e-3, 1e-4, 1e-5];

fn contacts(args: &mut Args) -> Result<Scene, ResolveError> {
    let level: u32 = args.get_in("level", 0..=7)?;
    let mut b = Built::default();
    let floor = b.material(Material::matte(Vec3::new(0.6, 0.6, 0.55)));
    let red = b.material(Material::matte(Vec3::new(0.8, 0.25, 0.2)));
    let blue = b.material(Material::matte(Vec3::new(0.2, 0.3, 0.8)));
    let glass = b.material(Material::glass(1.5));
    let h = 4.0;
    b.quad(
        Vec3::new(-h, 0.0, -h),
        Vec3::new(-h, 0.0, h),
        Vec3::new(h, 0.0, h),
        Vec3::new(h, 0.0, -h),
        floor,
    );
    // The box's bottom face lies in the floor's plane: coplanar faces in contact.
    cuboid(
        &mut b,
        Vec3::new(-0.5, 0.0, -0.5),
        Vec3::new(0.5, 1.0, 0.5),
        red,
    );
    // Overlapping by a fifth of their radius.
    let ball = icosphere(level);
    for x in [1.6f32, 2.4] {
        let c = Vec3::new(x, 0.5, 0.0);
        for [p, q, r] in ball.triangles_with(|p| c + p * 0.5) {
            b.tri(p, q, r, blue);
        }
    }
    for (i, &t) in SLABS.iter().enumerate() {
        let x = -3.0 + i as f32 * 1.2;
        cuboid(
            &mut b,
            Vec3::new(x, 0.0, 2.0),
            Vec3::new(x + 0.8, 1.0, 2.0 + t),
            glass,
        );
    }
    // Tangent to the floor at (-2, 0, 0): the one contact made only by rounding.
    b.sphere(Vec3::new(-2.0, 0.6, 0.0), 0.6, red);
    b.lights = vec![PointLight {
        position: Vec3::new(-2.0, 6.0, 5.0),
        intensity: Vec3::splat(0.9),
    }];
    b.camera = Some(Camera {
        eye: Vec3::new(0.0, 3.0, 7.5),
        target: Vec3::new(0.0, 0.4, 0.5),
        up: Vec3::Y,
        vfov_deg: 50.0,
    });
    b.background = Some(Vec3::new(0.5, 0.7, 1.0));
    b.finish(args)
}

/// The closed box from `lo` to `hi`, wound outwards.
fn cuboid(b: &mut Built, lo: Vec3, hi: Vec3, m: u32) {
    let p = |x: bool, y: bool, z: bool| {
        Vec3::new(
            if x { hi.x } else { lo.x },
            if y { hi.y } else { lo.y },
            if z { hi.z } else { lo.z },
        )
    };
    let (f, t) = (false, true);
    b.quad(p(f, f, f), p(f, f, t), p(f, t, t), p(f, t, f), m);
    b.quad(p(t, f, f), p(t, t, f), p(t, t, t), p(t, f, t), m);
    b.quad(p(f, f, f), p(t, f, f), p(t, f, t), p(f, f, t), m);
    b.quad(p(f, t, f), p(f, t, t), p(t, t, t), p(t, t, f), m);
    b.quad(p(f, f, f), p(f, t, f), p(t, t, f), p(t, f, f), m);
    b.quad(p(f, f, t), p(t, f, t), p(t, t, t), p(f, t, t), m);
}

#[cfg(test)]
mod tests {
    use crate::resolve;

    #[test]
    fn the_sphere_touches_the_floor_and_the_slabs_are_as_thin_as_listed() {
        let scene = resolve("builtin:contacts").unwrap();
        let s = scene.prims.spheres()[0];
        assert_eq!(s.center.y - s.radius, 0.0);
        let tris = scene.prims.triangles();
        let glass: Vec<_> = tris
            .iter()
            .zip(&scene.prim_materials)
            .filter(|(_, m)| scene.materials[**m as usize].transmission > 0.0)
            .map(|(t, _)| t.bounds())
            .collect();
        assert_eq!(glass.len(), 12 * super::SLABS.len());
        for (slab, &thick) in glass.chunks(12).zip(&super::SLABS) {
            let depth = slab.iter().map(|b| b.max.z).fold(f32::MIN, f32::max)
                - slab.iter().map(|b| b.min.z).fold(f32::MAX, f32::min);
            assert!(
                (depth - thick).abs() <= thick * 1e-3 + 1e-6,
                "{depth} vs {thick}"
            );
        }
    }
}
