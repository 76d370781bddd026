//! The Embree adapter against naive. An integration test, not a unit test, so that CI's
//! Embree step links these against the library it builds anyway instead of compiling
//! the whole crate a second time as a test harness with the feature.

use raylab_accel::embree::{Embree, EmbreeConfig, EmbreeQuality};
use raylab_accel::naive::Naive;
use raylab_accel::verify::Answers;
use raylab_accel::{Accelerator, NoStats, PrimitiveSet};
use raylab_geom::Ray;
use raylab_scene::{RayKind, generate_rays};

#[test]
fn embree_agrees_with_naive_on_a_soup_by_primitive_and_closely_in_t() {
    let scene = raylab_datasets::resolve("builtin:soup?n=3000&seed=5&size=1.15").unwrap();
    let prims = &scene.prims;
    let naive = Naive::build(prims);
    // Camera rays need no structure; the closure stands in for the one they never ask.
    // (From the camera, far from every triangle, so a relative error in t means one.)
    let rays = generate_rays(&scene, &|_: &Ray| None, RayKind::Primary, 6000, 2);
    let configs = EmbreeQuality::ALL.map(|quality| (quality, false));
    for (quality, robust) in configs.into_iter().chain([(EmbreeQuality::Medium, true)]) {
        let config = EmbreeConfig {
            quality,
            threads: 1,
            robust,
        };
        let embree = Embree::build(prims, config).unwrap();
        let (mut hits, mut differ, mut worst) = (0, 0, 0.0f32);
        for r in &rays {
            let want = Answers::of(&naive, r);
            let got = Answers::of(&embree, r);
            assert!(got.is_consistent() || got.all.len() > 1, "{r:?}: {got:?}");
            if got.compare_ids(&want).any_difference() {
                differ += 1;
            }
            if let (Some(a), Some(b)) = (want.closest, got.closest) {
                hits += 1;
                if a.prim == b.prim {
                    worst = worst.max((a.t - b.t).abs() / a.t);
                }
            }
        }
        assert!(hits > 500, "{quality:?}: {hits} hits");
        // Grazing rays may land on a neighbour; a handful in 6000, not more.
        assert!(
            differ <= 4,
            "{quality:?}: {differ} of {} differ",
            rays.len()
        );
        assert!(worst < 1e-5, "{quality:?}: relative t error {worst}");
    }
}

#[test]
fn the_interval_is_open_at_both_ends() {
    let tri = raylab_geom::Triangle::new(
        raylab_geom::Vec3::new(0.0, 0.0, 0.0),
        raylab_geom::Vec3::new(1.0, 0.0, 0.0),
        raylab_geom::Vec3::new(0.0, 1.0, 0.0),
    );
    let prims = PrimitiveSet::new(vec![tri], vec![]).unwrap();
    let c = (tri.v[0] + tri.v[1] + tri.v[2]) / 3.0;
    let n = raylab_geom::Vec3::Z;
    let embree = Embree::build(&prims, EmbreeConfig::default()).unwrap();
    let through = Ray::new(c + n, -n);
    let h = embree.closest_hit(&through, &mut NoStats).unwrap();
    assert_eq!(h.prim, 0);
    let short = Ray {
        tmax: h.t,
        ..through
    };
    assert_eq!(embree.closest_hit(&short, &mut NoStats), None);
    assert!(!embree.any_hit(&short, &mut NoStats));
    let late = Ray {
        tmin: h.t,
        ..through
    };
    assert_eq!(embree.closest_hit(&late, &mut NoStats), None);
    assert!(embree.any_hit(&through, &mut NoStats));
}
