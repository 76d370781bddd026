//! The `offset-epsilon` experiment: how far a secondary ray's origin is moved off the
//! surface it leaves, against both failures of the choice. Too small an offset and the
//! ray hits its own surface again through rounding (self-hits, "acne"); too large and
//! the origin passes a surface the exact origin would have hit: a blocker in contact
//! (a missed contact shadow, light leaking through a contact) or, for a ray refracted
//! into a thin object, the object's far side (tunnelling).
//!
//! Every primary hit of the camera's rays spawns two rays: one leaving the surface into
//! the side the camera sees (`outgoing`, a cosine-distributed direction, as shadow and
//! diffuse rays leave) and one refracted into it with index 1.5 (`inward`). Each is
//! answered by the structure from the offset origin and, as the reference, in f64 from
//! the exact hit point (the primary ray's f64 intersection with the primitive it hit),
//! with the surface left behind excluded. Fixed offsets are fractions of the scene's
//! extent (the length of its box's diagonal); the error-bounded offset is
//! `offset_ray_origin`'s. The timed passes spawn the rays as well as trace them, so the
//! offset's own cost is in the time.

use crate::cost;
use crate::measure;
use crate::record::Record;
use crate::spec::Experiment;
use crate::timing::{self, Pass, Schedule};
use anyhow::Result;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use raylab_accel::{AccelConfig, Accelerator, AnyAccel, Built, NoStats, PrimitiveSet};
use raylab_geom::optics::refract;
use raylab_geom::{
    DVec3, Hit, Ray, Sphere, Triangle, Vec3, offset_fixed, offset_ray_origin, reference,
};
use raylab_scene::{RayKind, Scene, generate_rays};
use rayon::prelude::*;
use std::hint::black_box;
use std::time::Duration;

/// Fixed offsets, as fractions of the scene's extent: down to 1e-9, below the rounding
/// of a hit point's coordinates near the origin, so that self-hits show there too.
pub const EPSILONS: [f32; 9] = [1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1];

/// Distances the scene is moved from the origin, in scene extents.
pub const SHIFTS: [f32; 2] = [0.0, 1e4];

/// Index of refraction of the inward rays.
const IOR: f32 = 1.5;

/// How a secondary ray's origin is moved off the surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Offset {
    /// `p + ε·extent·n`.
    Fixed(f32),
    /// Wächter & Binder's offset by the coordinates' own magnitude (`offset_ray_origin`).
    ErrorBounded,
}

impl Offset {
    fn every() -> Vec<Offset> {
        EPSILONS
            .iter()
            .map(|&e| Offset::Fixed(e))
            .chain([Offset::ErrorBounded])
            .collect()
    }

    fn name(self) -> String {
        match self {
            Offset::Fixed(e) => format!("fixed:{e:e}"),
            Offset::ErrorBounded => "error-bounded".into(),
        }
    }

    #[inline]
    fn apply(self, p: Vec3, n: Vec3, extent: f32) -> Vec3 {
        match self {
            Offset::Fixed(e) => offset_fixed(p, n, e * extent),
            Offset::ErrorBounded => offset_ray_origin(p, n),
        }
    }
}

/// A secondary ray before its origin is offset: the f32 hit point a renderer has, the
/// unit normal on the side the ray leaves into, the exact hit point, and the direction.
#[derive(Clone, Copy, Debug)]
struct Spawn {
    prim: u32,
    point: Vec3,
    side: Vec3,
    exact: DVec3,
    dir: Vec3,
}

/// Whether a ray goes back out into the side it came from or into the surface.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Way {
    Outgoing,
    Inward,
}

impl Way {
    fn name(self) -> &'static str {
        match self {
            Way::Outgoing => "outgoing",
            Way::Inward => "inward",
        }
    }
}

