//! Self-intersection of secondary rays: reflection, refraction and shadow rays leaving
//! surfaces, at the origin and far from it, with each offset.

use super::*;

use raylab_geom::optics::refract;

/// Case 6: reflection, refraction (into spheres) and shadow rays from surface points of
/// a level-4 icosphere and three spheres, at the origin and moved 1e3 and 1e5 away. A
/// self-hit is a secondary ray hitting the primitive it leaves (for a refracted ray: the
/// sphere again within a tenth of its chord of that point); refracted rays that miss their sphere are
/// counted apart as tunnels.
pub fn self_intersection(budget: Budget) -> Vec<Row> {
    let base_tris = triangles_of("builtin:icosphere?level=4");
    let base_spheres = [
        (Vec3::new(3.0, 0.0, 0.0), 1.0),
        (Vec3::new(0.0, 0.0, 3.0), 0.5),
        (Vec3::new(-3.0, 0.5, 0.0), 1.5),
    ];
    let n = budget.pick(300, 2000);
    let mut out = Vec::new();
    for shift in [0.0f64, 1e3, 1e5] {
        let d = DVec3::new(1.0, 0.5, -0.75) * shift;
        let map = |p: Vec3| (p.as_dvec3() + d).as_vec3();
        let tris: Vec<Triangle> = base_tris
            .iter()
            .map(|t| Triangle { v: t.v.map(map) })
            .collect();
        let spheres: Vec<Sphere> = base_spheres
            .iter()
            .map(|&(c, r)| Sphere::new(map(c), r))
            .collect();
        let eye = map(Vec3::new(0.0, 6.0, 8.0));
        let light = map(Vec3::new(4.0, 10.0, 6.0));
        let targets: Vec<(Vec3, f32)> = std::iter::once((map(Vec3::ZERO), 1.0))
            .chain(spheres.iter().map(|s| (s.center, s.radius)))
            .collect();
        let mut rng = Pcg64Mcg::seed_from_u64(SEED);
        let primaries: Vec<Ray> = (0..n)
            .map(|_| {
                let (c, r) = targets[rng.random_range(0..targets.len())];
                Ray::new(eye, c + unit(&mut rng) * r * 0.95 - eye)
            })
            .collect();
        for kernel in KERNELS {
            let prims = prim_set(&tris, &spheres, kernel);
            for (offset, robust) in [("robust", true), ("fixed-1e-4", false)] {
                let required = robust && kernel == TriangleKernel::Watertight;
                let case = format!("self-hit/{offset}/t={shift:e}");
                out.extend(rows(&case, &prims, required, |a| {
                    tally(primaries.len(), |i, t| {
                        secondaries(a, &primaries[i], light, robust, Count::SelfHits, t);
                    })
                }));
                // Reported only: the robust offset moves by 256 ulps per coordinate, two
                // units at 1e5, which carries a refracted origin through a small sphere.
                let case = format!("tunnel/{offset}/t={shift:e}");
                out.extend(rows(&case, &prims, false, |a| {
                    tally(primaries.len(), |i, t| {
                        secondaries(a, &primaries[i], light, robust, Count::Tunnels, t);
                    })
                }));
            }
        }
    }
    out
}

/// What [`secondaries`] counts as a failure.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Count {
    /// Reflection, shadow and refraction rays hitting the primitive they leave, the
    /// refracted one within a tenth of its chord of the point it leaves.
    SelfHits,
    /// Refracted rays that miss the sphere they entered (the offset carried the origin
    /// through it) or hit another primitive first.
    Tunnels,
}

/// Traces the secondary rays of one primary ray and tallies what `count` names.
fn secondaries(
    a: &AnyAccel,
    primary: &Ray,
    light: Vec3,
    robust: bool,
    count: Count,
    t: &mut Tally,
) {
    let prims = a.prims();
    let Some(h) = a.closest_hit(primary, &mut NoStats) else {
        return;
    };
    let p = prims.hit_point(primary, &h);
    let dir = primary.dir.normalize();
    let mut n = prims.normal(primary, &h, p);
    if n.dot(dir) > 0.0 {
        n = -n;
    }
    let offset = |n: Vec3| {
        if robust {
            offset_ray_origin(p, n)
        } else {
            offset_fixed(p, n, DEFAULT_FIXED_EPSILON)
        }
    };
    let hits_itself = |r: &Ray| {
        a.for_each_hit(r, &mut NoStats, |x| {
            if x.prim == h.prim {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        })
        .is_break()
    };
    let o = offset(n);
    if count == Count::SelfHits {
        t.check(!hits_itself(&Ray::new(o, dir - n * 2.0 * dir.dot(n))));
        if n.dot(light - p) > 0.0 {
            t.check(!hits_itself(&Ray::segment(o, light - o, 0.0, 1.0)));
        }
    }
    if let raylab_accel::PrimRef::Sphere(s) = prims.get(h.prim)
        && let Some(into) = refract(dir, n, 1.0 / 1.5)
    {
        let chord = 2.0 * s.radius * -into.dot(n);
        let r = Ray::new(offset(-n), into);
        let exit = a.closest_hit(&r, &mut NoStats);
        match count {
            // Measured from the surface point, not the offset origin: an origin carried
            // deep into the sphere meets its far side early, which is not a self-hit.
            Count::SelfHits => t.check(
                !exit.is_some_and(|x| x.prim == h.prim && r.at(x.t).distance(p) <= 0.1 * chord),
            ),
            Count::Tunnels => t.check(exit.is_some_and(|x| x.prim == h.prim)),
        }
    }
}
