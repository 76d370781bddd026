//! Every registered structure returns exactly the naive structure's answers, on every
//! conformance scene and every ray kind: closest hit (prim, t, u, v, bit for bit), any
//! hit, and the set of all hits.

use raylab_accel::Built;
use raylab_geom::TriangleKernel;
use raylab_scene::{RayKind, generate_rays};
use raylab_tests::{SEED, check_scene, conformance_scenes, rays_for};

#[test]
fn every_structure_matches_naive_on_every_scene_and_ray_kind() {
    let mut report = Vec::new();
    for name in conformance_scenes() {
        let scene = raylab_datasets::resolve(&name).unwrap_or_else(|e| panic!("{name}: {e}"));
        let (failures, compared) = check_scene(&scene);
        assert!(compared > 0, "{name}: no rays compared");
        report.extend(failures);
    }
    let shown: Vec<String> = report
        .iter()
        .take(10)
        .map(|f| {
            format!(
                "{} {} {} ray {}: {}",
                f.scene, f.accel, f.kind, f.ray, f.detail
            )
        })
        .collect();
    assert!(
        report.is_empty(),
        "{} mismatches, first ones:\n{}",
        report.len(),
        shown.join("\n")
    );
}

/// The other kernels change what is hit, not whether structures agree on it: naive with
/// the same kernel is still every structure's reference.
#[test]
fn every_structure_matches_naive_with_the_other_triangle_kernels() {
    for kernel in [TriangleKernel::MollerTrumbore, TriangleKernel::F64] {
        for name in [
            "builtin:icosphere?level=3",
            "builtin:teapot?n=2000",
            "builtin:contacts?level=1",
        ] {
            let mut scene = raylab_datasets::resolve(name).unwrap();
            scene.prims = scene.prims.with_kernel(kernel);
            let (failures, compared) = check_scene(&scene);
            assert!(compared > 0, "{name}: no rays compared");
            assert!(
                failures.is_empty(),
                "{} with {}: {} mismatches, the first {:?}",
                name,
                kernel.name(),
                failures.len(),
                failures
                    .first()
                    .map(|f| (&f.accel, &f.kind, f.ray, &f.detail))
            );
        }
    }
}

#[test]
fn every_ray_kind_yields_rays_on_every_scene() {
    for name in conformance_scenes() {
        let scene = raylab_datasets::resolve(&name).unwrap();
        let naive = Built::naive(&scene.prims);
        let count = rays_for(&scene);
        for kind in RayKind::ALL {
            let rays = generate_rays(&scene, &naive.accel, kind, count, SEED);
            assert!(
                rays.len() > count / 10,
                "{name} {kind}: only {} rays",
                rays.len()
            );
            assert!(rays.len() <= count);
            for r in &rays {
                r.validate()
                    .unwrap_or_else(|e| panic!("{name} {kind}: {e}: {r:?}"));
            }
        }
    }
}

#[test]
fn ray_sets_are_deterministic_and_seeded() {
    let scene = raylab_datasets::resolve("builtin:soup?n=500").unwrap();
    let naive = Built::naive(&scene.prims);
    for kind in RayKind::ALL {
        let a = generate_rays(&scene, &naive.accel, kind, 200, 3);
        let b = generate_rays(&scene, &naive.accel, kind, 200, 3);
        assert_eq!(a, b, "{kind}");
        if matches!(kind, RayKind::Random | RayKind::Secondary) {
            let c = generate_rays(&scene, &naive.accel, kind, 200, 4);
            assert_ne!(a, c, "{kind} depends on the seed");
        }
    }
}

/// The reflection and refraction sets are made from the same primary hits in the same
/// order, so ray i of each leaves the point where primary ray i (of those that hit)
/// landed. From the incoming direction d and the reflected one r the facing normal is
/// n ∝ r − d; the refracted ray must then go through the surface and obey Snell's law
/// with index 1.5 (every surface of `spheres` is entered from outside), or be the
/// mirror ray where total internal reflection leaves none.
#[test]
fn reflection_and_refraction_sets_obey_the_mirror_law_and_snell() {
    let scene = raylab_datasets::resolve("builtin:spheres").unwrap();
    let naive = Built::naive(&scene.prims);
    let count = 400;
    let incoming: Vec<_> = generate_rays(&scene, &naive.accel, RayKind::Primary, count, SEED)
        .into_iter()
        .filter(|r| {
            scene
                .intersect(r, raylab_geom::ClosestHit::closest(&naive.accel, r))
                .is_some_and(|h| h.normal != glam::Vec3::ZERO)
        })
        .map(|r| r.dir)
        .collect();
    let mirror = generate_rays(&scene, &naive.accel, RayKind::Reflection, count, SEED);
    let through = generate_rays(&scene, &naive.accel, RayKind::Refraction, count, SEED);
    assert!(incoming.len() > count / 2, "{} hits", incoming.len());
    assert_eq!(
        (mirror.len(), through.len()),
        (incoming.len(), incoming.len())
    );
    let mut refracted = 0;
    for ((d, r), t) in incoming.iter().zip(&mirror).zip(&through) {
        let n = (r.dir - *d).normalize();
        assert!(
            (d.dot(n) + r.dir.dot(n)).abs() < 1e-5,
            "mirror law: {d} {r:?}"
        );
        assert!((t.dir.length() - 1.0).abs() < 1e-5, "unit: {t:?}");
        if t.dir == r.dir {
            continue;
        }
        refracted += 1;
        assert!(t.dir.dot(n) < 0.0, "goes through: {t:?} n {n}");
        let (sin_i, sin_t) = (d.cross(n).length(), t.dir.cross(n).length());
        assert!((sin_t * 1.5 - sin_i).abs() < 1e-4, "Snell: {sin_i} {sin_t}");
    }
    assert!(refracted > incoming.len() / 2, "{refracted} refracted");
}
