//! The kernel side of "run time against error": Möller–Trumbore against the watertight
//! triangle test (time per ray against disagreement with the f64 reference), and the
//! fixed-epsilon against the error-bounded offset (time against self-intersection rate),
//! each at the origin and moved far from it, where f32 precision runs out.

use crate::cost;
use crate::measure::{self, Query};
use crate::record::Record;
use crate::spec::{Experiment, Kind};
use crate::timing::Schedule;
use anyhow::Result;
use raylab_accel::verify::{RefOutcome, check_reference};
use raylab_accel::{AccelConfig, Accelerator, AnyAccel, Built, NoStats, PrimitiveSet};
use raylab_geom::Vec3;
use raylab_geom::offset::DEFAULT_FIXED_EPSILON;
use raylab_geom::{Ray, Sphere, Triangle, TriangleKernel, offset_fixed, offset_ray_origin};
use raylab_scene::{RayKind, Scene, generate_rays};
use std::time::Duration;

/// Distances the scene is moved from the origin.
const SHIFTS: [f32; 3] = [0.0, 1e3, 1e5];

/// The scene's primitives moved by `shift` on every axis.
fn shifted(prims: &PrimitiveSet, shift: f32) -> PrimitiveSet {
    let d = Vec3::splat(shift);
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
    PrimitiveSet::new(tris, spheres).expect("moving finite primitives keeps them finite")
}

/// The estimated cost (`crate::cost`) of [`measure`] on a scene of `prims` primitives:
/// at every shift naive finds the primary hits, and every structure is built and timed
/// once for each kernel and each offset, its answers checked against the f64 reference
/// for each kernel.
pub fn cost(exp: &Experiment, prims: usize, threads: usize) -> Result<u128> {
    let sample = measure::naive_sample(prims, exp.rays, measure::NAIVE_TEST_BUDGET);
    let schedule = Schedule::alone(exp.repeats, Duration::from_secs_f64(exp.cell_seconds));
    let shifts = SHIFTS.len() as u128;
    let (kernels, offsets) = (2, 2);
    let per_shift: u128 = exp
        .configs()?
        .iter()
        .map(|c| {
            let rays = if c.is_naive() { sample } else { exp.rays };
            let one = cost::build(c, prims)
                + cost::timed(&schedule, cost::trace(c, prims, rays, threads));
            (kernels + offsets) * one + kernels * cost::naive_tests(sample as u128 * prims as u128)
        })
        .sum();
    let hits = cost::naive_tests(exp.rays as u128 * prims as u128);
    Ok(shifts * (per_shift + hits))
}

