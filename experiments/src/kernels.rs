//! The `kernel-precision` experiment: the triangle kernels' errors on rays aimed where
//! kernels fail, against the time of one ray/triangle test, with the scene at the
//! origin, moved far from it and scaled.
//!
//! Every ray is answered by the naive structure with each kernel (so the answers are
//! the kernel's alone) and by an f64 reference over all primitives. Errors are counted,
//! never dropped: a ray the reference cannot decide in f64 (it passes within
//! [`AMBIGUOUS`] of a triangle's boundary, or two primitives tie in t) is counted in
//! `ambiguous_rate`, and for such a ray a different primitive is not called wrong; a
//! miss where the reference hits is a leak whatever the ambiguity, since some
//! primitive is hit there in f64.

use crate::cost;
use crate::measure::{self, Query};
use crate::record::Record;
use crate::spec::Experiment;
use crate::timing::{self, Pass, Schedule};
use anyhow::{Result, bail};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use raylab_accel::{Accelerator, Built, NoStats, PrimitiveSet};
use raylab_geom::{Aabb, Hit, Ray, Sphere, Triangle, TriangleKernel, Vec3, reference};
use raylab_scene::Scene;
use rayon::prelude::*;
use std::hint::black_box;
use std::time::Duration;

/// Where the scene is put: moved by `shift` on every axis after scaling by `scale`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    pub shift: f32,
    pub scale: f32,
}

/// At the origin, moved 1e2 to 1e6 away (where an f32 ulp grows from 7.6e-6 to
/// 0.0625), and scaled down and up by 1e4 at the origin.
pub const PLACEMENTS: [Placement; 6] = [
    Placement {
        shift: 0.0,
        scale: 1.0,
    },
    Placement {
        shift: 1e2,
        scale: 1.0,
    },
    Placement {
        shift: 1e4,
        scale: 1.0,
    },
    Placement {
        shift: 1e6,
        scale: 1.0,
    },
    Placement {
        shift: 0.0,
        scale: 1e-4,
    },
    Placement {
        shift: 0.0,
        scale: 1e4,
    },
];

impl Placement {
    fn apply(self, p: Vec3) -> Vec3 {
        p * self.scale + Vec3::splat(self.shift)
    }

    /// The scene's primitives placed: every vertex rounded to f32 where it lands, so
    /// that the placed set, not the original, is what the reference answers for.
    fn prims(self, prims: &PrimitiveSet) -> Result<PrimitiveSet> {
        let tris = prims
            .triangles()
            .iter()
            .map(|t| Triangle {
                v: t.v.map(|p| self.apply(p)),
            })
            .collect();
        let spheres = prims
            .spheres()
            .iter()
            .map(|s| Sphere::new(self.apply(s.center), s.radius * self.scale))
            .collect();
        Ok(PrimitiveSet::new(tris, spheres)?)
    }
}

/// The ray sets, as the `ray_kind` column names them.
pub const SETS: [&str; 4] = ["vertices", "edges", "grazing", "random"];

/// Relative margin below which the f64 reference's decision counts as ambiguous: far
/// above f64's rounding of an edge function (about 1e-13 of it for the placements
/// here), far below any margin a ray not aimed at a boundary has.
pub const AMBIGUOUS: f64 = 1e-9;

/// A ray before placement: its origin and a point it passes through, so that after
/// placement the direction is taken between the placed points and the ray passes through
/// a placed vertex or edge midpoint to within the rounding of that one subtraction.
#[derive(Clone, Copy, Debug)]
struct Aim {
    origin: Vec3,
    through: Vec3,
    /// For an edge: the edge's two vertex indices in its triangle, whose placed
    /// midpoint the ray aims at; for the other sets the `through` point itself.
    edge: Option<(usize, [usize; 2])>,
}

/// Where rays start: inside a closed mesh (from balls proven inside), else anywhere in
/// the scene's box grown by half its size on every side.
fn origins(scene: &Scene, seed: u64) -> Result<Vec<(raylab_geom::DVec3, f64)>> {
    let bounds = scene.prims.bounds();
    if scene.closed && !scene.prims.triangles().is_empty() {
        let balls =
            raylab_stress::interior::inside_balls(scene.prims.triangles(), &bounds, 64, seed);
        if balls.is_empty() {
            bail!("{}: no point inside the closed mesh was found", scene.name);
        }
        return Ok(balls);
    }
    let c = bounds.center().as_dvec3();
    let r = (bounds.max - bounds.min).length() as f64;
    Ok(vec![(c, r)])
}

