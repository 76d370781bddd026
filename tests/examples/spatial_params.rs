//! Measures the grid's and the octree's parameters: nodes (cells) and primitive tests per
//! ray from `Counters`, and time per ray on one thread (see [`quiet_ns`]), on the built-in scenes and on a
//! teapot-in-a-stadium stand-in (a dense small soup in the middle of a large sparse one).
//! Every structure's answers are first checked against the naive structure on a sample.
//!
//! ```text
//! cargo run --release -p raylab-tests --features tools --example spatial_params -- \
//!     [--accel LIST] [--scenes LIST] [--rays N] [--check N] [--passes N]
//! ```
//! `--accel` takes the CLI form (`grid:lambda=1,grid:lambda=2,octree:leaf=4`); `--scenes`
//! takes scene names separated by spaces, or `stadium` for the stand-in.

use glam::Vec3;
use raylab_accel::{
    AccelConfig, Accelerator, Answers, AnyAccel, Built, Counters, NoStats, PrimitiveSet,
};
use raylab_geom::{Ray, Triangle};
use raylab_scene::{Camera, Material, PointLight, RayKind, Scene, generate_rays};
use std::time::Instant;

/// `builtin:soup?n={n}&seed={seed}` (`n` triangles in the unit cube, edges about
/// `n^(-1/3)` long) scaled by `scale` and moved by `offset`.
fn placed_soup(n: usize, seed: u64, scale: f32, offset: Vec3) -> Vec<Triangle> {
    let scene = raylab_datasets::resolve(&format!("builtin:soup?n={n}&seed={seed}")).unwrap();
    let place = |p: Vec3| p * scale + offset;
    scene
        .prims
        .triangles()
        .iter()
        .map(|t| Triangle::new(place(t.v[0]), place(t.v[1]), place(t.v[2])))
        .collect()
}

/// The teapot in a stadium, as the closest available stand-in: 20 000 triangles spread
/// through a 100-unit cube (the stadium) and 80 000 small ones packed into the unit cube
/// at its centre (the teapot), with a camera 25 units away looking at the teapot.
fn stadium() -> Scene {
    let mut tris = placed_soup(20_000, 4, 100.0, Vec3::ZERO);
    tris.extend(placed_soup(80_000, 5, 1.0, Vec3::splat(49.5)));
    let n = tris.len();
    Scene {
        name: "stadium".into(),
        prims: PrimitiveSet::new(tris, vec![]).unwrap(),
        prim_materials: vec![0; n],
        object_materials: Vec::new(),
        planes: vec![],
        materials: vec![Material::matte(Vec3::splat(0.7))],
        lights: vec![PointLight {
            position: Vec3::new(50.0, 90.0, 60.0),
            intensity: Vec3::ONE,
        }],
        camera: Camera {
            eye: Vec3::new(50.0, 55.0, 74.5),
            target: Vec3::splat(50.0),
            up: Vec3::Y,
            vfov_deg: 4.0,
        },
        background: Vec3::ZERO,
        closed: false,
        notes: Vec::new(),
    }
}

/// Rays timed together: short enough that most chunks run without a preemption.
const CHUNK: usize = 256;

/// Nanoseconds per ray that `trace` takes for each structure and ray kind when the
/// machine leaves this thread alone. Rays are timed in chunks; every pass runs every
/// structure in turn, so a noisy moment on a shared machine falls on all of them alike;
/// each chunk keeps its best pass, and the bests are summed.
fn quiet_ns(built: &[&AnyAccel], ray_sets: &[(RayKind, Vec<Ray>)], passes: usize) -> Vec<Vec<f64>> {
    let mut best: Vec<Vec<Vec<u128>>> = built
        .iter()
        .map(|_| {
            ray_sets
                .iter()
                .map(|(_, rays)| vec![u128::MAX; rays.len().div_ceil(CHUNK)])
                .collect()
        })
        .collect();
    for _ in 0..passes {
        for (a, best) in built.iter().zip(&mut best) {
            for ((kind, rays), best) in ray_sets.iter().zip(best) {
                for (chunk, b) in rays.chunks(CHUNK).zip(best) {
                    let start = Instant::now();
                    std::hint::black_box(trace(a, *kind, chunk, &mut NoStats));
                    *b = (*b).min(start.elapsed().as_nanos());
                }
            }
        }
    }
    best.iter()
        .map(|per_kind| {
            per_kind
                .iter()
                .zip(ray_sets)
                .map(|(b, (_, rays))| b.iter().sum::<u128>() as f64 / rays.len().max(1) as f64)
                .collect()
        })
        .collect()
}