/// The primitives moved by `d`.
fn shifted(prims: &PrimitiveSet, d: Vec3) -> Result<PrimitiveSet> {
    let tris = prims
        .triangles()
        .iter()
        .map(|t| Triangle {
            v: t.v.map(|p| p + d),
        })
        .collect();
    let spheres = prims
        .spheres()
        .iter()
        .map(|s| Sphere::new(s.center + d, s.radius))
        .collect();
    Ok(PrimitiveSet::new(tris, spheres)?)
}

/// Cosine-distributed direction about the unit normal `n` (Malley's method).
fn cosine_about(n: Vec3, rng: &mut Pcg64Mcg) -> Vec3 {
    let (a, b) = n.any_orthonormal_pair();
    let r = rng.random::<f32>().sqrt();
    let phi = std::f32::consts::TAU * rng.random::<f32>();
    let up = (1.0 - r * r).max(0.0).sqrt();
    (a * (r * phi.cos()) + b * (r * phi.sin()) + n * up).normalize_or(n)
}

/// The secondary rays of every primary hit, both ways.
fn spawns(
    prims: &PrimitiveSet,
    accel: &AnyAccel<'_>,
    primary: &[Ray],
    seed: u64,
) -> [Vec<Spawn>; 2] {
    let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0x0FF5_E7E5);
    let (mut out, mut inward) = (Vec::new(), Vec::new());
    for ray in primary {
        let Some(h) = accel.closest_hit(ray, &mut NoStats) else {
            continue;
        };
        let t_exact = reference::primitive(prims, h.prim, ray).t;
        let Some(t_exact) = t_exact else { continue };
        let exact = ray.origin.as_dvec3() + ray.dir.as_dvec3() * t_exact;
        let point = prims.hit_point(ray, &h);
        let n = prims.normal(ray, &h, point);
        let side = if n.dot(ray.dir) < 0.0 { n } else { -n };
        let d = ray.dir.normalize();
        let spawn = |dir| Spawn {
            prim: h.prim,
            point,
            side,
            exact,
            dir,
        };
        out.push(spawn(cosine_about(side, &mut rng)));
        if let Some(t) = refract(d, side, 1.0 / IOR) {
            inward.push(Spawn {
                side: -side,
                ..spawn(t)
            });
        }
    }
    [out, inward]
}

/// The closest hit in f64 from the exact point `o` along `d`, leaving out the surface the
/// ray starts on: a triangle altogether (a plane cannot be hit again), a sphere at its
/// root at `o` (its other root is a real hit for a ray going inside).
fn exact_hit(prims: &PrimitiveSet, o: DVec3, d: DVec3, from: u32) -> Option<(u32, f64)> {
    let mut best: Option<(u32, f64)> = None;
    let mut keep = |id: u32, t: f64| {
        if t > 0.0 && best.is_none_or(|(_, b)| t < b) {
            best = Some((id, t));
        }
    };
    for (i, tri) in prims.triangles().iter().enumerate() {
        if i as u32 != from
            && let Some(t) = triangle_f64(tri, o, d)
        {
            keep(i as u32, t);
        }
    }
    let first = prims.triangles().len();
    for (i, s) in prims.spheres().iter().enumerate() {
        let id = (first + i) as u32;
        let [t0, t1] = sphere_f64(s, o, d);
        if id == from {
            // The root at the origin is whichever is nearer zero.
            let far = if t0.abs() < t1.abs() { t1 } else { t0 };
            keep(id, far);
        } else {
            keep(id, if t0 > 0.0 { t0 } else { t1 });
        }
    }
    best
}

/// Möller–Trumbore in f64 from an f64 origin: with f32 vertices its rounding is some
/// 1e-16 of the scene, so it misses only rays through an edge within that, which random
/// directions do not meet.
fn triangle_f64(tri: &Triangle, o: DVec3, d: DVec3) -> Option<f64> {
    let [a, b, c] = tri.v.map(|p| p.as_dvec3());
    let (e1, e2) = (b - a, c - a);
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det == 0.0 {
        return None;
    }
    let s = o - a;
    let u = s.dot(p) / det;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = d.dot(q) / det;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    Some(e2.dot(q) / det)
}