fn unit(rng: &mut Pcg64Mcg) -> Vec3 {
    loop {
        let v = Vec3::new(rng.random(), rng.random(), rng.random()) * 2.0 - Vec3::ONE;
        let l = v.length_squared();
        if l > 1e-6 && l <= 1.0 {
            return v / l.sqrt();
        }
    }
}

/// `n` aims of `set` into `scene`.
fn aims(scene: &Scene, set: &str, n: usize, seed: u64) -> Result<Vec<Aim>> {
    let tris = scene.prims.triangles();
    if tris.is_empty() {
        bail!(
            "{}: kernel-precision needs triangles, and the scene has none",
            scene.name
        );
    }
    let balls = origins(scene, seed)?;
    let bounds: Aabb = scene.prims.bounds();
    let extent = (bounds.max - bounds.min).length().max(f32::MIN_POSITIVE);
    let mut rng =
        Pcg64Mcg::seed_from_u64(seed ^ (set.len() as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let origin = |rng: &mut Pcg64Mcg| {
        let (c, r) = balls[rng.random_range(0..balls.len())];
        (c + unit(rng).as_dvec3() * r * rng.random::<f64>()).as_vec3()
    };
    Ok((0..n)
        .map(|_| {
            let id = rng.random_range(0..tris.len());
            let tri = &tris[id];
            let k = rng.random_range(0..3);
            match set {
                "vertices" => Aim {
                    origin: origin(&mut rng),
                    through: tri.v[k],
                    edge: None,
                },
                "edges" => Aim {
                    origin: origin(&mut rng),
                    through: (tri.v[k] + tri.v[(k + 1) % 3]) * 0.5,
                    edge: Some((id, [k, (k + 1) % 3])),
                },
                // Through a point inside a triangle, tilted out of its plane by
                // 10^-6 to 10^-2 radians: where t and the winner are hard to get right.
                "grazing" => {
                    let (mut u, mut v) = (rng.random::<f32>(), rng.random::<f32>());
                    if u + v > 1.0 {
                        (u, v) = (1.0 - u, 1.0 - v);
                    }
                    let p = tri.point(u, v);
                    let n = tri.normal().normalize_or_zero();
                    let along = (unit(&mut rng) - n * n.dot(unit(&mut rng))).normalize_or_zero();
                    let tilt = 10f32.powf(rng.random_range(-6.0..-2.0));
                    let dir = (along + n * tilt).normalize_or(Vec3::X);
                    Aim {
                        origin: p - dir * extent,
                        through: p,
                        edge: None,
                    }
                }
                _ => {
                    let o = origin(&mut rng);
                    Aim {
                        origin: o,
                        through: o + unit(&mut rng) * extent,
                        edge: None,
                    }
                }
            }
        })
        .collect())
}

/// The placed rays of `aims`, leaving out any whose placed origin and target round to
/// the same point (no direction is left).
fn placed_rays(aims: &[Aim], placed: &PrimitiveSet, at: Placement) -> Vec<Ray> {
    aims.iter()
        .filter_map(|a| {
            let origin = at.apply(a.origin);
            let through = match a.edge {
                Some((id, [i, j])) => {
                    let t = &placed.triangles()[id];
                    (t.v[i] + t.v[j]) * 0.5
                }
                None => at.apply(a.through),
            };
            let dir = through - origin;
            (dir != Vec3::ZERO && dir.is_finite()).then(|| Ray::new(origin, dir))
        })
        .collect()
}

/// The f64 reference's answer to one ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Truth {
    /// The closest primitive and its t, under the tie rule.
    pub hit: Option<(u32, f64)>,
    /// Whether f64 rounding could change the answer: a primitive's boundary passes within
    /// [`AMBIGUOUS`] of the ray no farther than the winner, or two primitives tie in t.
    pub ambiguous: bool,
}

/// The f64 reference over every primitive of `prims`.
pub fn truth(prims: &PrimitiveSet, ray: &Ray) -> Truth {
    let mut best: Option<(u32, f64)> = None;
    let mut second = f64::INFINITY;
    let mut narrow = f64::INFINITY;
    let mut consider = |id: u32, t: f64, margin: f64| {
        if margin.abs() < AMBIGUOUS {
            narrow = narrow.min(t);
        }
        if margin < 0.0 {
            return;
        }
        match best {
            Some((_, bt)) if t >= bt => second = second.min(t),
            _ => {
                if let Some((_, bt)) = best {
                    second = second.min(bt);
                }
                best = Some((id, t));
            }
        }
    };
    for (i, tri) in prims.triangles().iter().enumerate() {
        if let Some((t, m)) = reference::triangle_signed(tri, ray) {
            consider(i as u32, t, m);
        }
    }
    let first_sphere = prims.triangles().len();
    for (i, s) in prims.spheres().iter().enumerate() {
        let r = reference::sphere(s, ray);
        let id = (first_sphere + i) as u32;
        match r.t {
            Some(t) => consider(id, t, r.margin),
            // A near miss of the silhouette, placed at the ray's closest approach.
            None if r.margin < AMBIGUOUS => {
                let f = (ray.origin - s.center).as_dvec3();
                let d = ray.dir.as_dvec3();
                consider(id, -f.dot(d) / d.dot(d), -r.margin);
            }
            None => {}
        }
    }
    let limit = best.map_or(f64::INFINITY, |(_, t)| t * (1.0 + AMBIGUOUS));
    Truth {
        hit: best,
        ambiguous: narrow <= limit || second <= limit,
    }
}

/// The errors of one kernel's answers against the reference, each over every ray.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Errors {
    pub leak_rate: f64,
    pub wrong_prim_rate: f64,
    pub ambiguous_rate: f64,
    /// Mean of |t − t_ref| / t_ref over the rays whose primitive is the reference's.
    pub rel_t_error: Option<f64>,
}

