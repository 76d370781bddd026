//! Both adapters against naive on degenerate, deep and coincident inputs, and the obvhs
//! behaviours the adapters work around.

use super::frame::Frame;
use super::{ObvhsBvh2, ObvhsConfig, ObvhsCwbvh, Preset};
use crate::accelerator::Accelerator;
use crate::prims::{PreparedRay, PrimitiveSet};
use crate::stats::Counted;
use crate::stats::{Counters, NoStats};
use crate::testing::{
    assert_answers, assert_matches_naive, degenerate_scenes, geometric_planes, naive_answers,
    rays_for, soup,
};
use ::obvhs::BvhBuildParams;
use ::obvhs::aabb::Aabb as OAabb;
use ::obvhs::ray::{Ray as ORay, RayHit};
use glam::Vec3A;
use raylab_geom::{Ray, Triangle, Vec3};
use std::ops::ControlFlow;
use std::time::Duration;

fn configs() -> impl Iterator<Item = ObvhsConfig> {
    Preset::ALL.into_iter().map(|preset| ObvhsConfig { preset })
}

#[test]
fn every_preset_matches_naive_on_degenerate_inputs() {
    for (name, prims) in degenerate_scenes() {
        let rays = rays_for(&prims, 120, 1);
        let want = naive_answers(&prims, &rays);
        for config in configs() {
            let cw = ObvhsCwbvh::build(&prims, config).unwrap();
            assert_answers(&format!("cwbvh {name} {config:?}"), &cw, &rays, &want);
            let b2 = ObvhsBvh2::build(&prims, config).unwrap();
            assert_answers(&format!("bvh2 {name} {config:?}"), &b2, &rays, &want);
            assert_eq!(cw.info().prim_refs, prims.len() as u64, "{name} {config:?}");
            assert_eq!(b2.info().prim_refs, prims.len() as u64, "{name} {config:?}");
        }
    }
}

#[test]
fn coincident_boxes_are_handed_to_obvhs_once() {
    // 50k copies: a chain and a stack overflow in obvhs's CWBVH conversion if each
    // were its own box.
    let tri = Triangle::new(Vec3::ZERO, Vec3::X, Vec3::Y);
    let mut tris = vec![tri; 50_000];
    tris.push(Triangle::new(Vec3::Z, Vec3::Z + Vec3::X, Vec3::Z + Vec3::Y));
    let prims = PrimitiveSet::new(tris, vec![]).unwrap();
    let rays = rays_for(&prims, 40, 6);
    let cw = ObvhsCwbvh::build(&prims, ObvhsConfig::default()).unwrap();
    assert_eq!(cw.tree().unwrap().primitive_indices.len(), 2);
    assert_eq!(cw.info().prim_refs, prims.len() as u64);
    assert_matches_naive("cwbvh copies", &cw, &rays);
    let b2 = ObvhsBvh2::build(&prims, ObvhsConfig::default()).unwrap();
    assert_eq!(b2.info().prim_refs, prims.len() as u64);
    assert_matches_naive("bvh2 copies", &b2, &rays);
}

#[test]
fn every_preset_matches_naive_on_a_soup_and_on_a_deep_tree() {
    let soup = PrimitiveSet::new(soup(3000, 0.08, 5), vec![]).unwrap();
    // Deeper chains make obvhs's CWBVH conversion panic (see the next test).
    let deep = geometric_planes(100);
    for (name, prims) in [("soup", &soup), ("deep", &deep)] {
        let rays = rays_for(prims, 300, 2);
        let want = naive_answers(prims, &rays);
        for config in configs() {
            let cw = ObvhsCwbvh::build(prims, config).unwrap();
            let hits = assert_answers(&format!("cwbvh {name} {config:?}"), &cw, &rays, &want);
            assert!(hits > 30, "{name}: {hits}");
            let b2 = ObvhsBvh2::build(prims, config).unwrap();
            assert_answers(&format!("bvh2 {name} {config:?}"), &b2, &rays, &want);
        }
    }
}

#[test]
fn obvhs_cwbvh_conversion_panics_on_a_deep_chain() {
    // obvhs 0.4's bvh2_to_cwbvh (`get_children`) indexes past its decision table on
    // this input; the BVH2 of the same input builds and traces.
    let prims = geometric_planes(160);
    let built = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        ObvhsCwbvh::build(&prims, ObvhsConfig::default())
            .unwrap()
            .levels()
    }));
    assert!(
        built.is_err(),
        "obvhs fixed it: drop this case from the module doc"
    );
    let b2 = ObvhsBvh2::build(&prims, ObvhsConfig::default()).unwrap();
    let rays = rays_for(&prims, 100, 4);
    assert_matches_naive("bvh2 deep chain", &b2, &rays);
}

/// Two triangles: one 5e-5 in front of the ray's origin, one at 10.
fn near_and_far() -> PrimitiveSet {
    let at = |z: f32| {
        Triangle::new(
            Vec3::new(-1.0, -1.0, z),
            Vec3::new(1.0, -1.0, z),
            Vec3::new(0.0, 1.0, z),
        )
    };
    PrimitiveSet::new(vec![at(5e-5), at(10.0)], vec![]).unwrap()
}

