//! Degenerate rays and degenerate scenes: exactly-zero direction components, rays in
//! split planes and box faces, empty intervals, non-finite input, and scenes of
//! coincident, tiny, huge or flat primitives.

use super::*;

/// Case 4: rays with exactly-zero direction components, lying in split planes and box
/// faces, starting on box boundaries; empty intervals; and non-finite input.
pub fn degenerate_rays(budget: Budget) -> Vec<Row> {
    // The cube [-1, 1]³ on a 0.5 lattice, a square lying in the midpoint split plane
    // z = 0, and a sphere at the centre: every lattice coordinate is a box face or a
    // split plane of some structure.
    let mut tris = triangles_of("builtin:cube?s=4");
    let q = |x: f32, y: f32| Vec3::new(x, y, 0.0);
    tris.push(Triangle::new(q(-0.5, -0.5), q(0.5, -0.5), q(0.5, 0.5)));
    tris.push(Triangle::new(q(-0.5, -0.5), q(0.5, 0.5), q(-0.5, 0.5)));
    let spheres = [Sphere::new(Vec3::ZERO, 0.25)];
    let lattice = [-1.5f32, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5];
    let dirs: Vec<Vec3> = [
        [1, 0, 0],
        [0, 1, 0],
        [0, 0, 1],
        [1, 1, 0],
        [1, 0, 1],
        [0, 1, 1],
        [1, -1, 0],
        [0, -1, 2],
        [1, 1, 1],
    ]
    .iter()
    .flat_map(|d| {
        let v = Vec3::new(d[0] as f32, d[1] as f32, d[2] as f32);
        [v, -v]
    })
    .collect();
    let mut rng = Pcg64Mcg::seed_from_u64(SEED);
    let n = budget.pick(2000, 20_000);
    let intervals = [
        (0.0, f32::INFINITY),
        (0.5, f32::INFINITY),
        (0.0, 1.0),
        (0.5, 1.5),
    ];
    let rays: Vec<Ray> = (0..n)
        .map(|_| {
            let mut c = || lattice[rng.random_range(0..lattice.len())];
            let o = Vec3::new(c(), c(), c());
            let d = dirs[rng.random_range(0..dirs.len())];
            let (tmin, tmax) = intervals[rng.random_range(0..intervals.len())];
            Ray::segment(o, d, tmin, tmax)
        })
        .collect();
    let empty: Vec<Ray> = rays
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let t = [0.0, 0.5, 1.0, 2.5][i % 4];
            Ray::segment(r.origin, r.dir, t, t)
        })
        .collect();
    let bad = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY];
    let mut rejected = Vec::new();
    for (i, x) in bad.iter().enumerate() {
        let v = Vec3::new(0.5, *x, 0.0);
        rejected.extend([
            (v, Vec3::Z, 0.0, f32::INFINITY),
            (Vec3::ZERO, v, 0.0, f32::INFINITY),
            (Vec3::ZERO, Vec3::Z, *x, f32::INFINITY),
            (Vec3::ZERO, Vec3::Z, 0.0, if i == 0 { *x } else { -1.0 }),
        ]);
    }
    rejected.push((Vec3::ZERO, Vec3::ZERO, 0.0, 1.0));
    rejected.push((Vec3::ZERO, Vec3::X, -0.5, 1.0));
    let mut out = Vec::new();
    for kernel in KERNELS {
        let prims = prim_set(&tris, &spheres, kernel);
        let expected = naive_answers(&prims, &rays);
        let judged = judge_all(&prims, &rays, &expected);
        out.extend(rows("degenerate-rays/axis", &prims, true, |a| {
            let mut t = agreement(a, &rays, &expected);
            for j in &judged {
                t.failures += !j.0 as u64;
                if let Some(e) = j.1 {
                    t.error(e);
                }
            }
            t
        }));
        out.extend(rows("degenerate-rays/tmin=tmax", &prims, true, |a| {
            tally(empty.len(), |i, t| {
                t.check(
                    Answers::of(a, &empty[i])
                        == Answers {
                            closest: None,
                            any: false,
                            all: vec![],
                        },
                );
            })
        }));
        // Not a property of the structure (they assume valid rays), but a row per
        // structure keeps the table uniform: every one sees the same boundary check.
        out.extend(rows("degenerate-rays/non-finite", &prims, true, |_| {
            let mut t = Tally::default();
            for &(o, d, tmin, tmax) in &rejected {
                t.check(Ray::checked(o, d, tmin, tmax).is_err());
            }
            t
        }));
    }
    out
}