/// Counts the errors of `got` (one answer per ray) against `truths`.
pub fn errors(truths: &[Truth], got: &[Option<Hit>]) -> Errors {
    let n = truths.len().max(1) as f64;
    let (mut leaks, mut wrong, mut ambiguous, mut rel, mut same) = (0, 0, 0, 0.0, 0);
    for (truth, got) in truths.iter().zip(got) {
        ambiguous += usize::from(truth.ambiguous);
        match (truth.hit, got) {
            (Some(_), None) => leaks += 1,
            (Some((prim, t)), Some(h)) if h.prim == prim => {
                same += 1;
                rel += ((h.t as f64 - t) / t).abs();
            }
            (_, Some(_)) if !truth.ambiguous => wrong += 1,
            _ => {}
        }
    }
    Errors {
        leak_rate: leaks as f64 / n,
        wrong_prim_rate: wrong as f64 / n,
        ambiguous_rate: ambiguous as f64 / n,
        rel_t_error: (same > 0).then(|| rel / same as f64),
    }
}

/// The placement as the `variant` column writes it after the kernel.
fn placement_name(at: Placement) -> String {
    let g = |x: f32| {
        if x == 0.0 || x == 1.0 {
            format!("{x}")
        } else {
            format!("{x:e}")
        }
    };
    format!("shift={},scale={}", g(at.shift), g(at.scale))
}

/// The estimated cost (`crate::cost`) of [`measure`] on a scene of `prims` primitives:
/// per ray set and placement, the reference over every primitive, each kernel's answers,
/// and the kernels' timed passes.
pub fn cost(exp: &Experiment, prims: usize, threads: usize) -> Result<u128> {
    let schedule = Schedule::alone(exp.repeats, Duration::from_secs_f64(exp.cell_seconds));
    let tests = exp.rays as u128 * prims as u128;
    let kernels = TriangleKernel::ALL.len() as u128;
    // The f64 reference costs about three f32 tests.
    let answers = cost::naive_tests(tests) * (3 + kernels);
    let timed = cost::timed(&schedule, kernels * cost::naive_tests(tests)) / threads.max(1) as u128;
    Ok((SETS.len() * PLACEMENTS.len()) as u128 * (answers + timed))
}

