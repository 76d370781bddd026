//! The renderer side of the suite: render time against image error over the termination
//! criteria (against a deep, unterminated reference render), and the ablation of the skip
//! rules (time with and without them, the images asserted identical).

use crate::cost;
use crate::record::Record;
use crate::spec::{Experiment, Kind};
use crate::timing::{self, Pass, Schedule};
use anyhow::{Context, Result, bail};
use cpu_time::ProcessTime;
use raylab_accel::AnyAccel;
use raylab_render::{Image, Render, RenderOptions, SkipRules, render};
use raylab_scene::Scene;
use std::time::Duration;

/// Depth limits and strength cut-offs swept for the time-against-error view.
const DEPTHS: [u32; 5] = [1, 2, 3, 5, 8];
const CUTOFFS: [f32; 3] = [0.1, 0.02, 0.002];

/// The reference: as deep as the renderer allows in reasonable time, nothing cut off.
const REFERENCE_DEPTH: u32 = 16;

fn timed_render(
    scene: &Scene,
    accel: &AnyAccel<'_>,
    o: &RenderOptions,
    repeats: usize,
    cap: Duration,
) -> Result<(Render, Vec<Pass>)> {
    // First the render whose image and counts the row reports (and the warm-up), then
    // repeats as every timing gets them: at least as many as give the median a 95%
    // interval, and more until it is within ±3% or the cap is spent.
    let first =
        render(scene, accel, o, &|_| {}).with_context(|| format!("rendering {}", scene.name))?;
    let mut failed = None;
    let passes = timing::interleave(&[()], Schedule::alone(repeats, cap), |_| {
        // The render runs on its own pool: the process's CPU clock sums its workers.
        let cpu = ProcessTime::now();
        match render(scene, accel, o, &|_| {}) {
            Ok(r) => Pass {
                wall: r.elapsed,
                cpu: cpu.elapsed(),
            },
            Err(e) => {
                failed = Some(e);
                Pass::default()
            }
        }
    })
    .pop()
    .unwrap_or_default();
    if let Some(e) = failed {
        return Err(e).with_context(|| format!("rendering {}", scene.name));
    }
    Ok((first, passes))
}

/// Root-mean-square error over the 8-bit sRGB channels, and the PSNR it gives.
pub fn rmse_psnr(a: &Image, b: &Image) -> (f64, f64) {
    let (x, y) = (a.to_rgb8(), b.to_rgb8());
    let n = x.as_raw().len().max(1) as f64;
    let se: f64 = x
        .as_raw()
        .iter()
        .zip(y.as_raw())
        .map(|(&p, &q)| (p as f64 - q as f64).powi(2))
        .sum();
    let rmse = (se / n).sqrt();
    let psnr = if rmse == 0.0 {
        f64::INFINITY
    } else {
        20.0 * (255.0 / rmse).log10()
    };
    (rmse, psnr)
}

/// Rays a render traces per pixel, for its estimated cost: `builtin:spheres`, with its
/// two lights, mirror and glass, traced 3.1 at depth 5 in `results/default/`.
const RAYS_PER_PIXEL: u128 = 3;

/// The estimated cost (`crate::cost`) of [`measure`] on a scene of `prims` primitives:
/// every structure built once and each of the experiment's renders timed through it.
pub fn cost(exp: &Experiment, prims: usize, threads: usize) -> Result<u128> {
    let renders = match exp.kind {
        Kind::RenderTermination => 1 + DEPTHS.len() * CUTOFFS.len(),
        // Skips on, each rule off alone, all off.
        _ => 2 + SkipRules::NAMES.len(),
    } as u128;
    let [width, height] = exp.image_size;
    let rays = (u128::from(width) * u128::from(height) * RAYS_PER_PIXEL) as usize;
    let schedule = Schedule::alone(exp.repeats, Duration::from_secs_f64(exp.cell_seconds));
    Ok(exp
        .configs()?
        .iter()
        .map(|c| {
            let one = cost::trace(c, prims, rays, threads);
            // The first render of each, whose image the row reports, then its timing.
            cost::build(c, prims) + renders * (one + cost::timed(&schedule, one))
        })
        .sum())
}

