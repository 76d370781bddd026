//! Test helpers shared by the structures' unit tests: random and degenerate scenes,
//! seeded rays, and the comparison with naive (the workspace's conformance suite covers
//! real scenes).

use crate::accelerator::Accelerator;
use crate::naive::Naive;
use crate::prims::PrimitiveSet;
use crate::verify::Answers;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use raylab_geom::{Aabb, Ray, Sphere, Triangle, Vec3};

/// A uniform point in the unit cube.
pub fn unit_point(rng: &mut Pcg64Mcg) -> Vec3 {
    Vec3::new(rng.random(), rng.random(), rng.random())
}

/// A point uniform in `b`.
fn point(rng: &mut Pcg64Mcg, b: &Aabb) -> Vec3 {
    b.min + b.extent() * unit_point(rng)
}

/// `n` random triangles with edges about `edge` long in the unit cube: the scene
/// `builtin:soup`, so that the benchmarks, the command line and these tests mean one thing
/// by a soup, and a failing test's input can be loaded by name.
pub fn soup(n: usize, edge: f32, seed: u64) -> Vec<Triangle> {
    // builtin:soup's edges are `size·n^(-1/3)` long.
    let size = edge * (n as f32).cbrt();
    let name = format!("builtin:soup?n={n}&seed={seed}&size={size}");
    let scene = raylab_datasets::resolve(&name).unwrap_or_else(|e| panic!("{name}: {e}"));
    scene.prims.triangles().to_vec()
}

/// `count` random spheres centred in the unit cube, of radii from 0.02 to 0.12.
pub fn spheres(count: usize, seed: u64) -> Vec<Sphere> {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    (0..count)
        .map(|_| Sphere::new(unit_point(&mut rng), 0.02 + 0.1 * rng.random::<f32>()))
        .collect()
}

/// The degenerate inputs every builder and preset must survive, by name.
pub fn degenerate_scenes() -> Vec<(&'static str, PrimitiveSet)> {
    let tri = Triangle::new(
        Vec3::new(0.0, 0.0, 0.5),
        Vec3::new(1.0, 0.0, 0.5),
        Vec3::new(0.0, 1.0, 0.5),
    );
    let p = Vec3::splat(0.25);
    let mut flat = soup(2000, 0.05, 3);
    for t in &mut flat {
        for v in &mut t.v {
            v.z = 0.5;
        }
    }
    let set = |t: Vec<Triangle>, s: Vec<Sphere>| PrimitiveSet::new(t, s).unwrap();
    vec![
        ("empty", set(vec![], vec![])),
        ("one triangle", set(vec![tri], vec![])),
        ("one sphere", set(vec![], vec![Sphere::new(p, 0.2)])),
        // Every primitive at one point: degenerate triangles and zero-radius spheres, so
        // every box, the root's included, has zero area.
        (
            "all coincident",
            set(
                vec![Triangle::new(p, p, p); 100],
                vec![Sphere::new(p, 0.0); 20],
            ),
        ),
        ("flat", set(flat, vec![])),
        ("10k copies of one triangle", set(vec![tri; 10_000], vec![])),
        // Triangles a few subnormals wide and apart beside one of unit size: the
        // centroids of a node holding only the small ones are too close together to bin
        // by dividing by their extent.
        (
            "subnormal triangles",
            set(
                (0..16)
                    .map(|k| {
                        let x = k as f32 * 1e-39;
                        Triangle::new(
                            Vec3::new(x, 0.0, 0.0),
                            Vec3::new(x, 1e-39, 0.0),
                            Vec3::new(x, 0.0, 1e-39),
                        )
                    })
                    .chain([tri])
                    .collect(),
                vec![],
            ),
        ),
    ]
}

/// Triangles in the planes `x = 2^(k/2)`, `k = 0..count`: every split rule peels off one
/// or a few at a time, so the tree is about as deep as there are primitives.
pub fn geometric_planes(count: usize) -> PrimitiveSet {
    let tris = (0..count)
        .map(|k| {
            let x = 2f32.powf(k as f32 / 2.0);
            Triangle::new(
                Vec3::new(x, 0.0, 0.0),
                Vec3::new(x, 1.0, 0.0),
                Vec3::new(x, 0.0, 1.0),
            )
        })
        .collect();
    PrimitiveSet::new(tris, vec![]).unwrap()
}

/// Seeded rays for `prims`: from around the bounds towards points inside, axis-parallel
/// rays (zero direction components), rays starting inside, and short segments.
pub fn rays_for(prims: &PrimitiveSet, n: usize, seed: u64) -> Vec<Ray> {
    let b = prims.bounds();
    let (lo, ext) = if b.is_empty() {
        (Vec3::ZERO, Vec3::ONE)
    } else {
        (b.min, b.extent().max(Vec3::splat(1e-3)))
    };
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let inside = |rng: &mut Pcg64Mcg| lo + ext * unit_point(rng);
    (0..n)
        .map(|i| {
            let target = inside(&mut rng);
            match i % 4 {
                0 => {
                    let o = lo + ext * (unit_point(&mut rng) * 3.0 - Vec3::splat(1.0));
                    Ray::new(o, target - o)
                }
                1 => {
                    let mut d = Vec3::ZERO;
                    d[i / 4 % 3] = if rng.random::<f32>() < 0.5 { -1.0 } else { 1.0 };
                    Ray::new(target - d * ext.max_element() * 2.0, d)
                }
                2 => {
                    let o = inside(&mut rng);
                    Ray::new(o, unit_point(&mut rng) - Vec3::splat(0.5))
                }
                _ => {
                    let o = lo + ext * (unit_point(&mut rng) * 3.0 - Vec3::splat(1.0));
                    Ray::segment(o, target - o, 0.3, 1.1)
                }
            }
        })
        .filter(|r| r.validate().is_ok())
        .collect()
}