#[test]
fn raw_cwbvh_loses_hits_nearer_than_1e_4() {
    let prims = near_and_far();
    let ray = Ray::new(Vec3::ZERO, Vec3::Z);
    let boxes: Vec<OAabb> = (0..2)
        .map(|id| {
            let b = prims.prim_bounds(id);
            OAabb::new(Vec3A::from(b.min), Vec3A::from(b.max))
        })
        .collect();
    let raw = ::obvhs::cwbvh::builder::build_cwbvh(
        &boxes,
        BvhBuildParams::medium_build(),
        &mut Duration::default(),
    );
    let pr = PreparedRay::new(&ray);
    let mut hit = RayHit::none();
    let oray = ORay::new_inf(Vec3A::from(ray.origin), Vec3A::from(ray.dir));
    raw.ray_traverse(oray, &mut hit, |_, slot| {
        let id = raw.primitive_indices[slot];
        prims
            .intersect(id, &pr, &mut crate::NoStats)
            .map_or(f32::INFINITY, |h| h.t)
    });
    // obvhs alone finds only the far triangle; the adapter finds the near one.
    assert_eq!(raw.primitive_indices[hit.primitive_id as usize], 1);
    let cw = ObvhsCwbvh::build(&prims, ObvhsConfig::default()).unwrap();
    let got = cw.closest_hit(&ray, &mut NoStats).unwrap();
    assert_eq!(got.prim, 0);
    assert_eq!(got.t, 5e-5);
}

#[test]
fn far_origins_are_moved_to_the_scene_or_answered_exhaustively() {
    let prims = near_and_far();
    let target = Vec3::new(0.1, 0.1, 10.0);
    for dist in [1e3f32, 1e6, 1e12, 1e30] {
        let o = target + Vec3::new(0.3, -0.2, -1.0).normalize() * dist;
        let ray = Ray::new(o, target - o);
        let naive = crate::naive::Naive::build(&prims).closest_hit(&ray, &mut NoStats);
        let cw = ObvhsCwbvh::build(&prims, ObvhsConfig::default()).unwrap();
        let b2 = ObvhsBvh2::build(&prims, ObvhsConfig::default()).unwrap();
        assert_eq!(cw.closest_hit(&ray, &mut NoStats), naive, "cwbvh at {dist}");
        assert_eq!(b2.closest_hit(&ray, &mut NoStats), naive, "bvh2 at {dist}");
        let h = Frame::new(prims.bounds()).hand(&ray);
        // The scene's half-extent is about 5: 1e12 and beyond are past FAR_LIMIT.
        assert_eq!(h.is_err(), dist >= 1e12, "{dist}");
    }
}

#[test]
fn stacks_are_sized_from_the_built_depth() {
    let along = Ray::new(Vec3::new(0.0, 0.25, 0.25), Vec3::X);
    let prims = geometric_planes(250);
    let b2 = ObvhsBvh2::build(&prims, ObvhsConfig::default()).unwrap();
    let depth = b2.depth();
    assert!(depth > 96, "deeper than obvhs's default stack: {depth}");
    assert_eq!(count_hits(&b2, &along), 250);
    let prims = geometric_planes(100);
    let cw = ObvhsCwbvh::build(&prims, ObvhsConfig::default()).unwrap();
    assert!(cw.levels() > 8, "{}", cw.levels());
    assert_eq!(count_hits(&cw, &along), 100);
}

fn count_hits<A: Accelerator>(a: &A, ray: &Ray) -> usize {
    let mut n = 0;
    let _ = a.for_each_hit(ray, &mut NoStats, |_| {
        n += 1;
        ControlFlow::Continue(())
    });
    n
}

#[test]
fn counts_are_reported_where_obvhs_lets_us_count() {
    let prims = PrimitiveSet::new(soup(2000, 0.08, 6), vec![]).unwrap();
    let rays = rays_for(&prims, 50, 7);
    let cw = ObvhsCwbvh::build(&prims, ObvhsConfig::default()).unwrap();
    let b2 = ObvhsBvh2::build(&prims, ObvhsConfig::default()).unwrap();
    let (mut c1, mut c2) = (Counters::default(), Counters::default());
    for r in &rays {
        cw.closest_hit(r, &mut c1);
        b2.closest_hit(r, &mut c2);
    }
    assert_eq!(cw.counted(), Counted::ALL);
    assert!(c1.nodes_visited > 0 && c1.boxes_tested >= c1.nodes_visited);
    assert!(c1.leaves_visited > 0 && c1.prims_tested >= c1.leaves_visited);
    assert!(!b2.counted().nodes && !b2.counted().boxes);
    assert_eq!(b2.counted().nodes_visited(&c2), None);
    assert!(c2.prims_tested > 0 && c2.leaves_visited > 0);
    for info in [cw.info(), b2.info()] {
        assert_eq!(info.prim_refs, 2000);
        assert!(info.sah_cost.unwrap() > 1.0 && info.bytes > 0 && info.leaves > 0);
    }
}
