//! Leak tests on the closed built-ins: a line through a closed surface crosses it an
//! even number of times, and a ray from inside a convex closed mesh always hits it, for
//! every registered structure. A crack between triangles, or a structure losing a
//! primitive, shows up as an odd count or a miss.

use glam::Vec3;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use raylab_accel::{AccelConfig, Accelerator, AnyAccel, Built, NoStats};
use raylab_geom::Ray;
use std::ops::ControlFlow;

fn unit(rng: &mut Pcg64Mcg) -> Vec3 {
    loop {
        let v = Vec3::new(rng.random(), rng.random(), rng.random()) * 2.0 - Vec3::ONE;
        if v.length_squared() > 1e-4 && v.length_squared() <= 1.0 {
            return v.normalize();
        }
    }
}

#[test]
fn lines_cross_closed_scenes_an_even_number_of_times() {
    let mut rng = Pcg64Mcg::seed_from_u64(11);
    let closed: Vec<_> = raylab_datasets::small_builtin_names()
        .into_iter()
        .map(|n| raylab_datasets::resolve(&n).unwrap())
        .filter(|s| s.closed && !s.prims.triangles().is_empty())
        .collect();
    assert!(closed.len() >= 3, "icosphere, torus, cube at least");
    for scene in &closed {
        let b = scene.prims.bounds();
        let (c, r) = (b.center(), b.extent().length());
        for config in &AccelConfig::all() {
            let accel = AnyAccel::build(config, &scene.prims).expect("builds");
            for _ in 0..300 {
                // From outside the bounds towards a random point inside them.
                let o = c + unit(&mut rng) * r;
                let target =
                    b.min + b.extent() * Vec3::new(rng.random(), rng.random(), rng.random());
                let ray = Ray::new(o, target - o);
                let mut crossings = 0;
                let flow = accel.accel.for_each_hit(&ray, &mut NoStats, |_| {
                    crossings += 1;
                    ControlFlow::Continue(())
                });
                assert!(flow.is_continue(), "every hit was visited");
                assert_eq!(
                    crossings % 2,
                    0,
                    "{} {}: {ray:?}",
                    scene.name,
                    config.label()
                );
            }
        }
    }
}

#[test]
fn rays_from_inside_convex_closed_meshes_never_escape() {
    let mut rng = Pcg64Mcg::seed_from_u64(12);
    for name in ["builtin:icosphere?level=3", "builtin:cube?s=4"] {
        let scene = raylab_datasets::resolve(name).unwrap();
        assert!(scene.closed);
        let accel = Built::naive(&scene.prims);
        for _ in 0..5000 {
            let o = unit(&mut rng) * 0.5 * rng.random::<f32>();
            let ray = Ray::new(o, unit(&mut rng));
            assert!(
                accel.accel.closest_hit(&ray, &mut NoStats).is_some(),
                "{name}: {ray:?} escaped"
            );
        }
    }
}