/// Rows of a `render-termination` or `ablation` experiment on one scene.
pub fn measure(scene: &Scene, exp: &Experiment, threads: usize, seed: u64) -> Result<Vec<Record>> {
    let [width, height] = exp.image_size;
    let mut base = RenderOptions::new(width, height);
    base.threads = threads;
    let mut rows = Vec::new();
    let cap = Duration::from_secs_f64(exp.cell_seconds);
    for config in exp.configs()? {
        let built = AnyAccel::build(&config, &scene.prims)?;
        let row = |variant: String, r: &Render, t: &Vec<Pass>, metric: &str, error: Option<f64>| {
            let t = std::slice::from_ref(t);
            let median = timing::wall(t).map_or(0.0, |w| w.median);
            let mut row = Record {
                experiment: exp.kind.name().into(),
                scene: scene.name.clone(),
                prims: scene.prims.len() as u64,
                accel: config.name().into(),
                params: config.params_string(),
                ray_kind: "render".into(),
                rays: r.stats.total_rays(),
                threads: r.threads as u32,
                variant,
                build_ms: Some(built.info.build_time.as_secs_f64() * 1e3),
                mrays_per_s: (median > 0.0).then(|| r.stats.total_rays() as f64 / (median * 1e3)),
                error_metric: metric.into(),
                error,
                seed,
                ..Record::default()
            };
            row.set_trace(t);
            row
        };
        match exp.kind {
            Kind::RenderTermination => {
                let reference = RenderOptions {
                    max_depth: REFERENCE_DEPTH,
                    min_strength: 0.0,
                    ..base
                };
                let (truth, t) = timed_render(scene, &built.accel, &reference, 1, cap)?;
                rows.push(row(
                    format!("reference depth={REFERENCE_DEPTH}"),
                    &truth,
                    &t,
                    "rmse",
                    Some(0.0),
                ));
                for depth in DEPTHS {
                    for cutoff in CUTOFFS {
                        let o = RenderOptions {
                            max_depth: depth,
                            min_strength: cutoff,
                            ..base
                        };
                        let (r, t) = timed_render(scene, &built.accel, &o, exp.repeats, cap)?;
                        let (rmse, psnr) = rmse_psnr(&r.image, &truth.image);
                        let v = format!("depth={depth} cutoff={cutoff}");
                        rows.push(row(v.clone(), &r, &t, "rmse", Some(rmse)));
                        rows.push(row(v, &r, &t, "psnr_db", psnr.is_finite().then_some(psnr)));
                    }
                }
            }
            Kind::Ablation => {
                let (on, t_on) = timed_render(scene, &built.accel, &base, exp.repeats, cap)?;
                let identical = Some(0);
                rows.push(Record {
                    mismatches: identical,
                    ..row("skips on".into(), &on, &t_on, "", None)
                });
                // Each rule off alone, then all of them: every image must be the same.
                let ablated = SkipRules::NAMES
                    .into_iter()
                    .map(|name| {
                        let rules = SkipRules::ALL.without(name).expect("a known rule");
                        (format!("no {name}"), rules)
                    })
                    .chain([("skips off".to_owned(), SkipRules::NONE)]);
                for (variant, skips) in ablated {
                    let o = RenderOptions { skips, ..base };
                    let (r, t) = timed_render(scene, &built.accel, &o, exp.repeats, cap)?;
                    if !on.image.bit_identical(&r.image) {
                        bail!(
                            "{}: turning off the skip rules ({variant}) changed the image with {}",
                            scene.name,
                            config.label()
                        );
                    }
                    rows.push(Record {
                        mismatches: identical,
                        ..row(variant, &r, &t, "", None)
                    });
                }
            }
            _ => bail!("{} is not a render experiment", exp.kind.name()),
        }
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use raylab_geom::Vec3;

    #[test]
    fn identical_images_have_zero_error_and_infinite_psnr() {
        let a = Image::new(2, 1, vec![Vec3::ZERO, Vec3::ONE]);
        assert_eq!(rmse_psnr(&a, &a), (0.0, f64::INFINITY));
        let b = Image::new(2, 1, vec![Vec3::ZERO, Vec3::ZERO]);
        let (rmse, psnr) = rmse_psnr(&a, &b);
        assert!((rmse - 255.0 / 2f64.sqrt()).abs() < 1e-9, "{rmse}");
        assert!((psnr - 20.0 * 2f64.sqrt().log10()).abs() < 1e-9, "{psnr}");
    }

    #[test]
    fn ablation_rows_report_identical_images_and_fewer_rays() {
        let scene = raylab_datasets::resolve("builtin:spheres").unwrap();
        let exp = Experiment {
            kind: Kind::Ablation,
            name: None,
            scenes: vec![],
            sizes: vec![],
            structures: vec!["naive".into()],
            ray_kinds: vec![],
            rays: 1000,
            image_size: [64, 48],
            repeats: 1,
            cell_seconds: 0.0,
            rel_to: "bvh".into(),
            naive_tests: 1_000_000,
            threads: vec![1],
            blocks: 1,
            pass_rays: 1,
            block_rounds: 1,
        };
        let rows = measure(&scene, &exp, 1, 1).unwrap();
        let variants: Vec<&str> = rows.iter().map(|r| r.variant.as_str()).collect();
        assert_eq!(
            variants,
            [
                "skips on",
                "no zero-coefficient",
                "no light-behind",
                "no early-exit",
                "no unfiltered",
                "skips off"
            ]
        );
        assert!(rows.iter().all(|r| r.mismatches == Some(0)));
        let rays = |v: &str| rows.iter().find(|r| r.variant == v).unwrap().rays;
        // The spheres scene has zero coefficients and lights behind surfaces, so those
        // two rules each save rays alone; the shadow rules save work, not rays.
        assert!(rays("no zero-coefficient") > rays("skips on"));
        assert!(rays("no light-behind") > rays("skips on"));
        assert_eq!(rays("no early-exit"), rays("skips on"));
        assert!(rays("skips off") > rays("no zero-coefficient").max(rays("no light-behind")));
    }
}
