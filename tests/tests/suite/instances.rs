//! Instanced scenes: every registered structure at either level of a two-level
//! structure answers exactly as naive at both levels does, three levels deep too; and
//! an instanced scene agrees with its flattened copy within the error bound that the
//! transform's rounding allows.

use glam::Vec3;
use raylab_accel::{AccelConfig, Accelerator, Built, NoStats};
use raylab_geom::{Instance, PrimRef, PrimitiveSet, Ray, Transform, Triangle, reference};
use raylab_scene::{RayKind, Scene, generate_rays};
use raylab_tests::{SEED, check_structures};
use std::sync::Arc;

/// `config` spelled as a level of a two-level structure (`kd-sah/ci=1.5`).
fn level(config: &AccelConfig) -> String {
    config.label().replacen(':', "/", 1).replace(',', "/")
}

/// Three levels: a cluster object holding four turned, squashed teapots, placed six
/// times beside a direct triangle floor.
fn nested() -> Scene {
    let teapot = raylab_datasets::resolve("builtin:teapot?n=300").unwrap();
    let place = |t: Vec3, r: Vec3, s: Vec3| Transform::placement(t, r, s).unwrap();
    let cluster = PrimitiveSet::instanced(
        vec![],
        vec![],
        vec![Arc::new(teapot.prims.clone())],
        (0..4)
            .map(|i| Instance {
                object: 0,
                transform: place(
                    Vec3::new(3.0 * i as f32, 0.0, 0.0),
                    Vec3::new(0.0, 40.0 * i as f32, 10.0),
                    Vec3::new(1.0, 0.5 + 0.3 * i as f32, 1.2),
                ),
            })
            .collect(),
    )
    .unwrap();
    let floor = [
        Vec3::new(-20.0, -1.0, -20.0),
        Vec3::new(-20.0, -1.0, 20.0),
        Vec3::new(20.0, -1.0, 20.0),
    ];
    let prims = PrimitiveSet::instanced(
        vec![Triangle { v: floor }],
        vec![],
        vec![Arc::new(cluster)],
        (0..6)
            .map(|i| Instance {
                object: 0,
                transform: place(
                    Vec3::new(-8.0, 0.0, -10.0 + 4.0 * i as f32),
                    Vec3::new(0.0, 15.0 * i as f32, 0.0),
                    Vec3::new(1.0, 1.0, if i % 2 == 0 { 1.0 } else { -1.0 }),
                ),
            })
            .collect(),
    )
    .unwrap();
    let mut scene = teapot;
    scene.name = "nested".into();
    scene.prim_materials = vec![0; prims.len()];
    scene.camera = raylab_scene::Camera::framing(&prims.bounds());
    scene.prims = prims;
    scene.validate().unwrap();
    scene
}

fn scenes() -> Vec<Scene> {
    vec![
        raylab_datasets::resolve("builtin:instances?n=24&tris=200").unwrap(),
        raylab_datasets::resolve("builtin:ellipsoids?n=30").unwrap(),
        nested(),
    ]
}

#[test]
fn every_structure_as_either_level_matches_naive_at_both_levels() {
    let mut configs = Vec::new();
    for c in AccelConfig::all_forms() {
        for text in [
            format!("two-level:top={},bottom=bvh", level(&c)),
            format!("two-level:top=bvh,bottom={}", level(&c)),
        ] {
            configs.push(AccelConfig::parse(&text).unwrap_or_else(|e| panic!("{text}: {e}")));
        }
    }
    for scene in scenes() {
        assert!(scene.prims.has_instances());
        let (failures, compared) = check_structures(&scene, &configs);
        assert!(compared > 0, "{}: nothing compared", scene.name);
        assert!(
            failures.is_empty(),
            "{}: {} mismatches, the first {:?}",
            scene.name,
            failures.len(),
            failures
                .first()
                .map(|f| (&f.accel, &f.kind, f.ray, &f.detail))
        );
    }
}

#[test]
fn a_two_level_spelling_parses_prints_and_refuses_what_cannot_be_a_level() {
    let c = AccelConfig::parse("two-level:top=kd-sah/ci=1.5,bottom=grid").unwrap();
    assert_eq!(c.label(), "two-level:top=kd-sah/ci=1.5,bottom=grid");
    assert_eq!(AccelConfig::parse(&c.label()).unwrap(), c);
    assert_eq!(c.structure("top").float("ci"), 1.5);
    let list = AccelConfig::parse_list("two-level:top=bvh,bottom=kd-sah,naive").unwrap();
    assert_eq!(list.len(), 2);
    for (text, says) in [
        ("two-level:top=two-level", "cannot be a level"),
        ("two-level:bottom=nope", "unknown structure 'nope'"),
        ("two-level:top=bvh/width=3", "width"),
    ] {
        let e = AccelConfig::parse(text).unwrap_err().to_string();
        assert!(e.contains(says), "{text}: {e}");
    }
}

/// The Frobenius norms of a map's linear part and of its inverse's: their product
/// bounds the map's condition number.
fn condition(xf: &Transform) -> f64 {
    let m = xf.to_world().matrix3;
    let inv = m.inverse();
    let frob = |a: glam::Mat3A| {
        [a.x_axis, a.y_axis, a.z_axis]
            .iter()
            .map(|c| c.length_squared() as f64)
            .sum::<f64>()
            .sqrt()
    };
    frob(m) * frob(inv)
}