/// Rows for every structure × kernel × shift, and every structure × offset × shift.
pub fn measure(scene: &Scene, exp: &Experiment, threads: usize, seed: u64) -> Result<Vec<Record>> {
    let pool = measure::pool(threads)?;
    let cap = std::time::Duration::from_secs_f64(exp.cell_seconds);
    let configs = exp.configs()?;
    let naive0 = Built::naive(&scene.prims);
    let primary = generate_rays(scene, &naive0.accel, RayKind::Primary, exp.rays, seed);
    let random = generate_rays(scene, &naive0.accel, RayKind::Random, exp.rays, seed);
    let sample = measure::naive_sample(scene.prims.len(), random.len(), measure::NAIVE_TEST_BUDGET);
    let mut rows = Vec::new();
    let base = |config: &AccelConfig, variant: String, metric: &str| Record {
        experiment: exp.kind.name().into(),
        scene: scene.name.clone(),
        prims: scene.prims.len() as u64,
        accel: config.name().into(),
        params: config.params_string(),
        threads: threads as u32,
        variant,
        error_metric: metric.into(),
        seed,
        ..Record::default()
    };
    for &shift in &SHIFTS {
        let d = Vec3::splat(shift);
        let move_ray = |r: &Ray| Ray {
            origin: r.origin + d,
            ..*r
        };
        let random: Vec<Ray> = random.iter().map(move_ray).collect();
        let kernels: &[TriangleKernel] = match exp.kind {
            Kind::KernelPrecision => &[TriangleKernel::Watertight, TriangleKernel::MollerTrumbore],
            _ => &[],
        };
        for &kernel in kernels {
            let prims = shifted(&scene.prims, shift).with_kernel(kernel);
            for config in &configs {
                let built = AnyAccel::build(config, &prims)?;
                let timed = if config.is_naive() {
                    &random[..sample]
                } else {
                    &random[..]
                };
                let passes = measure::time_trace(
                    &built.accel,
                    timed,
                    Query::Closest,
                    exp.repeats,
                    cap,
                    &pool,
                );
                let wrong = random[..sample]
                    .iter()
                    .filter(|r| {
                        let got = built.accel.closest_hit(r, &mut NoStats);
                        matches!(check_reference(&prims, r, got), RefOutcome::Disagree(_))
                    })
                    .count();
                let kname = match kernel {
                    TriangleKernel::Watertight => "watertight",
                    TriangleKernel::MollerTrumbore => "moller-trumbore",
                };
                let mut row = Record {
                    ray_kind: RayKind::Random.name().into(),
                    rays: timed.len() as u64,
                    sample: Some(sample as u64),
                    error: Some(wrong as f64 / sample.max(1) as f64),
                    ..base(
                        config,
                        format!("kernel={kname},shift={shift}"),
                        "reference_disagreement_rate",
                    )
                };
                row.set_trace(std::slice::from_ref(&passes));
                rows.push(row);
            }
        }
        let prims = shifted(&scene.prims, shift);
        let naive = Built::naive(&prims);
        // Mirror rays leaving each primary hit: a convex sphere or a flat triangle can
        // never legitimately hit itself again, so any such hit is self-intersection.
        let hits: Vec<(u32, Vec3, Vec3, Vec3)> = primary
            .iter()
            .map(move_ray)
            .filter_map(|r| {
                let h = naive.accel.closest_hit(&r, &mut NoStats)?;
                let p = prims.hit_point(&r, &h);
                let n = prims.normal(&h, p);
                let n = if n.dot(r.dir) < 0.0 { n } else { -n };
                Some((h.prim, p, n, r.dir - 2.0 * r.dir.dot(n) * n))
            })
            .collect();
        let methods = match exp.kind {
            Kind::OffsetEpsilon => vec![
                (
                    "error-bounded",
                    Box::new(offset_ray_origin) as Box<dyn Fn(Vec3, Vec3) -> Vec3>,
                ),
                (
                    "fixed",
                    Box::new(|p, n| offset_fixed(p, n, DEFAULT_FIXED_EPSILON)),
                ),
            ],
            _ => Vec::new(),
        };
        for (method, offset) in methods {
            let rays: Vec<Ray> = hits
                .iter()
                .map(|&(_, p, n, r)| Ray::new(offset(p, n), r))
                .collect();
            for config in &configs {
                let built = AnyAccel::build(config, &prims)?;
                let n = if config.is_naive() {
                    sample.min(rays.len())
                } else {
                    rays.len()
                };
                let passes = measure::time_trace(
                    &built.accel,
                    &rays[..n],
                    Query::Closest,
                    exp.repeats,
                    cap,
                    &pool,
                );
                let self_hits = hits[..n]
                    .iter()
                    .zip(&rays)
                    .filter(|((prim, ..), r)| {
                        built
                            .accel
                            .closest_hit(r, &mut NoStats)
                            .is_some_and(|h| h.prim == *prim)
                    })
                    .count();
                let mut row = Record {
                    ray_kind: RayKind::Secondary.name().into(),
                    rays: n as u64,
                    error: Some(self_hits as f64 / n.max(1) as f64),
                    ..base(
                        config,
                        format!("offset={method},shift={shift}"),
                        "self_hit_rate",
                    )
                };
                row.set_trace(std::slice::from_ref(&passes));
                rows.push(row);
            }
        }
    }
    Ok(rows)
}