/// Rows for every ray set × placement × kernel × error metric.
pub fn measure(scene: &Scene, exp: &Experiment, threads: usize, seed: u64) -> Result<Vec<Record>> {
    let pool = measure::pool(threads)?;
    let cap = Duration::from_secs_f64(exp.cell_seconds);
    let mut rows = Vec::new();
    for set in SETS {
        let aims = aims(scene, set, exp.rays, seed)?;
        for at in PLACEMENTS {
            let placed = at.prims(&scene.prims)?;
            let rays = placed_rays(&aims, &placed, at);
            let truths: Vec<Truth> =
                pool.install(|| rays.par_iter().map(|r| truth(&placed, r)).collect());
            let sets: Vec<PrimitiveSet> = TriangleKernel::ALL
                .iter()
                .map(|&k| placed.clone().with_kernel(k))
                .collect();
            let naive: Vec<Built<'_>> = sets.iter().map(Built::naive).collect();
            let passes = timing::interleave(&naive, Schedule::alone(exp.repeats, cap), |b| {
                Pass::time_on(&pool, || {
                    black_box(measure::trace(
                        &b.accel,
                        black_box(&rays),
                        Query::Closest,
                        &pool,
                    ));
                })
            });
            let tests = (rays.len() * placed.len()).max(1) as f64;
            for ((kernel, built), passes) in TriangleKernel::ALL.iter().zip(&naive).zip(passes) {
                let got: Vec<Option<Hit>> = pool.install(|| {
                    rays.par_iter()
                        .map(|r| built.accel.closest_hit(r, &mut NoStats))
                        .collect()
                });
                let e = errors(&truths, &got);
                let per_test = timing::wall(std::slice::from_ref(&passes));
                let variant = format!("kernel={},{}", kernel.name(), placement_name(at));
                for (metric, value) in [
                    ("leak_rate", Some(e.leak_rate)),
                    ("wrong_prim_rate", Some(e.wrong_prim_rate)),
                    ("ambiguous_rate", Some(e.ambiguous_rate)),
                    ("rel_t_error", e.rel_t_error),
                ] {
                    let mut row = Record {
                        experiment: exp.kind.name().into(),
                        scene: scene.name.clone(),
                        prims: scene.prims.flat_len() as u64,
                        accel: "naive".into(),
                        ray_kind: set.into(),
                        rays: rays.len() as u64,
                        threads: threads as u32,
                        variant: variant.clone(),
                        prims_per_ray: Some(placed.len() as f64),
                        test_ns: per_test.map(|w| w.median * 1e6 / tests),
                        test_ns_ci_lo: per_test.map(|w| w.lo * 1e6 / tests),
                        test_ns_ci_hi: per_test.map(|w| w.hi * 1e6 / tests),
                        error_metric: metric.into(),
                        error: value,
                        seed,
                        ..Record::default()
                    };
                    row.set_trace(std::slice::from_ref(&passes));
                    rows.push(row);
                }
            }
        }
    }
    Ok(rows)
}