/// How far apart an instance's and its flattened copy's answers may be, in world units
/// at the hit: the flattened triangle's vertices are the object's mapped by the f32
/// affine map (each coordinate off by at most γ(3) of |M|·|v| + |translation|), while
/// the instance maps the ray's origin and direction by the inverse map (off by γ(3) of
/// their own size in the object's frame, which the map carries back enlarged by at most
/// its condition number κ), and each kernel rounds its own way (a few more units of
/// u = 2^-24). So both answers lie within `C·u·κ·(|o| + t·|d| + R)` of the exact
/// crossing, R the largest world coordinate of the triangle, with C = 32 covering
/// γ(3) twice, the kernels' error and the slack of bounding a spectral norm by a
/// Frobenius one.
const C: f64 = 32.0;

#[test]
fn instanced_and_flattened_scenes_agree_within_the_transform_bound() {
    let u = f64::from(f32::EPSILON) / 2.0;
    let mut disagreements = 0;
    let mut compared = 0;
    for name in [
        "builtin:instances?n=24&tris=200",
        "builtin:instances?n=100&tris=400&seed=3",
    ] {
        let scene = raylab_datasets::resolve(name).unwrap();
        let flat = scene.prims.flatten().unwrap();
        let inst = Built::naive(&scene.prims);
        let naive_flat = Built::naive(&flat.prims);
        for kind in [RayKind::Primary, RayKind::Random, RayKind::Shadow] {
            let rays = generate_rays(&scene, &inst.accel, kind, 800, SEED);
            for ray in &rays {
                compared += 1;
                let a = inst.accel.closest_hit(ray, &mut NoStats);
                let b = naive_flat.accel.closest_hit(ray, &mut NoStats);
                // The slack, in world units along the ray, for a hit on `prim` at `t`.
                let slack = |prim: u32, t: f32| {
                    let tri = flat_triangle(&flat.prims, flat.ids[prim as usize]);
                    let r = tri
                        .v
                        .iter()
                        .map(|v| v.abs().max_element())
                        .fold(0.0, f32::max);
                    let kappa = scene.prims.resolve(prim).1.map_or(1.0, |xf| condition(&xf));
                    C * u * kappa * (f64::from(ray.origin.length() + t * ray.dir.length() + r))
                };
                let same = match (a, b) {
                    (None, None) => true,
                    (Some(a), Some(b)) if flat.ids[a.prim as usize] == b.prim => {
                        let tri = flat_triangle(&flat.prims, b.prim);
                        let cos =
                            f64::from(tri.normal().normalize().dot(ray.dir.normalize()).abs());
                        let bound = slack(a.prim, a.t) / (f64::from(ray.dir.length()) * cos);
                        let dt = f64::from((a.t - b.t).abs());
                        assert!(
                            dt <= bound,
                            "{name} {kind}: t {} vs {} beyond {bound}",
                            a.t,
                            b.t
                        );
                        true
                    }
                    _ => false,
                };
                if same {
                    continue;
                }
                disagreements += 1;
                // A different answer must be one the rounding can decide: the ray
                // passes within the slack of an edge of a triangle either side hit
                // (its smallest barycentric below slack / altitude), or both hit at
                // depths within the slack of each other.
                let near_edge = |prim: u32, t: f32| {
                    let tri = flat_triangle(&flat.prims, flat.ids[prim as usize]);
                    let margin = reference::triangle(&tri, &unbounded(ray)).margin;
                    margin <= slack(prim, t) / altitude(&tri)
                };
                let inverse =
                    |flat_id: u32| flat.ids.iter().position(|&f| f == flat_id).unwrap() as u32;
                let excused = a.is_some_and(|a| near_edge(a.prim, a.t))
                    || b.is_some_and(|b| near_edge(inverse(b.prim), b.t))
                    || matches!((a, b), (Some(a), Some(b))
                        if f64::from((a.t - b.t).abs()) <= slack(a.prim, a.t) / f64::from(ray.dir.length()));
                assert!(
                    excused,
                    "{name} {kind}: instanced {a:?}, flattened {b:?}, ray {ray:?}"
                );
            }
        }
    }
    assert!(compared > 3000, "{compared} rays");
    assert!(
        disagreements * 100 <= compared,
        "{disagreements} of {compared} rays disagree: more than rounding at edges explains"
    );
}

fn flat_triangle(prims: &PrimitiveSet, id: u32) -> Triangle {
    match prims.get(id) {
        PrimRef::Triangle(t) => *t,
        other => panic!("the instances scene holds only triangles, got {other:?}"),
    }
}

fn unbounded(ray: &Ray) -> Ray {
    Ray {
        tmin: 0.0,
        tmax: f32::INFINITY,
        ..*ray
    }
}

/// The triangle's smallest altitude.
fn altitude(t: &Triangle) -> f64 {
    let e = [t.v[1] - t.v[0], t.v[2] - t.v[1], t.v[0] - t.v[2]];
    let area2 = f64::from(e[0].cross(e[1]).length());
    let longest = e.iter().map(|x| x.length()).fold(0.0, f32::max);
    area2 / f64::from(longest).max(f64::MIN_POSITIVE)
}