/// Pairs of rays along the same lines, aimed at points inside `prims`' bounds from
/// about two scene sizes away (`.0`) and from `distance` scene sizes away (`.1`), with
/// the far origins put behind the near ones so that both meet the scene alike.
pub fn near_and_far_rays(
    prims: &PrimitiveSet,
    n: usize,
    distance: f32,
    seed: u64,
) -> (Vec<Ray>, Vec<Ray>) {
    let b = prims.bounds();
    let size = b.extent().max_element();
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let target = point(&mut rng, &b);
            let from = (unit_point(&mut rng) - Vec3::splat(0.5)).normalize_or(Vec3::X);
            let dir = -from;
            let near = target + from * (2.0 * size);
            let far = near + from * (distance * size);
            (Ray::new(near, dir), Ray::new(far, dir))
        })
        .unzip()
}

/// The primitive tests of the closest-hit queries of `rays`, in all.
pub fn prims_tested<A: Accelerator>(accel: &A, rays: &[Ray]) -> u64 {
    let mut c = crate::stats::Counters::default();
    for r in rays {
        accel.closest_hit(r, &mut c);
    }
    c.prims_tested
}

/// Rays that stress a cell walk over `b`: origins inside and outside, on cell-like
/// boundaries (quarters of the box) and at vertices of `prims`, axis-parallel and
/// diagonal directions with exact zero components, and finite `(tmin, tmax)`.
pub fn tricky_rays(prims: &PrimitiveSet, b: &Aabb, count: usize, seed: u64) -> Vec<Ray> {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let big = Aabb::new(b.min - b.extent(), b.max + b.extent());
    let quarter = |rng: &mut Pcg64Mcg, a: usize| {
        b.min[a] + b.extent()[a] * rng.random_range(0..5u32) as f32 / 4.0
    };
    (0..count)
        .map(|i| {
            let origin = match i % 4 {
                0 => point(&mut rng, b),
                1 => point(&mut rng, &big),
                2 => Vec3::new(
                    quarter(&mut rng, 0),
                    quarter(&mut rng, 1),
                    quarter(&mut rng, 2),
                ),
                _ if !prims.triangles().is_empty() => {
                    prims.triangles()[rng.random_range(0..prims.triangles().len())].v
                        [rng.random_range(0..3)]
                }
                _ => point(&mut rng, b),
            };
            let mut dir = match (i / 4) % 3 {
                0 => point(&mut rng, &Aabb::new(Vec3::splat(-1.0), Vec3::ONE)),
                1 => {
                    let mut d = Vec3::ZERO;
                    d[rng.random_range(0..3)] = if rng.random::<f32>() < 0.5 { -1.0 } else { 1.0 };
                    d
                }
                _ => Vec3::new(
                    rng.random_range(0..3) as f32 - 1.0,
                    rng.random_range(0..3) as f32 - 1.0,
                    rng.random_range(0..3) as f32 - 1.0,
                ),
            };
            if dir == Vec3::ZERO {
                dir = Vec3::new(0.0, -0.0, 1.0);
            }
            if i % 5 == 0 {
                let tmin = rng.random::<f32>() * 0.5;
                Ray::segment(origin, dir, tmin, tmin + rng.random::<f32>())
            } else {
                Ray::new(origin, dir)
            }
        })
        .collect()
}

/// Asserts that `accel` answers every ray exactly as naive does, and that naive's answers
/// agree with each other; returns how many rays hit something (so a test can check that
/// it tested something).
pub fn assert_matches_naive<A: Accelerator>(what: &str, accel: &A, rays: &[Ray]) -> usize {
    assert_answers(what, accel, rays, &naive_answers(accel.prims(), rays))
}

/// Naive's answers to `rays`, checked to agree with each other, for tests that compare
/// many structures over one set with [`assert_answers`] and need not ask naive again
/// for each.
pub fn naive_answers(prims: &PrimitiveSet, rays: &[Ray]) -> Vec<Answers> {
    let naive = Naive::build(prims);
    rays.iter()
        .enumerate()
        .map(|(i, r)| {
            let want = Answers::of(&naive, r);
            assert!(want.is_consistent(), "naive on ray {i} {r:?}: {want:?}");
            want
        })
        .collect()
}

/// Asserts that `accel` gives `want`, naive's answers from [`naive_answers`], to every
/// ray; returns how many rays hit something.
pub fn assert_answers<A: Accelerator>(
    what: &str,
    accel: &A,
    rays: &[Ray],
    want: &[Answers],
) -> usize {
    assert_eq!(rays.len(), want.len(), "{what}: one answer per ray");
    for (i, (r, want)) in rays.iter().zip(want).enumerate() {
        assert_eq!(&Answers::of(accel, r), want, "{what}: ray {i} {r:?}");
    }
    want.iter().filter(|w| w.any).count()
}