/// Both roots of the ray's line with the sphere in f64, NaN when it misses.
fn sphere_f64(s: &Sphere, o: DVec3, d: DVec3) -> [f64; 2] {
    let f = o - s.center.as_dvec3();
    let r2 = (s.radius as f64).powi(2);
    let a = d.dot(d);
    let b = -f.dot(d);
    let l = f + d * (b / a);
    let disc = r2 - l.dot(l);
    if disc < 0.0 {
        return [f64::NAN; 2];
    }
    let q = b + (a * disc).sqrt().copysign(b);
    let (x, y) = ((f.dot(f) - r2) / q, q / a);
    [x.min(y), x.max(y)]
}

/// One offset ray's answer against the reference's: (self-hit, passed a surface).
fn classify(s: &Spawn, got: Option<Hit>, truth: Option<(u32, f64)>, way: Way) -> (bool, bool) {
    let Some(h) = got else {
        return (false, truth.is_some());
    };
    // Going inside a sphere the far root is a legitimate hit of the same primitive; the
    // root at the origin is a self-hit.
    let legit_same =
        way == Way::Inward && truth.is_some_and(|(p, t)| p == h.prim && (h.t as f64) > 0.5 * t);
    let self_hit = h.prim == s.prim && !legit_same;
    (
        self_hit,
        !self_hit && truth.is_some_and(|(p, _)| p != h.prim),
    )
}

/// The estimated cost (`crate::cost`) of [`measure`] on a scene of `prims` primitives.
pub fn cost(exp: &Experiment, prims: usize, threads: usize) -> Result<u128> {
    let schedule = Schedule::alone(exp.repeats, Duration::from_secs_f64(exp.cell_seconds));
    let offsets = Offset::every().len() as u128;
    let ways = 2u128;
    let per_shift: u128 = exp
        .configs()?
        .iter()
        .map(|c| {
            let one = cost::trace(c, prims, exp.rays, threads);
            cost::build(c, prims) + ways * (cost::timed(&schedule, offsets * one) + offsets * one)
        })
        .sum();
    // The primary hits, and the f64 reference of both ways' rays.
    let reference = cost::naive_tests((1 + 2 * 3) * exp.rays as u128 * prims as u128);
    Ok(SHIFTS.len() as u128 * (per_shift + reference))
}

/// Rows for every structure × shift × way × offset × error metric.
pub fn measure(scene: &Scene, exp: &Experiment, threads: usize, seed: u64) -> Result<Vec<Record>> {
    let pool = measure::pool(threads)?;
    let cap = Duration::from_secs_f64(exp.cell_seconds);
    let configs = exp.configs()?;
    let bounds = scene.prims.bounds();
    let extent = (bounds.max - bounds.min).length();
    let naive0 = Built::naive(&scene.prims);
    let primary = generate_rays(scene, &naive0.accel, RayKind::Primary, exp.rays, seed);
    let offsets = Offset::every();
    let mut rows = Vec::new();
    for shift in SHIFTS {
        let d = Vec3::splat(shift * extent);
        let prims = shifted(&scene.prims, d)?;
        let primary: Vec<Ray> = primary
            .iter()
            .map(|r| Ray {
                origin: r.origin + d,
                ..*r
            })
            .collect();
        let naive = Built::naive(&prims);
        let ways = spawns(&prims, &naive.accel, &primary, seed);
        for (way, spawns) in [Way::Outgoing, Way::Inward].into_iter().zip(&ways) {
            let truths: Vec<Option<(u32, f64)>> = pool.install(|| {
                spawns
                    .par_iter()
                    .map(|s| exact_hit(&prims, s.exact, s.dir.as_dvec3(), s.prim))
                    .collect()
            });
            for config in &configs {
                rows.extend(measure_one(
                    MeasureOne {
                        scene,
                        exp,
                        config,
                        prims: &prims,
                        spawns,
                        truths: &truths,
                        way,
                        shift,
                        extent,
                        threads,
                        seed,
                    },
                    &offsets,
                    &pool,
                    cap,
                )?);
            }
        }
    }
    Ok(rows)
}

