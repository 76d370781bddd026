//! The `animation` experiment: instances that move over frames, and the three ways of
//! bringing a structure up to date each frame. The bottom levels (one structure per
//! object) are built once; per frame the top level over the instances is **rebuilt**,
//! or **refitted** (the first frame's tree with its boxes recomputed, which degrades as
//! the instances stray from where it was built), or the whole scene is **flattened**
//! into world-space triangles and built again as one structure. Each frame's rows give
//! the update's time, then the trace time and counted work of the same rays after it,
//! so the cost of refitting's degradation can be set against what it saves.
//!
//! The motion has two keyframes per instance: the scene's placement, and that placement
//! moved by up to `reach` along a seeded direction in the ground plane and turned by up
//! to 90° about the vertical through the instance; frame `f` of `F` lies `f/(F-1)` of the
//! way, linear in offset and angle. `reach` is the scene's extent over the square root
//! of its instance count (about one spacing of a field) times the experiment's
//! `motion`. The rays (each of the experiment's kinds, made once from the first frame)
//! are the same every frame.
//!
//! A structure `two-level:top=T,bottom=B` gives T as the top level and B as the bottom
//! levels and as the flattened scene's structure; any other structure is both. Only a
//! binary BVH top level (`bvh/width=2`) refits; other tops get rebuild and flatten rows.
//! Memory (`mem_bytes`) is the structure's and the primitives' together: for the two
//! levels the objects once and one transform per instance, for the flattened scene
//! every triangle.

use crate::cost;
use crate::measure::{self, count, query_for};
use crate::record::{Record, per_prim};
use crate::spec::Experiment;
use crate::timing::{self, Pass, Schedule};
use anyhow::{Context, Result, bail};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use raylab_accel::two_level::TwoLevel;
use raylab_accel::{AccelConfig, Accelerator, AnyAccel, Built, Counters, PrimitiveSet};
use raylab_geom::{Affine3A, Vec3};
use raylab_geom::{Instance, Ray, Transform};
use raylab_scene::{RayKind, Scene, generate_rays};
use std::time::{Duration, Instant};

/// Times each update is made per frame, for a median and a range.
const UPDATE_REPEATS: usize = 3;

/// How a frame's structure is brought up to date.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Update {
    Rebuild,
    Refit,
    Flatten,
}

impl Update {
    fn name(self) -> &'static str {
        match self {
            Update::Rebuild => "rebuild",
            Update::Refit => "refit",
            Update::Flatten => "flatten",
        }
    }
}

/// One instance's motion to its second keyframe: offset and turn (radians).
type Motion = (Vec3, f32);

fn motions(prims: &PrimitiveSet, reach: f32, seed: u64) -> Vec<Motion> {
    let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0xA417_3A71);
    prims
        .instances()
        .map(|_| {
            let a = rng.random_range(0.0..std::f32::consts::TAU);
            let r = reach * rng.random_range(0.0..1.0f32);
            let turn = rng.random_range(-0.5..0.5f32) * std::f32::consts::PI;
            (Vec3::new(a.cos() * r, 0.0, a.sin() * r), turn)
        })
        .collect()
}

/// The instances of `prims` `s` of the way (0..=1) to their second keyframes.
fn frame(prims: &PrimitiveSet, motions: &[Motion], s: f32) -> Result<PrimitiveSet> {
    let instances = prims
        .instances()
        .zip(motions)
        .map(|(inst, &(offset, turn))| {
            let m = *inst.transform.to_world();
            let at = Vec3::from(m.translation);
            let moved = Affine3A::from_translation(at + offset * s)
                * Affine3A::from_rotation_y(turn * s)
                * Affine3A::from_translation(-at)
                * m;
            Ok(Instance {
                object: inst.object,
                transform: Transform::new(moved)?,
            })
        })
        .collect::<Result<Vec<_>, raylab_geom::TransformError>>()?;
    Ok(prims.placed_anew(instances)?)
}

/// The top and bottom levels a structure names.
fn levels(config: &AccelConfig) -> (AccelConfig, AccelConfig) {
    if config.is_two_level() {
        (config.structure("top"), config.structure("bottom"))
    } else {
        (config.clone(), config.clone())
    }
}

/// The estimated cost (`crate::cost`) of [`measure`] on a scene of `prims` primitives
/// (flattened).
pub fn cost(exp: &Experiment, prims: usize, threads: usize) -> Result<u128> {
    let schedule = Schedule::alone(exp.repeats, Duration::from_secs_f64(exp.cell_seconds));
    let per_frame: u128 = exp
        .configs()?
        .iter()
        .map(|c| {
            let (_, bottom) = levels(c);
            let one = cost::trace(&bottom, prims, exp.rays, threads);
            UPDATE_REPEATS as u128 * cost::build(&bottom, prims)
                + exp.ray_kinds.len() as u128 * 3 * (cost::timed(&schedule, one) + one)
        })
        .sum();
    Ok(exp.frames as u128 * per_frame)
}

