//! Case 1, leaks: rays from strictly inside each closed mesh (the icosphere, torus and
//! cube built-ins, the icosphere as an instance under a turn and a non-uniform scale,
//! and the fetched bunny), for every structure and both kernels.

use crate::{Budget, KERNELS, Row, SEED, interior, rows, skipped_rows, tally, unit};
use glam::{DVec3, Vec3};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use raylab_accel::{Accelerator, AnyAccel, NoStats, PrimitiveSet};
use raylab_datasets::ResolveError;
use raylab_geom::{Instance, Ray, Transform, TriangleKernel};
use std::sync::Arc;

/// The part of a closed mesh a leak ray may start from.
#[derive(Clone)]
enum Interior {
    /// A ball about the origin of this radius.
    Ball(f32),
    /// Points within this distance of the unit circle in the xz plane.
    Tube(f32),
    /// The cube `[-h, h]³`.
    Cube(f32),
    /// Balls `(centre, radius)` inside the mesh, from [`interior::inside_balls`].
    Balls(Vec<(DVec3, f64)>),
    /// The inside of a mesh placed by a transform: points of its own inside, mapped.
    Placed(Box<Interior>, Transform),
}

impl Interior {
    fn sample(&self, rng: &mut Pcg64Mcg) -> Vec3 {
        match self {
            Interior::Ball(r) => unit(rng) * r * rng.random::<f32>(),
            Interior::Tube(r) => {
                let a = rng.random::<f32>() * std::f32::consts::TAU;
                let b = rng.random::<f32>() * std::f32::consts::TAU;
                let rho = r * rng.random::<f32>();
                let ring = 1.0 + rho * b.cos();
                Vec3::new(ring * a.cos(), rho * b.sin(), ring * a.sin())
            }
            Interior::Cube(h) => {
                (Vec3::new(rng.random(), rng.random(), rng.random()) * 2.0 - Vec3::ONE) * *h
            }
            Interior::Balls(balls) => {
                let (c, r) = balls[rng.random_range(0..balls.len())];
                (c + unit(rng).as_dvec3() * r * rng.random::<f64>()).as_vec3()
            }
            Interior::Placed(inner, xf) => xf.point_to_world(inner.sample(rng)),
        }
    }
}

/// Leak rays per mesh in the full run: a million.
pub const FULL_LEAK_RAYS: usize = 1_000_000;

/// Naive tests every triangle for every ray, so it traces only the first rays of a leak
/// set, up to this many ray–triangle tests per mesh and kernel (in the full run the
/// first 390,625 rays on the icosphere, 258,264 on the torus, all on the cube, 7,177 on
/// the bunny), which keeps the full run within minutes on two cores. Its loop is the
/// kernel over every triangle, so what its rows test is the kernel's watertightness, not
/// a structure; its row's note says how many rays it traced, and every other structure
/// traces the whole set.
pub const NAIVE_LEAK_TESTS: usize = 500_000_000;

/// Case 1: rays from strictly inside each closed mesh, in random directions and aimed
/// exactly at vertices and edge midpoints. A miss is a leak.
pub fn leaks(budget: Budget) -> Vec<Row> {
    // The tube's polygonal inradius is 0.35·cos(π/v) > 0.34 and the icosphere's is above
    // 0.98 from level 2 on, so these regions are strictly inside.
    let meshes = [
        (
            "icosphere",
            "builtin:icosphere?level=3",
            Interior::Ball(0.9),
        ),
        ("torus", "builtin:torus?n=2000", Interior::Tube(0.3)),
        ("cube", "builtin:cube?s=4", Interior::Cube(0.99)),
    ];
    let n = budget.pick(1500, FULL_LEAK_RAYS);
    let mut out = Vec::new();
    for (mesh, name, interior) in meshes {
        let scene = raylab_datasets::resolve(name).expect("built-in");
        assert!(scene.closed, "{name} must be closed for a leak test");
        out.extend(leak_rows(mesh, &scene.prims, &interior, n));
    }
    out.extend(placed_leaks(n));
    out.extend(bunny_leaks(budget, n));
    out
}