/// The report's table: per scene, kernel and placement, the time per test on the random
/// set with its interval, the leak rate over the sets aimed at vertices and edges (where
/// leaks happen), and the other errors averaged over all four sets; `front` marks the
/// kernels that no other kernel at the same placement beats on time, leaks and wrong
/// primitives at once.
pub fn table(rows: &[Record]) -> String {
    use std::collections::BTreeMap;
    use std::fmt::Write;
    type Key = (String, String, String);
    let mut cells: BTreeMap<Key, BTreeMap<String, Vec<f64>>> = BTreeMap::new();
    let mut times: BTreeMap<Key, (f64, f64, f64)> = BTreeMap::new();
    for r in rows {
        let Some((kernel, placement)) = r.variant.split_once(',') else {
            continue;
        };
        let kernel = kernel.trim_start_matches("kernel=").to_owned();
        let key = (r.scene.clone(), placement.to_owned(), kernel);
        if r.ray_kind == "random"
            && let (Some(m), Some(lo), Some(hi)) = (r.test_ns, r.test_ns_ci_lo, r.test_ns_ci_hi)
        {
            times.insert(key.clone(), (m, lo, hi));
        }
        let leaks_only_here = matches!(r.ray_kind.as_str(), "vertices" | "edges");
        if r.error_metric == "leak_rate" && !leaks_only_here {
            continue;
        }
        if let Some(e) = r.error {
            let metric = cells.entry(key).or_default();
            metric.entry(r.error_metric.clone()).or_default().push(e);
        }
    }
    let mean = |v: Option<&Vec<f64>>| {
        v.filter(|v| !v.is_empty())
            .map(|v| v.iter().sum::<f64>() / v.len() as f64)
    };
    let score = |k: &Key| {
        let m = &cells[k];
        (
            times.get(k).map_or(f64::INFINITY, |t| t.0),
            mean(m.get("leak_rate")).unwrap_or(f64::INFINITY),
            mean(m.get("wrong_prim_rate")).unwrap_or(f64::INFINITY),
        )
    };
    let mut out = String::from(
        "| scene | placement | kernel | ns per test (95% CI) | leak rate | wrong primitive | ambiguous | relative t error | front |\n|---|---|---|---|---:|---:|---:|---:|---|\n",
    );
    for k in cells.keys() {
        let (t, l, w) = score(k);
        let beaten = cells.keys().any(|o| {
            let (t2, l2, w2) = score(o);
            o != k
                && o.0 == k.0
                && o.1 == k.1
                && t2 <= t
                && l2 <= l
                && w2 <= w
                && (t2 < t || l2 < l || w2 < w)
        });
        let m = &cells[k];
        let time = times.get(k).map_or(String::new(), |(m, lo, hi)| {
            format!("{m:.1} ({lo:.1}–{hi:.1})")
        });
        let _ = writeln!(
            out,
            "| {} | {} | {} | {time} | {} | {} | {} | {} | {} |",
            crate::report::short_scene(&k.0),
            k.1,
            k.2,
            crate::report::cell(mean(m.get("leak_rate"))),
            crate::report::cell(mean(m.get("wrong_prim_rate"))),
            crate::report::cell(mean(m.get("ambiguous_rate"))),
            crate::report::cell(mean(m.get("rel_t_error"))),
            if beaten { "" } else { "front" },
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hit(prim: u32, t: f32) -> Option<Hit> {
        Some(Hit {
            t,
            prim,
            u: 0.0,
            v: 0.0,
        })
    }

    #[test]
    fn errors_count_leaks_even_when_ambiguous_and_wrong_prims_only_when_not() {
        let sure = |p, t| Truth {
            hit: Some((p, t)),
            ambiguous: false,
        };
        let unsure = |p, t| Truth {
            hit: Some((p, t)),
            ambiguous: true,
        };
        let truths = [
            sure(1, 2.0),
            sure(1, 2.0),
            unsure(1, 2.0),
            unsure(1, 2.0),
            sure(3, 4.0),
            Truth {
                hit: None,
                ambiguous: false,
            },
        ];
        let got = [
            hit(1, 2.2),
            None,
            None,
            hit(2, 2.0),
            hit(4, 4.0),
            hit(5, 1.0),
        ];
        let e = errors(&truths, &got);
        assert_eq!(e.leak_rate, 2.0 / 6.0);
        assert_eq!(e.wrong_prim_rate, 2.0 / 6.0);
        assert_eq!(e.ambiguous_rate, 2.0 / 6.0);
        assert!((e.rel_t_error.unwrap() - 0.1).abs() < 1e-6);
    }

    #[test]
    fn a_ray_at_a_shared_vertex_is_ambiguous_and_one_through_a_face_is_not() {
        let scene = raylab_datasets::resolve("builtin:icosphere?level=1").unwrap();
        let tri = scene.prims.triangles()[0];
        let at_vertex = Ray::new(Vec3::ZERO, tri.v[0]);
        let t = truth(&scene.prims, &at_vertex);
        assert!(t.ambiguous && t.hit.is_some(), "{t:?}");
        let centre = (tri.v[0] + tri.v[1] + tri.v[2]) / 3.0;
        let t = truth(&scene.prims, &Ray::new(Vec3::ZERO, centre));
        assert_eq!(t.hit.map(|h| h.0), Some(0));
        assert!(!t.ambiguous);
        assert!((t.hit.unwrap().1 - 1.0).abs() < 1e-6);
    }

    #[test]
    fn aims_stay_exact_after_placement() {
        let scene = raylab_datasets::resolve("builtin:icosphere?level=2").unwrap();
        for set in SETS {
            let aims = aims(&scene, set, 50, 7).unwrap();
            assert_eq!(aims.len(), 50);
            for at in PLACEMENTS {
                let placed = at.prims(&scene.prims).unwrap();
                let rays = placed_rays(&aims, &placed, at);
                assert!(rays.len() >= 45, "{set} at {at:?}: {}", rays.len());
                assert!(rays.iter().all(|r| r.validate().is_ok()));
                if set == "vertices" {
                    // Origin plus direction lands on a placed vertex, to within the
                    // rounding of the subtraction that made the direction.
                    let vertices: Vec<Vec3> = placed.triangles().iter().flat_map(|t| t.v).collect();
                    for r in &rays {
                        let end = r.origin + r.dir;
                        let ulps = 4.0 * f32::EPSILON * (r.origin.abs() + end.abs()).max_element();
                        let near = vertices
                            .iter()
                            .any(|v| (*v - end).abs().max_element() <= ulps);
                        assert!(near, "{at:?}: {end} is no vertex");
                    }
                }
            }
        }
    }

    #[test]
    fn the_watertight_kernels_never_leak_from_inside_and_moller_trumbore_does() {
        let scene = raylab_datasets::resolve("builtin:icosphere?level=3").unwrap();
        let exp = crate::spec::Experiment {
            rays: 600,
            repeats: 1,
            cell_seconds: 0.0,
            ..crate::spec::tests::experiment(crate::spec::Kind::KernelPrecision)
        };
        let rows = measure(&scene, &exp, 1, 1).unwrap();
        assert_eq!(
            rows.len(),
            SETS.len() * PLACEMENTS.len() * TriangleKernel::ALL.len() * 4
        );
        let leak = |kernel: &str, set: &str| -> f64 {
            rows.iter()
                .filter(|r| {
                    r.error_metric == "leak_rate"
                        && r.ray_kind == set
                        && r.variant.starts_with(&format!("kernel={kernel},"))
                })
                .map(|r| r.error.unwrap())
                .sum()
        };
        for set in ["vertices", "edges"] {
            assert_eq!(leak("watertight", set), 0.0, "{set}");
            assert_eq!(leak("f64", set), 0.0, "{set}");
        }
        assert!(leak("moller-trumbore", "vertices") + leak("moller-trumbore", "edges") > 0.0);
        assert!(rows.iter().all(|r| r.test_ns.is_some_and(|ns| ns > 0.0)));
    }
    #[test]
    fn the_table_marks_the_kernels_nothing_beats_at_their_placement() {
        let row = |kernel: &str, set: &str, metric: &str, e: f64, ns: f64| Record {
            scene: "builtin:icosphere".into(),
            variant: format!("kernel={kernel},shift=0,scale=1"),
            ray_kind: set.into(),
            error_metric: metric.into(),
            error: Some(e),
            test_ns: Some(ns),
            test_ns_ci_lo: Some(ns * 0.9),
            test_ns_ci_hi: Some(ns * 1.1),
            ..Record::default()
        };
        let rows = [
            row("fast", "random", "leak_rate", 0.0, 10.0),
            row("fast", "vertices", "leak_rate", 0.2, 10.0),
            row("fast", "random", "wrong_prim_rate", 0.1, 10.0),
            row("slow", "random", "leak_rate", 0.0, 20.0),
            row("slow", "vertices", "leak_rate", 0.0, 20.0),
            row("slow", "random", "wrong_prim_rate", 0.0, 20.0),
            row("worse", "random", "leak_rate", 0.0, 30.0),
            row("worse", "vertices", "leak_rate", 0.1, 30.0),
            row("worse", "random", "wrong_prim_rate", 0.0, 30.0),
        ];
        let t = table(&rows);
        let line = |k: &str| crate::report::table_line(&t, k);
        assert!(line("fast").ends_with("| front |"), "{t}");
        assert!(line("slow").ends_with("| front |"), "{t}");
        assert!(line("worse").ends_with("|  |"), "{t}");
        // Leaks count only where rays can leak: the random set's 0 is not averaged in.
        assert!(line("fast").contains("| 0.200 |"), "{t}");
        assert!(line("fast").contains("| 10.0 (9.0–11.0) |"), "{t}");
    }
}