/// Case 5: scenes no structure should be surprised by: none, one, coincident and copied
/// primitives, a flat scene, and one huge triangle among tiny ones.
pub fn degenerate_scenes(budget: Budget) -> Vec<Row> {
    let tri = copied_triangle();
    let p = Vec3::new(0.25, -0.5, 0.125);
    let mut rng = Pcg64Mcg::seed_from_u64(SEED);
    let flat: Vec<Triangle> = triangles_of("builtin:soup?n=500&seed=5&size=2")
        .into_iter()
        .map(|t| Triangle {
            v: t.v.map(|v| Vec3::new(v.x, v.y, 0.0)),
        })
        .collect();
    let mut huge = vec![Triangle::new(
        Vec3::new(-1e4, -1e4, 0.1),
        Vec3::new(1e4, -1e4, 0.1),
        Vec3::new(0.0, 1e4, -0.1),
    )];
    for _ in 0..2000 {
        let c = Vec3::new(rng.random(), rng.random(), rng.random()) * 2.0 - Vec3::ONE;
        huge.push(Triangle::new(
            c,
            c + unit(&mut rng) * 1e-3,
            c + unit(&mut rng) * 1e-3,
        ));
    }
    // Within 1e-38 of the origin, so that the centroids of a node holding only these
    // lie too close together to bin by dividing by their extent.
    let mut subnormal = vec![tri];
    for _ in 0..200 {
        let c = Vec3::new(rng.random(), rng.random(), rng.random()) * 1e-38;
        subnormal.push(Triangle::new(
            c,
            c + unit(&mut rng) * 1e-39,
            c + unit(&mut rng) * 1e-39,
        ));
    }
    let copies = budget.pick(5000, 100_000);
    let scenes: Vec<(&str, Vec<Triangle>, Vec<Sphere>, usize)> = vec![
        ("empty", vec![], vec![], 200),
        ("one-triangle", vec![tri], vec![], 500),
        ("one-sphere", vec![], vec![Sphere::new(p, 0.5)], 500),
        (
            "coincident",
            vec![Triangle::new(p, p, p); 500],
            vec![Sphere::new(p, 0.0); 20],
            300,
        ),
        // Few rays: each meets all the copies in every k-d leaf it crosses (the copies
        // cannot be split apart), tens of millions of tests per ray at 100k.
        ("copies", vec![tri; copies], vec![], budget.pick(30, 32)),
        ("flat", flat, vec![], budget.pick(500, 2000)),
        ("huge-among-tiny", huge, vec![], budget.pick(500, 2000)),
        ("subnormal", subnormal, vec![], 500),
    ];
    let mut out = Vec::new();
    for (name, tris, spheres, n) in scenes {
        for kernel in KERNELS {
            let prims = prim_set(&tris, &spheres, kernel);
            let rays = rays_into(&prims, n, &mut Pcg64Mcg::seed_from_u64(SEED));
            let expected = naive_answers(&prims, &rays);
            out.extend(rows(
                &format!("degenerate-scene/{name}"),
                &prims,
                true,
                |a| agreement(a, &rays, &expected),
            ));
        }
    }
    out
}

/// The triangle of the `copies` scenes: not axis-aligned, so it crosses the cells and
/// split planes of every structure.
pub(crate) fn copied_triangle() -> Triangle {
    Triangle::new(
        Vec3::new(-1.0, -1.0, 0.5),
        Vec3::new(1.0, -0.5, 0.0),
        Vec3::new(0.0, 1.0, -0.5),
    )
}