/// What one structure's rows of one shift and way are measured from.
struct MeasureOne<'a> {
    scene: &'a Scene,
    exp: &'a Experiment,
    config: &'a AccelConfig,
    prims: &'a PrimitiveSet,
    spawns: &'a [Spawn],
    truths: &'a [Option<(u32, f64)>],
    way: Way,
    shift: f32,
    extent: f32,
    threads: usize,
    seed: u64,
}

fn measure_one(
    m: MeasureOne<'_>,
    offsets: &[Offset],
    pool: &rayon::ThreadPool,
    cap: Duration,
) -> Result<Vec<Record>> {
    let built = AnyAccel::build(m.config, m.prims)?;
    let extent = m.extent;
    let trace = |o: Offset| -> Vec<Option<Hit>> {
        pool.install(|| {
            m.spawns
                .par_iter()
                .map(|s| {
                    let ray = Ray::new(o.apply(s.point, s.side, extent), s.dir);
                    built.accel.closest_hit(&ray, &mut NoStats)
                })
                .collect()
        })
    };
    let passes = timing::interleave(offsets, Schedule::alone(m.exp.repeats, cap), |&o| {
        Pass::time_on(pool, || {
            black_box(trace(o));
        })
    });
    let n = m.spawns.len().max(1) as f64;
    let mut rows = Vec::new();
    for (&o, passes) in offsets.iter().zip(passes) {
        let got = trace(o);
        let (mut selfs, mut passed) = (0usize, 0usize);
        for ((s, g), t) in m.spawns.iter().zip(&got).zip(m.truths) {
            let (a, b) = classify(s, *g, *t, m.way);
            selfs += usize::from(a);
            passed += usize::from(b);
        }
        let second = match m.way {
            Way::Outgoing => "missed_contact_rate",
            Way::Inward => "tunnel_rate",
        };
        for (metric, count) in [("self_hit_rate", selfs), (second, passed)] {
            let mut row = Record {
                experiment: m.exp.kind.name().into(),
                scene: m.scene.name.clone(),
                prims: m.scene.prims.flat_len() as u64,
                accel: m.config.name().into(),
                params: m.config.params_string(),
                ray_kind: m.way.name().into(),
                rays: m.spawns.len() as u64,
                threads: m.threads as u32,
                variant: format!("offset={},shift={}", o.name(), shift_name(m.shift)),
                error_metric: metric.into(),
                error: Some(count as f64 / n),
                seed: m.seed,
                ..Record::default()
            };
            row.set_trace(std::slice::from_ref(&passes));
            rows.push(row);
        }
    }
    Ok(rows)
}

fn shift_name(shift: f32) -> String {
    if shift == 0.0 {
        "0".into()
    } else {
        format!("{shift:e}")
    }
}