/// Times `update` [`UPDATE_REPEATS`] times; the last result and every time in ms.
fn timed<T>(mut update: impl FnMut() -> Result<T>) -> Result<(T, Vec<f64>)> {
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..UPDATE_REPEATS {
        let start = Instant::now();
        let made = update()?;
        times.push(start.elapsed().as_secs_f64() * 1e3);
        last = Some(made);
    }
    Ok((last.expect("at least one repeat"), times))
}

/// The structures of one frame, each with its update times and memory.
struct Frame<'a> {
    rebuilt: (TwoLevel, Vec<f64>),
    refitted: Option<(TwoLevel, Vec<f64>)>,
    flat: (Built<'a>, Vec<f64>),
}

/// Rows for every structure × frame × update × ray kind.
pub fn measure(scene: &Scene, exp: &Experiment, threads: usize, seed: u64) -> Result<Vec<Record>> {
    if !scene.prims.has_instances() {
        bail!(
            "{}: an animation moves instances, and this scene has none",
            scene.name
        );
    }
    let pool = measure::pool(threads)?;
    let cap = Duration::from_secs_f64(exp.cell_seconds);
    let naive = Built::naive(&scene.prims);
    let ray_sets: Vec<(RayKind, Vec<Ray>)> = exp
        .ray_kinds
        .iter()
        .map(|&k| (k, generate_rays(scene, &naive.accel, k, exp.rays, seed)))
        .collect();
    let b = scene.prims.bounds();
    let reach =
        exp.motion * (b.max - b.min).length() / (scene.prims.instances().len() as f32).sqrt();
    let motions = motions(&scene.prims, reach, seed);
    let frames = exp.frames.max(1);
    let mut rows = Vec::new();
    for config in exp.configs()? {
        let (top, bottom) = levels(&config);
        let first = pool
            .install(|| TwoLevel::build(&scene.prims, &top, &bottom))
            .map_err(|e| anyhow::anyhow!("{}: {e}", config.label()))?;
        let refits = first.refit_top(&scene.prims).is_ok();
        let mut last_refit: Option<TwoLevel> = None;
        for f in 0..frames {
            let s = if frames == 1 {
                0.0
            } else {
                f as f32 / (frames - 1) as f32
            };
            let prims = frame(&scene.prims, &motions, s).context("placing a frame")?;
            let rebuilt =
                pool.install(|| timed(|| first.rebuild_top(&prims).map_err(anyhow::Error::msg)))?;
            let refitted = if refits {
                let from = last_refit.as_ref().unwrap_or(&first);
                Some(pool.install(|| timed(|| from.refit_top(&prims).map_err(anyhow::Error::msg)))?)
            } else {
                None
            };
            // The flattening is timed with the build: it is what this update does.
            let (flat_scene, mut flat_ms) = timed(|| Ok(prims.flatten()?))?;
            let flat_set = flat_scene.prims;
            let (flat, build_ms) =
                pool.install(|| timed(|| Ok(AnyAccel::build(&bottom, &flat_set)?)))?;
            for (a, b) in flat_ms.iter_mut().zip(&build_ms) {
                *a += b;
            }
            let fr = Frame {
                rebuilt,
                refitted,
                flat: (flat, flat_ms),
            };
            for (kind, rays) in &ray_sets {
                rows.extend(frame_rows(FrameRows {
                    scene,
                    exp,
                    config: &config,
                    frame: f,
                    kind: *kind,
                    rays,
                    fr: &fr,
                    flat_set: &flat_set,
                    threads,
                    seed,
                    pool: &pool,
                    cap,
                }));
            }
            last_refit = fr.refitted.map(|(t, _)| t);
        }
    }
    Ok(rows)
}

/// What one frame's rows of one ray kind are made from.
struct FrameRows<'a> {
    scene: &'a Scene,
    exp: &'a Experiment,
    config: &'a AccelConfig,
    frame: usize,
    kind: RayKind,
    rays: &'a [Ray],
    fr: &'a Frame<'a>,
    flat_set: &'a PrimitiveSet,
    threads: usize,
    seed: u64,
    pool: &'a rayon::ThreadPool,
    cap: Duration,
}