/// The icosphere as the one instance of a set, turned about every axis and scaled by
/// different factors along each: the ray is carried into the icosphere's frame by an
/// f32 affine map, and a leak there would be one the transform made.
fn placed_leaks(n: usize) -> Vec<Row> {
    let ball = raylab_datasets::resolve("builtin:icosphere?level=3").expect("built-in");
    let xf = Transform::placement(
        Vec3::new(3.0, -2.0, 5.0),
        Vec3::new(25.0, 40.0, -60.0),
        Vec3::new(1.7, 0.6, 1.1),
    )
    .expect("invertible");
    let prims = PrimitiveSet::instanced(
        vec![],
        vec![],
        vec![Arc::new(ball.prims)],
        vec![Instance {
            object: 0,
            transform: xf,
        }],
    )
    .expect("one instance");
    let interior = Interior::Placed(Box::new(Interior::Ball(0.9)), xf);
    leak_rows("icosphere-placed", &prims, &interior, n)
}

/// The leak rows of `real:bunny`, or skipped rows when it is not fetched.
///
/// Stanford's own `bun_zipper.ply` has holes in its base and could not be leak-tested;
/// the copy that `fetch-real.sh` takes from Debian's glmark2-data is closed: every edge
/// is shared by exactly two triangles in opposite directions (the loader's check), and
/// its 34,835 vertices, 104,499 edges and 69,666 triangles give Euler characteristic 2.
/// It has no analytic inside, so rays start in balls proven inside by winding number and
/// distance ([`interior`]).
fn bunny_leaks(budget: Budget, n: usize) -> Vec<Row> {
    let scene = match raylab_datasets::resolve("real:bunny") {
        Ok(scene) => scene,
        Err(e @ ResolveError::RealMissing { .. }) => {
            return skipped_rows("leaks/bunny", &format!("skipped: {e}"));
        }
        Err(e) => panic!("real:bunny: {e}"),
    };
    if !scene.closed {
        return skipped_rows(
            "leaks/bunny",
            "skipped: this real:bunny is not closed, so it has no inside to shoot from",
        );
    }
    let tris = scene.prims.triangles();
    let balls = interior::inside_balls(tris, &scene.prims.bounds(), budget.pick(48, 256), SEED);
    assert!(
        !balls.is_empty(),
        "no point of real:bunny's box found inside"
    );
    leak_rows("bunny", &scene.prims, &Interior::Balls(balls), n)
}

/// `n` leak rays from `interior` of the closed mesh `prims`, for every structure and
/// both kernels; vertices and edge midpoints are aimed at where the flattened mesh has
/// them.
fn leak_rows(mesh: &str, prims: &PrimitiveSet, interior: &Interior, n: usize) -> Vec<Row> {
    let flat;
    let tris = if prims.has_instances() {
        flat = prims.flatten().expect("a placed mesh flattens").prims;
        flat.triangles()
    } else {
        prims.triangles()
    };
    let mut rng = Pcg64Mcg::seed_from_u64(SEED);
    let rays: Vec<Ray> = (0..n)
        .map(|i| {
            let o = interior.sample(&mut rng);
            let tri = &tris[rng.random_range(0..tris.len())];
            let k = rng.random_range(0..3);
            let dir = match i % 3 {
                0 => unit(&mut rng),
                1 => tri.v[k] - o,
                _ => (tri.v[k] + tri.v[(k + 1) % 3]) * 0.5 - o,
            };
            Ray::new(o, dir)
        })
        .collect();
    let naive_rays = n.min(NAIVE_LEAK_TESTS / tris.len());
    let mut out = Vec::new();
    for kernel in KERNELS {
        let prims = prims.clone().with_kernel(kernel);
        let required = kernel == TriangleKernel::Watertight;
        let mut rows = rows(&format!("leaks/{mesh}"), &prims, required, |a| {
            let m = if matches!(a, AnyAccel::Naive(_)) {
                naive_rays
            } else {
                n
            };
            tally(m, |i, t| {
                let r = &rays[i];
                t.check(a.closest_hit(r, &mut NoStats).is_some() && a.any_hit(r, &mut NoStats));
            })
        });
        if naive_rays < n {
            for row in rows.iter_mut().filter(|r| r.structure == "naive") {
                row.note = format!(
                    "naive traces the first {naive_rays} of the {n} rays ({} triangles each)",
                    tris.len()
                );
            }
        }
        out.extend(rows);
    }
    out
}
