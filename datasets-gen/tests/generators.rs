//! Every generator: deterministic (same parameters, byte-identical OBJ), seeded where it
//! is random, of the size its parameters document, closed where it says so, and able to
//! make a million triangles.

use glam::Vec3;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use raylab_datasets::export::to_obj;
use raylab_datasets::{GENERATORS, resolve, small_builtin_names};
use raylab_geom::{PreparedRay, Ray};
use raylab_scene::mesh::open_edges;

#[test]
fn every_generator_gives_byte_identical_obj_for_the_same_parameters() {
    for name in small_builtin_names() {
        let a = to_obj(&resolve(&name).unwrap(), "a.mtl");
        let b = to_obj(&resolve(&name).unwrap(), "a.mtl");
        assert!(a == b, "{name} is not deterministic");
        assert!(
            a.obj.lines().filter(|l| l.starts_with("f ")).count() > 0,
            "{name}"
        );
    }
}

#[test]
fn seeded_generators_depend_on_the_seed() {
    for g in GENERATORS
        .iter()
        .filter(|g| g.params.iter().any(|p| p.name == "seed"))
    {
        let base = format!("builtin:{}?{}", g.name, g.small);
        let a = to_obj(&resolve(&format!("{base}&seed=1")).unwrap(), "a.mtl");
        let b = to_obj(&resolve(&format!("{base}&seed=2")).unwrap(), "a.mtl");
        assert_ne!(a.obj, b.obj, "{}: seed changes nothing", g.name);
    }
}

#[test]
fn small_instances_are_small_and_defaults_are_listed() {
    for (g, name) in GENERATORS.iter().zip(small_builtin_names()) {
        let s = resolve(&name).unwrap();
        assert!(s.prims.len() <= 5000, "{name}: {} prims", s.prims.len());
        assert!(!s.prims.is_empty());
        assert_eq!(s.name, name);
        for p in g.params {
            assert!(
                !p.about.is_empty() && !p.default.is_empty(),
                "{}.{}",
                g.name,
                p.name
            );
        }
        assert!(!s.lights.is_empty(), "{name} has a light");
    }
}

/// (scene, primitive count its documentation promises).
const COUNTS: &[(&str, usize)] = &[
    ("builtin:balls?level=0", 1 + 2),
    ("builtin:balls?level=2", 91 + 2),
    ("builtin:balls", 7381 + 2),
    ("builtin:tetra?level=0", 4),
    ("builtin:tetra", 4096),
    ("builtin:mount?level=0", 1 + 4),
    ("builtin:mount", 4096 + 4),
    ("builtin:rings?rings=3&sides=4", 3 * 5 * (1 + 2 * 4)),
    ("builtin:gears?side=3&teeth=10", 9 * 16 * 10),
    ("builtin:tree?depth=1&sides=5", 10 + 1 + 2),
    ("builtin:tree", 364 * 16 + 243 + 2),
    ("builtin:teapot?n=64", 64 - 8),
    ("builtin:teapot", 64 * 169 - 8 * 13),
    ("builtin:teapot-in-stadium?n=64&segments=10", 56 + 70),
    ("builtin:teapot-mirror-box?n=64", 56 + 12),
    ("builtin:teapot-mirror-box", 64 * 64 - 8 * 8 + 12),
    ("builtin:terrain?n=200", 200),
    ("builtin:menger?level=0", 12),
    ("builtin:menger?level=1", 20 * 12 - 6 * 2 * 12 + 24 * 2),
    ("builtin:whitted", 512 + 2),
    ("builtin:whitted?n=2048", 2048 + 2),
    ("builtin:icosphere?level=2", 320),
    ("builtin:torus?n=10000", 10000),
    ("builtin:cube?s=3", 108),
    ("builtin:soup?n=123", 123),
    ("builtin:clusters?n=77", 77),
    ("builtin:needles?n=55", 55),
];

#[test]
fn sizes_follow_the_documented_formulas() {
    for &(name, want) in COUNTS {
        let s = resolve(name).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(s.prims.len(), want, "{name}");
    }
    let e = resolve("builtin:balls?level=8").unwrap_err().to_string();
    assert!(e.contains("must be in 0..=7"), "{e}");
    let e = resolve("builtin:gears?side=400&teeth=1000")
        .unwrap_err()
        .to_string();
    assert!(e.contains("more than the limit"), "{e}");
}