fn frame_rows(m: FrameRows<'_>) -> Vec<Record> {
    let query = query_for(m.kind);
    let mut updates = vec![Update::Rebuild, Update::Flatten];
    if m.fr.refitted.is_some() {
        updates.insert(1, Update::Refit);
    }
    let pass = |u: Update, counting: bool| -> Counters {
        match u {
            Update::Rebuild => one_pass(&m.fr.rebuilt.0, &m, query, counting),
            Update::Refit => {
                let t = &m.fr.refitted.as_ref().expect("refit rows need a refit").0;
                one_pass(t, &m, query, counting)
            }
            Update::Flatten => one_pass(&m.fr.flat.0.accel, &m, query, counting),
        }
    };
    let passes = timing::interleave(&updates, Schedule::alone(m.exp.repeats, m.cap), |&u| {
        Pass::time_on(m.pool, || {
            pass(u, false);
        })
    });
    let rebuilt_answers = answers(&m.fr.rebuilt.0, m.rays);
    let mut rows = Vec::new();
    for (&u, passes) in updates.iter().zip(passes) {
        let counted = pass(u, true);
        let (update_ms, bytes, counted_kinds, mismatches) = match u {
            Update::Rebuild => {
                let t = &m.fr.rebuilt;
                (
                    &t.1,
                    t.0.info().bytes + m.scene.prims.bytes(),
                    t.0.counted(),
                    None,
                )
            }
            Update::Refit => {
                let t = m.fr.refitted.as_ref().expect("listed only with a refit");
                let differ = answers(&t.0, m.rays)
                    .iter()
                    .zip(&rebuilt_answers)
                    .filter(|(a, b)| a != b)
                    .count() as u64;
                (
                    &t.1,
                    t.0.info().bytes + m.scene.prims.bytes(),
                    t.0.counted(),
                    Some(differ),
                )
            }
            Update::Flatten => {
                let t = &m.fr.flat;
                (
                    &t.1,
                    t.0.info.bytes + m.flat_set.bytes(),
                    t.0.accel.counted(),
                    None,
                )
            }
        };
        let n = m.rays.len().max(1) as f64;
        let per_ray = |c: Option<u64>| c.map(|c| c as f64 / n);
        let prims = m.scene.prims.flat_len() as u64;
        let mut row = Record {
            experiment: m.exp.kind.name().into(),
            scene: m.scene.name.clone(),
            prims,
            accel: m.config.name().into(),
            params: m.config.params_string(),
            ray_kind: m.kind.to_string(),
            rays: m.rays.len() as u64,
            threads: m.threads as u32,
            variant: format!("update={},frame={}", u.name(), m.frame),
            nodes_per_ray: per_ray(counted_kinds.nodes_visited(&counted)),
            boxes_per_ray: per_ray(counted_kinds.boxes_tested(&counted)),
            prims_per_ray: per_ray(counted_kinds.prims_tested(&counted)),
            mem_bytes: Some(bytes),
            bytes_per_prim: per_prim(bytes, prims),
            mismatches,
            seed: m.seed,
            ..Record::default()
        };
        row.set_build(std::slice::from_ref(update_ms));
        row.set_trace(std::slice::from_ref(&passes));
        rows.push(row);
    }
    rows
}

/// One pass over the rays: counted, or uncounted (what is timed; no counts).
fn one_pass<A: Accelerator>(
    a: &A,
    m: &FrameRows<'_>,
    query: measure::Query,
    counting: bool,
) -> Counters {
    if counting {
        count(a, m.rays, query, m.pool)
    } else {
        std::hint::black_box(measure::trace(a, m.rays, query, m.pool));
        Counters::default()
    }
}

/// The closest hits of `rays`, for comparing a refitted tree with a rebuilt one.
fn answers<A: Accelerator>(a: &A, rays: &[Ray]) -> Vec<Option<raylab_geom::Hit>> {
    rays.iter()
        .map(|r| a.closest_hit(r, &mut raylab_accel::NoStats))
        .collect()
}

/// `update=rebuild,frame=3` as (update, frame).
fn variant_parts(variant: &str) -> Option<(&str, usize)> {
    let (u, f) = variant.split_once(",frame=")?;
    Some((u.strip_prefix("update=")?, f.parse().ok()?))
}