/// The report's table: per scene and distance from the origin, one line per offset with
/// the time of the outgoing rays (spawned and traced) and its interval, the self-hit
/// rates of both ways, missed contacts and tunnelling; `least error` marks the offset
/// with the smallest sum of the four rates, and `front` those that no other offset at
/// the same place beats on time and every rate at once.
pub fn table(rows: &[Record]) -> String {
    use crate::report::{cell, short_scene};
    use std::collections::BTreeMap;
    use std::fmt::Write;
    type Key = (String, String);
    // An offset's outgoing time with its interval, and its rates: self-hits out, in,
    // missed contacts, tunnelling.
    type Line = (Option<(f64, f64, f64)>, [f64; 4]);
    let mut groups: BTreeMap<Key, BTreeMap<String, Line>> = BTreeMap::new();
    for r in rows {
        let Some((offset, shift)) = r.variant.split_once(",shift=") else {
            continue;
        };
        let offset = offset.trim_start_matches("offset=").to_owned();
        let entry = groups
            .entry((r.scene.clone(), shift.to_owned()))
            .or_default()
            .entry(offset)
            .or_insert((None, [f64::NAN; 4]));
        let slot = match (r.ray_kind.as_str(), r.error_metric.as_str()) {
            ("outgoing", "self_hit_rate") => 0,
            ("inward", "self_hit_rate") => 1,
            (_, "missed_contact_rate") => 2,
            _ => 3,
        };
        entry.1[slot] = r.error.unwrap_or(f64::NAN);
        if r.ray_kind == "outgoing"
            && let (Some(m), Some(lo), Some(hi)) =
                (r.trace_ms_median, r.trace_ms_ci_lo, r.trace_ms_ci_hi)
        {
            entry.0 = Some((m, lo, hi));
        }
    }
    let mut out = String::from(
        "| scene | shift (extents) | offset | outgoing ms (95% CI) | self-hits out | self-hits in | missed contacts | tunnelling | |\n|---|---|---|---|---:|---:|---:|---:|---|\n",
    );
    for ((scene, shift), offsets) in &groups {
        let total = |e: &[f64; 4]| e.iter().sum::<f64>();
        let least = offsets
            .iter()
            .filter(|(_, (_, e))| total(e).is_finite())
            .min_by(|a, b| total(&a.1.1).total_cmp(&total(&b.1.1)))
            .map(|(name, _)| name.clone());
        let time = |t: &Option<(f64, f64, f64)>| t.map_or(f64::INFINITY, |t| t.0);
        for (name, (t, e)) in offsets {
            let beaten = offsets.iter().any(|(o, (t2, e2))| {
                let no_worse = time(t2) <= time(t) && e2.iter().zip(e).all(|(a, b)| a <= b);
                let better = time(t2) < time(t) || e2.iter().zip(e).any(|(a, b)| a < b);
                o != name && no_worse && better
            });
            let mut marks = Vec::new();
            if least.as_ref() == Some(name) {
                marks.push("least error");
            }
            if !beaten {
                marks.push("front");
            }
            let rate = |x: f64| cell(x.is_finite().then_some(x));
            let _ = writeln!(
                out,
                "| {} | {shift} | {name} | {} | {} | {} | {} | {} | {} |",
                short_scene(scene),
                t.map_or(String::new(), |(m, lo, hi)| format!(
                    "{m:.2} ({lo:.2}–{hi:.2})"
                )),
                rate(e[0]),
                rate(e[1]),
                rate(e[2]),
                rate(e[3]),
                marks.join(", "),
            );
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_exact_reference_leaves_its_own_surface_out_but_finds_a_sphere_far_side() {
        let prims = PrimitiveSet::new(
            vec![Triangle::new(
                Vec3::new(-1.0, 0.0, -1.0),
                Vec3::new(-1.0, 0.0, 1.0),
                Vec3::new(1.0, 0.0, 0.0),
            )],
            vec![Sphere::new(Vec3::new(0.0, 1.0, 0.0), 1.0)],
        )
        .unwrap();
        // From the floor's contact point straight up: the sphere touches there, so the
        // exact ray grazes it at t = 0 and meets nothing else; from just beside it, the
        // sphere's underside.
        let up = DVec3::Y;
        assert_eq!(
            exact_hit(&prims, DVec3::new(0.2, 0.0, 0.0), up, 0).map(|h| h.0),
            Some(1)
        );
        // From the sphere's bottom into it: its top, 2 away; outwards, nothing.
        let bottom = DVec3::new(0.0, 0.0, 0.0);
        let (id, t) = exact_hit(&prims, bottom, up, 1).unwrap();
        assert_eq!(id, 1);
        assert!((t - 2.0).abs() < 1e-12);
        assert_eq!(exact_hit(&prims, bottom, -up, 1), None);
    }

    #[test]
    fn classify_tells_self_hits_from_passed_surfaces() {
        let s = Spawn {
            prim: 3,
            point: Vec3::ZERO,
            side: Vec3::Y,
            exact: DVec3::ZERO,
            dir: Vec3::Y,
        };
        let hit = |prim, t| {
            Some(Hit {
                t,
                prim,
                u: 0.0,
                v: 0.0,
            })
        };
        assert_eq!(
            classify(&s, hit(3, 1e-6), Some((5, 0.1)), Way::Outgoing),
            (true, false)
        );
        assert_eq!(
            classify(&s, hit(7, 2.0), Some((5, 0.1)), Way::Outgoing),
            (false, true)
        );
        assert_eq!(
            classify(&s, None, Some((5, 0.1)), Way::Outgoing),
            (false, true)
        );
        assert_eq!(
            classify(&s, hit(5, 0.1), Some((5, 0.1)), Way::Outgoing),
            (false, false)
        );
        assert_eq!(classify(&s, None, None, Way::Outgoing), (false, false));
        // Inside a sphere: its far side is right, its near root a self-hit.
        assert_eq!(
            classify(&s, hit(3, 2.0), Some((3, 2.0)), Way::Inward),
            (false, false)
        );
        assert_eq!(
            classify(&s, hit(3, 1e-7), Some((3, 2.0)), Way::Inward),
            (true, false)
        );
    }

    #[test]
    fn large_offsets_pass_contacts_and_thin_slabs_and_small_ones_hit_themselves_far_away() {
        let scene = raylab_datasets::resolve("builtin:contacts?level=2").unwrap();
        let exp = Experiment {
            rays: 3000,
            structures: vec!["bvh".into()],
            ..crate::spec::tests::experiment(crate::spec::Kind::OffsetEpsilon)
        };
        let rows = measure(&scene, &exp, 1, 1).unwrap();
        assert_eq!(rows.len(), SHIFTS.len() * 2 * (EPSILONS.len() + 1) * 2);
        let rate = |metric: &str, offset: &str, shift: &str| {
            let v = format!("offset={offset},shift={shift}");
            rows.iter()
                .find(|r| r.error_metric == metric && r.variant == v)
                .and_then(|r| r.error)
                .unwrap()
        };
        assert!(
            rate("missed_contact_rate", "fixed:1e-1", "0")
                > rate("missed_contact_rate", "fixed:1e-5", "0")
        );
        assert!(rate("tunnel_rate", "fixed:1e-2", "0") > rate("tunnel_rate", "fixed:1e-6", "0"));
        assert!(rate("self_hit_rate", "fixed:1e-7", "1e4") > 0.1);
        assert_eq!(rate("self_hit_rate", "error-bounded", "0"), 0.0);
        assert_eq!(rate("self_hit_rate", "error-bounded", "1e4"), 0.0);
    }
    #[test]
    fn the_table_names_the_least_error_and_the_front() {
        let row = |offset: &str, way: &str, metric: &str, e: f64, ms: f64| Record {
            scene: "builtin:contacts".into(),
            variant: format!("offset={offset},shift=0"),
            ray_kind: way.into(),
            error_metric: metric.into(),
            error: Some(e),
            trace_ms_median: Some(ms),
            trace_ms_ci_lo: Some(ms),
            trace_ms_ci_hi: Some(ms),
            ..Record::default()
        };
        let mut rows = Vec::new();
        for (offset, acne, missed, ms) in [
            ("a", 0.3, 0.0, 1.0),
            ("b", 0.0, 0.01, 1.0),
            ("c", 0.0, 0.2, 2.0),
        ] {
            rows.push(row(offset, "outgoing", "self_hit_rate", acne, ms));
            rows.push(row(offset, "outgoing", "missed_contact_rate", missed, ms));
            rows.push(row(offset, "inward", "self_hit_rate", acne, ms));
            rows.push(row(offset, "inward", "tunnel_rate", missed, ms));
        }
        let t = table(&rows);
        let line = |k: &str| crate::report::table_line(&t, k);
        assert!(line("a").ends_with("| front |"), "{t}");
        assert!(line("b").ends_with("| least error, front |"), "{t}");
        assert!(line("c").ends_with("|  |"), "{t}");
    }
}