fn arg(args: &[String], key: &str, default: &str) -> String {
    args.iter()
        .position(|a| a == key)
        .and_then(|i| args.get(i + 1))
        .cloned()
        .unwrap_or_else(|| default.into())
}

/// One query per ray: any hit for shadow rays, closest hit for the others.
fn trace<S: raylab_accel::Stats>(
    a: &AnyAccel,
    kind: RayKind,
    rays: &[Ray],
    stats: &mut S,
) -> usize {
    let mut hits = 0;
    for r in rays {
        hits += if kind == RayKind::Shadow {
            a.any_hit(r, stats)
        } else {
            a.closest_hit(r, stats).is_some()
        } as usize;
    }
    hits
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let accel = AccelConfig::parse_list(&arg(&args, "--accel", "grid,octree")).unwrap();
    let scenes = arg(
        &args,
        "--scenes",
        "builtin:soup?n=100000 builtin:spheres builtin:soup?n=300&seed=7&size=6 stadium",
    );
    let count: usize = arg(&args, "--rays", "10000").parse().unwrap();
    let check: usize = arg(&args, "--check", "100").parse().unwrap();
    let passes: usize = arg(&args, "--passes", "9").parse().unwrap();
    println!(
        "# raylab {} {} {}, 1 thread, {} rays per kind, {} timing passes, answers checked against naive on {} per kind",
        env!("CARGO_PKG_VERSION"),
        std::env::consts::ARCH,
        if cfg!(debug_assertions) {
            "debug"
        } else {
            "release"
        },
        count,
        passes,
        check
    );
    println!(
        "{:<34} {:<32} {:>9} {:>9} {:>9} {:>6} {:>9} {:>9} {:>10} {:>6}",
        "scene",
        "accel",
        "kind",
        "build_ms",
        "refs",
        "MiB",
        "nodes/ray",
        "prims/ray",
        "ns/ray",
        "hits"
    );
    for name in scenes.split_whitespace() {
        let scene = if name == "stadium" {
            stadium()
        } else {
            raylab_datasets::resolve(name).unwrap()
        };
        let naive = Built::naive(&scene.prims);
        // Every structure finds the same primary hits, so a fast one makes the rays.
        let maker =
            AnyAccel::build(&AccelConfig::parse("octree").unwrap(), &scene.prims).expect("builds");
        let ray_sets: Vec<(RayKind, Vec<Ray>)> = RayKind::ALL
            .into_iter()
            .map(|k| (k, generate_rays(&scene, &maker.accel, k, count, 1)))
            .collect();
        let expected: Vec<Vec<Answers>> = ray_sets
            .iter()
            .map(|(_, rays)| {
                rays.iter()
                    .take(check)
                    .map(|r| Answers::of(&naive.accel, r))
                    .collect()
            })
            .collect();
        let built: Vec<_> = accel
            .iter()
            .map(|c| AnyAccel::build(c, &scene.prims).expect("builds"))
            .collect();
        let mut counted = Vec::new();
        for b in &built {
            let mut per_kind = Vec::new();
            for ((kind, rays), expected) in ray_sets.iter().zip(&expected) {
                for (r, e) in rays.iter().zip(expected) {
                    let got = Answers::of(&b.accel, r);
                    assert_eq!(&got, e, "{name} {} {kind}: {r:?}", b.config.label());
                }
                let mut c = Counters::default();
                let hits = trace(&b.accel, *kind, rays, &mut c);
                per_kind.push((c, hits));
            }
            counted.push(per_kind);
        }
        let accels: Vec<&AnyAccel> = built.iter().map(|b| &b.accel).collect();
        let ns = quiet_ns(&accels, &ray_sets, passes);
        for ((b, per_kind), ns) in built.iter().zip(&counted).zip(&ns) {
            for (((kind, rays), (c, hits)), ns) in ray_sets.iter().zip(per_kind).zip(ns) {
                let n = rays.len().max(1) as f64;
                println!(
                    "{:<34} {:<32} {:>9} {:>9.1} {:>9} {:>6.1} {:>9.1} {:>9.1} {:>10.0} {:>6}",
                    name,
                    b.config.label(),
                    kind.name(),
                    b.info.build_time.as_secs_f64() * 1e3,
                    b.info.prim_refs,
                    b.info.bytes as f64 / (1 << 20) as f64,
                    c.nodes_visited as f64 / n,
                    c.prims_tested as f64 / n,
                    ns,
                    hits
                );
            }
        }
    }
}