#[test]
fn closed_scenes_are_closed_and_the_leak_test_meshes_say_so() {
    for name in ["builtin:icosphere", "builtin:torus", "builtin:cube"] {
        assert!(resolve(name).unwrap().closed, "{name} reports closed");
    }
    let variants = [
        "builtin:icosphere?level=0",
        "builtin:icosphere?level=5",
        "builtin:torus?n=24",
        "builtin:torus?n=30000",
        "builtin:cube?s=1",
        "builtin:cube?s=40",
        "builtin:gears?side=2&teeth=7",
        "builtin:tetra?level=3",
        "builtin:menger?level=3",
    ];
    for name in small_builtin_names()
        .iter()
        .map(String::as_str)
        .chain(variants)
    {
        let s = resolve(name).unwrap();
        if s.closed {
            assert_eq!(open_edges(s.prims.triangles()), 0, "{name} says closed");
            assert_eq!(s.degenerate_triangles(), 0, "{name}");
        }
    }
    for name in variants {
        assert!(resolve(name).unwrap().closed, "{name}");
    }
    for name in ["builtin:teapot", "builtin:whitted", "builtin:terrain?n=100"] {
        let s = resolve(name).unwrap();
        assert!(
            !s.closed && open_edges(s.prims.triangles()) > 0,
            "{name} is open"
        );
    }
}

#[test]
fn a_million_triangles_in_one_go() {
    for (name, at_least) in [
        ("builtin:icosphere?level=8", 1_310_720),
        ("builtin:cube?s=289", 1_002_252),
        ("builtin:terrain?n=1000000", 999_698),
    ] {
        let s = resolve(name).unwrap();
        assert!(s.prims.len() >= at_least, "{name}: {}", s.prims.len());
    }
}

/// The mirror box around the glass teapot is closed: its 12 triangles (the last ones)
/// share every edge in opposite directions, and rays from seeded points inside, in
/// seeded directions, all hit something, as do the camera's rays and rays from the
/// lights, which are inside too.
#[test]
fn the_teapot_mirror_box_is_closed() {
    let s = resolve("builtin:teapot-mirror-box?n=1000").unwrap();
    let tris = s.prims.triangles();
    let walls = &tris[tris.len() - 12..];
    assert_eq!(open_edges(walls), 0);
    assert!(open_edges(tris) > 0, "the teapot itself is open");
    assert!(!s.closed, "the scene as a whole is not closed");
    let inner = walls
        .iter()
        .flat_map(|t| t.v)
        .fold((Vec3::MAX, Vec3::MIN), |(lo, hi), p| (lo.min(p), hi.max(p)));
    let inside = |p: Vec3| p.cmpgt(inner.0).all() && p.cmplt(inner.1).all();
    assert!(inside(s.camera.eye));
    assert!(s.lights.iter().all(|l| inside(l.position)));
    let hits = |ray: &Ray| {
        let prepared = PreparedRay::new(ray);
        (0..s.prims.len() as u32)
            .any(|id| s.prims.hits_any(id, &prepared, &mut raylab_geom::NoStats))
    };
    let mut rng = Pcg64Mcg::seed_from_u64(3);
    let mut unit = || loop {
        let v = Vec3::new(rng.random(), rng.random(), rng.random()) * 2.0 - Vec3::ONE;
        if v.length_squared() > 1e-4 && v.length_squared() <= 1.0 {
            return v.normalize();
        }
    };
    let mut origins: Vec<Vec3> = s.lights.iter().map(|l| l.position).collect();
    origins.push(s.camera.eye);
    let mut rng = Pcg64Mcg::seed_from_u64(4);
    origins.extend((0..200).map(|_| {
        let t = Vec3::new(rng.random(), rng.random(), rng.random());
        inner.0 + (inner.1 - inner.0) * t
    }));
    for o in origins {
        for _ in 0..20 {
            let ray = Ray::new(o, unit());
            assert!(hits(&ray), "{ray:?} escaped the box");
        }
    }
    for (x, y) in [(0, 0), (39, 0), (0, 29), (39, 29), (20, 15)] {
        assert!(
            hits(&s.camera.primary_ray(x, y, 40, 30)),
            "pixel ({x}, {y})"
        );
    }
}

/// `materials=glass-mirror` changes what the sphereflake is made of and nothing else:
/// the same primitives with the same ids, the default scene as it was.
#[test]
fn balls_in_glass_and_mirror_keep_the_primitives() {
    let shiny = resolve("builtin:balls?level=2").unwrap();
    let default = resolve("builtin:balls?level=2&materials=shiny").unwrap();
    let glass = resolve("builtin:balls?level=2&materials=glass-mirror").unwrap();
    assert_eq!(shiny.prims.triangles(), glass.prims.triangles());
    assert_eq!(shiny.prims.spheres(), glass.prims.spheres());
    assert_eq!(shiny.materials, default.materials);
    assert_eq!(shiny.prim_materials, default.prim_materials);
    assert_eq!(
        shiny.materials.len(),
        2,
        "ground and the one shiny material"
    );
    let made_of = |id: usize| glass.materials[glass.prim_materials[id] as usize];
    // Ids: the 2 ground triangles, then the centre sphere, then depth first.
    assert!(made_of(2).transmission > 0.0, "the centre is glass");
    assert!(made_of(3).reflectance > 0.0 && made_of(3).transmission == 0.0);
    assert!(made_of(4).transmission > 0.0, "a grandchild is glass");
    let e = resolve("builtin:balls?materials=gold")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("'materials'") && e.contains("glass-mirror"),
        "{e}"
    );
}
