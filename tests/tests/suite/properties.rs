//! Property tests on random small scenes and rays: every registered structure matches
//! naive, naive is self-consistent and agrees with f64, and the watertight kernel never
//! lets a ray out of a closed mesh.

use glam::Vec3;
use proptest::prelude::*;
use raylab_accel::{AccelConfig, Accelerator, Answers, AnyAccel, Built, NoStats, PrimitiveSet};
use raylab_geom::{Ray, Sphere, Triangle};
use raylab_tests::{RefOutcome, check_reference};

fn coord() -> impl Strategy<Value = f32> {
    // Mostly continuous values, sometimes exact small integers so that vertices, box
    // faces and ray origins coincide and directions have exact zero components.
    prop_oneof![4 => -2.0f32..2.0, 1 => (-2i32..=2).prop_map(|i| i as f32)]
}

fn vec3() -> impl Strategy<Value = Vec3> {
    (coord(), coord(), coord()).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

fn direction() -> impl Strategy<Value = Vec3> {
    prop_oneof![
        3 => vec3(),
        1 => (0usize..3, prop::bool::ANY).prop_map(|(axis, neg)| {
            let mut d = Vec3::ZERO;
            d[axis] = if neg { -1.0 } else { 1.0 };
            d
        }),
    ]
    .prop_filter("non-zero direction", |d| *d != Vec3::ZERO)
}

fn ray() -> impl Strategy<Value = Ray> {
    (
        vec3(),
        direction(),
        prop_oneof![3 => Just((0.0f32, f32::INFINITY)), 1 => (0.0f32..1.0, 1.0f32..4.0)],
    )
        .prop_map(|(o, d, (tmin, tmax))| Ray::segment(o, d, tmin, tmax))
}

fn scene() -> impl Strategy<Value = PrimitiveSet> {
    let tri = (vec3(), vec3(), vec3()).prop_map(|(a, b, c)| Triangle::new(a, b, c));
    let sphere = (vec3(), 0.01f32..1.0).prop_map(|(c, r)| Sphere::new(c, r));
    (
        prop::collection::vec(tri, 0..40),
        prop::collection::vec(sphere, 0..6),
    )
        .prop_map(|(t, s)| PrimitiveSet::new(t, s).expect("finite input"))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, rng_seed: proptest::test_runner::RngSeed::Fixed(2026), ..ProptestConfig::default() })]

    #[test]
    fn every_structure_matches_naive(prims in scene(), rays in prop::collection::vec(ray(), 1..40)) {
        let naive = Built::naive(&prims);
        let built: Vec<_> = AccelConfig::all_forms().iter().map(|c| AnyAccel::build(c, &prims).expect("builds")).collect();
        for r in &rays {
            let expected = Answers::of(&naive.accel, r);
            prop_assert!(expected.is_consistent(), "naive inconsistent on {r:?}: {expected:?}");
            for b in &built {
                let got = Answers::of(&b.accel, r);
                prop_assert_eq!(&expected, &got, "{} on {:?}", b.config.label(), r);
            }
        }
    }

    #[test]
    fn naive_agrees_with_f64_unless_ambiguous(prims in scene(), rays in prop::collection::vec(ray(), 1..40)) {
        let naive = Built::naive(&prims);
        for r in &rays {
            let got = naive.accel.closest_hit(r, &mut NoStats);
            let outcome = check_reference(&prims, r, got);
            prop_assert!(!matches!(outcome, RefOutcome::Disagree(_)), "{r:?}: {outcome:?}");
        }
    }

    #[test]
    fn no_ray_escapes_a_closed_box_mesh(
        inside in (0.001f32..0.999, 0.001f32..0.999, 0.001f32..0.999),
        dir in direction(),
        aim in 0u32..27,
        (scale, offset) in prop_oneof![
            Just((1.0f32, Vec3::ZERO)),
            Just((1e-3, Vec3::ZERO)),
            Just((1e3, Vec3::ZERO)),
            Just((1.0, Vec3::splat(1e4))),
            Just((1e2, Vec3::new(-3e5, 1e5, 7e4))),
        ],
    ) {
        let prims = PrimitiveSet::new(cube(scale, offset), vec![]).unwrap();
        let naive = Built::naive(&prims);
        let o = offset + Vec3::new(inside.0, inside.1, inside.2) * scale;
        // Far from the origin, rounding may put the point on a face: then it is not inside.
        prop_assume!(o.cmpgt(offset).all() && o.cmplt(offset + Vec3::splat(scale)).all());
        // Aim exactly at a vertex, edge midpoint or face centre (the lattice {0, ½, 1}³),
        // where cracks between triangles would show; 13 is the centre, so use `dir`.
        let lattice = Vec3::new((aim % 3) as f32, ((aim / 3) % 3) as f32, (aim / 9) as f32) * 0.5;
        let dir = if aim == 13 { dir } else { offset + lattice * scale - o };
        prop_assume!(dir != Vec3::ZERO);
        let r = Ray::new(o, dir);
        prop_assert!(naive.accel.closest_hit(&r, &mut NoStats).is_some(), "leak from {o} along {dir}");
    }
}

/// The unit cube scaled and moved, as 12 triangles sharing edges and vertices.
fn cube(scale: f32, offset: Vec3) -> Vec<Triangle> {
    let p = |i: u32| {
        offset + Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32) * scale
    };
    let quads = [
        [0, 1, 3, 2],
        [4, 6, 7, 5],
        [0, 4, 5, 1],
        [2, 3, 7, 6],
        [0, 2, 6, 4],
        [1, 5, 7, 3],
    ];
    quads
        .iter()
        .flat_map(|q| {
            [
                Triangle::new(p(q[0]), p(q[1]), p(q[2])),
                Triangle::new(p(q[0]), p(q[2]), p(q[3])),
            ]
        })
        .collect()
}
