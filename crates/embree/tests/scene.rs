//! The safe wrapper against scenes whose answers are known. An integration test, so that
//! CI's Embree step can run it in the same build as the adapter's and the command line's
//! Embree tests without compiling `raylab-accel` as a unit-test harness with the feature.

use raylab_embree::{EmbreeScene, Quality};

fn quad() -> Vec<[[f32; 3]; 3]> {
    vec![
        [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0]],
        [[-1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]],
    ]
}

#[test]
fn finds_the_triangle_and_the_sphere_with_the_callers_ids() {
    let spheres = [([0.0, 0.0, 5.0], 1.0)];
    let scene = EmbreeScene::new(&quad(), &spheres, 1, Quality::Medium, false).unwrap();
    let down = [0.0, 0.0, -1.0];
    let h = scene
        .intersect([0.5, -0.5, 2.0], down, 0.0, f32::INFINITY)
        .unwrap();
    assert_eq!(h.prim, 0);
    assert!((h.t - 2.0).abs() < 1e-6, "{h:?}");
    let h = scene
        .intersect([-0.5, 0.5, 2.0], down, 0.0, f32::INFINITY)
        .unwrap();
    assert_eq!(h.prim, 1);
    let h = scene
        .intersect([0.0, 0.0, 10.0], down, 0.0, f32::INFINITY)
        .unwrap();
    assert_eq!(h.prim, 2, "the sphere follows the triangles");
    assert!((h.t - 4.0).abs() < 1e-5, "{h:?}");
    assert!(scene.occluded([0.5, -0.5, 2.0], down, 0.0, 3.0));
    assert!(!scene.occluded([0.5, -0.5, 2.0], down, 0.0, 1.5));
    assert!(
        scene
            .intersect([3.0, 3.0, 2.0], down, 0.0, f32::INFINITY)
            .is_none()
    );
}

#[test]
fn an_empty_scene_misses_everything() {
    for (quality, robust) in [
        (Quality::Low, false),
        (Quality::Medium, false),
        (Quality::High, false),
        (Quality::Medium, true),
    ] {
        let scene = EmbreeScene::new(&[], &[], 1, quality, robust).unwrap();
        assert!(
            scene
                .intersect([0.0; 3], [0.0, 0.0, 1.0], 0.0, 1e9)
                .is_none()
        );
        assert!(!scene.occluded([0.0; 3], [0.0, 0.0, 1.0], 0.0, 1e9));
    }
}