/// The report's table: per scene, structure and ray kind, one line per frame with each
/// update's time and the trace time after it (medians; the CSV has their intervals),
/// boxes tested per ray after a refit, and how many rays a refitted tree answered
/// differently from the rebuilt one (which must be none).
pub fn table(rows: &[Record]) -> String {
    use crate::report::{cell, short_scene};
    use std::collections::BTreeMap;
    use std::fmt::Write;
    type Key = (String, String, String);
    let mut groups: BTreeMap<Key, BTreeMap<usize, BTreeMap<String, &Record>>> = BTreeMap::new();
    for r in rows {
        let Some((u, f)) = variant_parts(&r.variant) else {
            continue;
        };
        let label = if r.params.is_empty() {
            r.accel.clone()
        } else {
            format!("{}:{}", r.accel, r.params)
        };
        groups
            .entry((r.scene.clone(), label, r.ray_kind.clone()))
            .or_default()
            .entry(f)
            .or_default()
            .insert(u.to_owned(), r);
    }
    let mut out = String::from(
        "| scene | structure | rays | frame | rebuild ms | trace ms | refit ms | trace ms | boxes/ray | differ | flatten+build ms | trace ms |\n|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for ((scene, label, kind), frames) in &groups {
        for (f, by) in frames {
            let get = |u: &str| by.get(u).copied();
            let update = |u: &str| cell(get(u).and_then(|r| r.build_ms));
            let trace = |u: &str| cell(get(u).and_then(|r| r.trace_ms_median));
            let _ = writeln!(
                out,
                "| {} | {label} | {kind} | {f} | {} | {} | {} | {} | {} | {} | {} | {} |",
                short_scene(scene),
                update("rebuild"),
                trace("rebuild"),
                update("refit"),
                trace("refit"),
                cell(get("refit").and_then(|r| r.boxes_per_ray)),
                get("refit")
                    .and_then(|r| r.mismatches)
                    .map_or(String::new(), |m| m.to_string()),
                update("flatten"),
                trace("flatten"),
            );
        }
    }
    out
}

/// The frame of an animation row, for charts.
pub fn frame_of(r: &Record) -> Option<(String, usize)> {
    variant_parts(&r.variant).map(|(u, f)| (u.to_owned(), f))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::Kind;

    fn scene() -> Scene {
        raylab_datasets::resolve("builtin:instances?n=12&tris=200").unwrap()
    }

    #[test]
    fn every_frame_has_each_update_and_a_refit_answers_as_a_rebuild() {
        let exp = Experiment {
            structures: vec![
                "two-level:top=bvh/width=2,bottom=bvh".into(),
                "kd-sah".into(),
            ],
            ray_kinds: vec![RayKind::Primary, RayKind::Shadow],
            rays: 300,
            frames: 3,
            ..crate::spec::tests::experiment(Kind::Animation)
        };
        let rows = measure(&scene(), &exp, 1, 1).unwrap();
        // bvh/width=2 refits: 3 updates; kd-sah does not: 2; each frame and ray kind.
        assert_eq!(rows.len(), (3 + 2) * 3 * 2);
        for r in &rows {
            let (update, frame) = variant_parts(&r.variant).unwrap();
            assert!(frame < 3 && ["rebuild", "refit", "flatten"].contains(&update));
            assert!(r.build_ms.is_some() && r.trace_ms_median.is_some(), "{r:?}");
            assert!(r.mem_bytes.unwrap() > 0 && r.prims_per_ray.is_some());
            if update == "refit" {
                assert_eq!(r.mismatches, Some(0), "a refit changes no answer");
                assert_eq!(r.accel, "two-level");
            }
        }
        // Flattened, every triangle is stored for every instance; instanced, once per
        // object.
        let mem = |u: &str| {
            rows.iter()
                .find(|r| r.variant == format!("update={u},frame=0") && r.accel == "kd-sah")
                .and_then(|r| r.mem_bytes)
                .unwrap()
        };
        assert!(
            mem("flatten") > mem("rebuild"),
            "{} vs {}",
            mem("flatten"),
            mem("rebuild")
        );
        let table = table(&rows);
        assert_eq!(table.lines().count(), 2 + 2 * 3 * 2, "{table}");
    }

    #[test]
    fn the_last_frame_moves_every_instance_and_the_first_none() {
        let s = scene();
        let m = motions(&s.prims, 2.0, 5);
        let first = frame(&s.prims, &m, 0.0).unwrap();
        let last = frame(&s.prims, &m, 1.0).unwrap();
        let at = |p: &PrimitiveSet| -> Vec<Vec3> {
            p.instances()
                .map(|i| Vec3::from(i.transform.to_world().translation))
                .collect()
        };
        assert_eq!(at(&first), at(&s.prims));
        let moved = at(&last)
            .iter()
            .zip(at(&s.prims))
            .filter(|(a, b)| (**a - *b).length() > 1e-3)
            .count();
        assert!(moved >= 10, "{moved} of 12 moved");
        let e = measure(
            &raylab_datasets::resolve("builtin:teapot?n=100").unwrap(),
            &crate::spec::tests::experiment(Kind::Animation),
            1,
            1,
        )
        .unwrap_err();
        assert!(e.to_string().contains("has none"), "{e}");
    }
}
