//! The renderer side of the suite: `render-termination`, render time against image
//! error over the termination criteria, and `ablation`, the skip rules (time with and
//! without them, the images asserted identical).
//!
//! **render-termination.** Each scene is rendered at every setting of [`DEPTHS`] ×
//! [`CUTOFFS`] (the depth limit and the strength below which a secondary ray is not
//! traced: `RenderOptions::max_depth` and `min_strength`, Hall & Greenberg 1983's
//! adaptive tree depth) and at the [`REFERENCE`] setting, through each of the
//! experiment's structures on the piece's threads. The renders of one scene and
//! structure are timed together, round robin (`crate::timing::interleave`), so that a
//! slow spell of the machine lands on all of them alike and their time ratios are fair;
//! the image and ray counts are those of each setting's warm-up pass, since a render's
//! bits do not depend on the pass. Every render gives two rows with the same timings,
//! `rays` (every ray it traced: primary, shadow, reflection and refraction) and variant
//! `depth=D,cutoff=C` (`reference,depth=32,cutoff=1e-7` for the reference), which differ
//! in `error_metric`:
//!
//! - `rmse_linear`: the root-mean-square difference from the reference over the
//!   linear-radiance channels of all pixels, nothing clamped; lower is better.
//! - `psnr_db`: the PSNR of the 8-bit sRGB images, `20·log10(255 / RMSE)` over their
//!   channels; higher is better. An 8-bit image equal to the reference's has an
//!   infinite PSNR, which a number in a CSV cannot carry without breaking its readers:
//!   such a row's `error` is **empty**, and only such a row's, since every render of the
//!   experiment is measured, so an empty `psnr_db` means "identical in 8 bits", never
//!   "not measured". Its `rmse_linear` row still says how far its linear radiance is.
//!
//! Beside the CSV, every setting's **error image** is written to
//! `<experiment>/<scene>/<variant>.png` ([`error_image_path`]): per pixel, the largest
//! channel difference from the reference in linear radiance, on viridis over a log scale
//! from [`ERROR_FLOOR`] to [`ERROR_TOP`], the same for every scene and setting, so that
//! any two images compare. They are written into the run's staging directory and
//! published with it.

use crate::cost;
use crate::record::Record;
use crate::report::short_scene;
use crate::spec::{Experiment, Kind};
use crate::timing::{self, Pass, Schedule};
use anyhow::{Context, Result, bail};
use cpu_time::ProcessTime;
use raylab_accel::{AccelConfig, AnyAccel};
use raylab_render::{Image, Render, RenderOptions, SkipRules, encode_png, render, scaled_map};
use raylab_scene::Scene;
use std::fmt::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Depth limits swept by `render-termination`: from direct light and one bounce to more
/// than three times the renderer's default of 5, where the deepest scenes still change.
const DEPTHS: [u32; 8] = [1, 2, 3, 4, 6, 8, 12, 16];

/// Strength cut-offs swept by `render-termination`, down to none at all.
const CUTOFFS: [f32; 4] = [0.1, 0.01, 0.001, 0.0];

/// One termination setting: the depth limit and the strength cut-off.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Setting {
    depth: u32,
    cutoff: f32,
}

/// What every setting is compared with: twice the deepest setting, and a cut-off far
/// below anything an 8-bit image can show, rather than none.
///
/// Uncut, the ray trees grow exponentially with depth: each hit on glass spawns two
/// rays, and in the glass-and-mirror scenes of the study most rays meet glass again, so
/// a depth-32 render without a cut-off is beyond what a study can render at its sizes.
/// A ray cut at 1e-7 carries less than 1e-7 of its pixel's weight, while the finest step
/// of 8-bit sRGB, at black, is 1/(255·12.92) ≈ 3.0e-4 of linear radiance: one cut
/// subtree would need a radiance of about 3000 to move a pixel by one step, where the
/// pixels of these scenes stay below 2. Many small cuts add up, and their
/// count has no bound short of the tree's size, so this is an argument rather than a
/// proof: the test `the_reference_cut_off_is_below_what_8_bits_show` renders scenes with
/// and without it and finds their difference below half of that step.
///
/// Errors are against this render, not the limit of infinite depth: where mirrors of
/// reflectance 0.8 face each other, a path still carries 0.8^32 ≈ 8e-4 of its pixel's
/// weight at depth 32.
const REFERENCE: Setting = Setting {
    depth: 32,
    cutoff: 1e-7,
};

/// Error images' colour scale starts here: half the finest step of 8-bit sRGB in linear
/// radiance (at black, where the curve is steepest), a difference no 8-bit pixel shows
/// by more than rounding. Smaller differences, and none, are the bottom colour.
pub const ERROR_FLOOR: f32 = 1.0 / (2.0 * 255.0 * 12.92);

/// Error images' colour scale ends here, the radiance of white; larger differences are
/// the top colour.
pub const ERROR_TOP: f32 = 1.0;

impl Setting {
    /// The options of a render at this setting.
    fn options(self, base: RenderOptions) -> RenderOptions {
        RenderOptions {
            max_depth: self.depth,
            min_strength: self.cutoff,
            ..base
        }
    }

    /// `depth=D,cutoff=C`, as rows name it: the cut-off as Rust prints it, or in
    /// exponent form below 1e-3 (`1e-7`, not `0.0000001`).
    fn variant(self) -> String {
        let cutoff = if self.cutoff == 0.0 || self.cutoff >= 1e-3 {
            format!("{}", self.cutoff)
        } else {
            format!("{:e}", self.cutoff)
        };
        format!("depth={},cutoff={cutoff}", self.depth)
    }
}

/// The reference's variant: `reference,` and its setting's.
fn reference_variant() -> String {
    format!("reference,{}", REFERENCE.variant())
}

/// Reads a row's variant back: the depth, the cut-off as written (a number) and whether
/// it is the reference; `None` for a variant of another form.
fn parse_variant(v: &str) -> Option<(u32, &str, bool)> {
    let (reference, rest) = match v.strip_prefix("reference,") {
        Some(rest) => (true, rest),
        None => (false, v),
    };
    let (depth, cutoff) = rest.split_once(',')?;
    let depth = depth.strip_prefix("depth=")?.parse().ok()?;
    let cutoff = cutoff.strip_prefix("cutoff=")?;
    cutoff.parse::<f64>().ok()?;
    Some((depth, cutoff, reference))
}

/// The renders of a `render-termination` scene, reference first.
fn settings() -> Vec<Setting> {
    let sweep = DEPTHS
        .iter()
        .flat_map(|&depth| CUTOFFS.iter().map(move |&cutoff| Setting { depth, cutoff }));
    std::iter::once(REFERENCE).chain(sweep).collect()
}

/// Renders every one of `options` round robin (`timing::interleave`, so pass r of each
/// is one pair): per option, the image and counts of its first render (the warm-up),
/// which the rows report, and its timed passes.
fn timed_renders(
    scene: &Scene,
    accel: &AnyAccel<'_>,
    options: &[RenderOptions],
    repeats: usize,
    cap: Duration,
) -> Result<(Vec<Render>, Vec<Vec<Pass>>)> {
    let mut first: Vec<Option<Render>> = vec![None; options.len()];
    let mut failed = None;
    let items: Vec<usize> = (0..options.len()).collect();
    let passes = timing::interleave(&items, Schedule::alone(repeats, cap), |&i| {
        if failed.is_some() {
            return Pass::default();
        }
        // The render runs on its own pool: the process's CPU clock sums its workers.
        let cpu = ProcessTime::now();
        match render(scene, accel, &options[i], &|_| {}) {
            Ok(r) => {
                let pass = Pass {
                    wall: r.elapsed,
                    cpu: cpu.elapsed(),
                };
                first[i].get_or_insert(r);
                pass
            }
            Err(e) => {
                failed = Some(e);
                Pass::default()
            }
        }
    });
    if let Some(e) = failed {
        return Err(e).with_context(|| format!("rendering {}", scene.name));
    }
    let renders = first
        .into_iter()
        .collect::<Option<_>>()
        .context("a render was never made")?;
    Ok((renders, passes))
}

/// Root-mean-square difference of two images of one size over their linear-radiance
/// channels, nothing clamped.
fn rmse_linear(a: &Image, b: &Image) -> f64 {
    let mut se = 0.0;
    for y in 0..a.height() {
        for x in 0..a.width() {
            let d = (a.pixel(x, y) - b.pixel(x, y)).as_dvec3();
            se += d.length_squared();
        }
    }
    let n = 3 * a.width() as usize * a.height() as usize;
    (se / n.max(1) as f64).sqrt()
}

/// The PSNR in dB of `a`'s 8-bit sRGB image against `b`'s, `20·log10(255 / RMSE)`;
/// `None` when the two are equal, where it is infinite.
fn psnr_db(a: &Image, b: &Image) -> Option<f64> {
    let (x, y) = (a.to_rgb8(), b.to_rgb8());
    let n = x.as_raw().len().max(1) as f64;
    let se: f64 = x
        .as_raw()
        .iter()
        .zip(y.as_raw())
        .map(|(&p, &q)| (f64::from(p) - f64::from(q)).powi(2))
        .sum();
    (se > 0.0).then(|| 20.0 * (255.0 / (se / n).sqrt()).log10())
}

/// Where an error image's colour scale puts a difference `d`: 0 at [`ERROR_FLOOR`] and
/// below, 1 at [`ERROR_TOP`] and above, logarithmic between; a NaN, which no render
/// should make, at the top, where it shows.
fn error_place(d: f32) -> f32 {
    if d.is_nan() {
        return 1.0;
    }
    if d <= ERROR_FLOOR {
        return 0.0;
    }
    ((d / ERROR_FLOOR).log10() / (ERROR_TOP / ERROR_FLOOR).log10()).min(1.0)
}

/// The error image of `a` against `reference` (of one size), as PNG: per pixel the
/// largest channel difference in linear radiance, placed by [`error_place`].
fn error_image(a: &Image, reference: &Image) -> Result<Vec<u8>> {
    let (w, h) = (a.width(), a.height());
    let diffs: Vec<f32> = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| (a.pixel(x, y) - reference.pixel(x, y)).abs().max_element())
        .collect();
    let map = scaled_map(&diffs, w, h, |&d| error_place(d));
    encode_png(&map).context("cannot encode an error image")
}

/// A scene's folder among the error images: its name as tables show it, every character
/// other than a letter, digit or one of `.,=+-` made `_` (`balls_materials=glass-mirror`).
fn scene_folder(scene: &str) -> String {
    short_scene(scene)
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || ".,=+-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// The error image of `variant` on `scene` in experiment `stem`'s results, relative to
/// the output directory: `<stem>/<scene folder>/<variant>.png`.
fn error_image_path(stem: &str, scene: &str, variant: &str) -> PathBuf {
    Path::new(stem)
        .join(scene_folder(scene))
        .join(format!("{variant}.png"))
}

/// Copies the error images that the run in `from` wrote for `exp` (a `render-termination`
/// experiment; nothing for other kinds) into `to`, beside the ones there: how
/// `raylab merge` gathers those of every shard, each of which holds its own pieces'.
/// An image two parts both hold (one scene at two thread counts) is the same bits.
pub fn copy_images(exp: &Experiment, from: &Path, to: &Path) -> Result<()> {
    fn copy_tree(from: &Path, to: &Path) -> Result<()> {
        std::fs::create_dir_all(to).with_context(|| format!("cannot create '{}'", to.display()))?;
        let entries =
            std::fs::read_dir(from).with_context(|| format!("cannot read '{}'", from.display()))?;
        for entry in entries {
            let entry = entry.with_context(|| format!("cannot read '{}'", from.display()))?;
            let (src, dst) = (entry.path(), to.join(entry.file_name()));
            if src.is_dir() {
                copy_tree(&src, &dst)?;
            } else {
                std::fs::copy(&src, &dst).with_context(|| {
                    format!("cannot copy '{}' to '{}'", src.display(), dst.display())
                })?;
            }
        }
        Ok(())
    }
    let folder = from.join(exp.stem());
    if exp.kind != Kind::RenderTermination || !folder.is_dir() {
        return Ok(());
    }
    copy_tree(&folder, &to.join(exp.stem()))
}

/// Rays per pixel at each setting of `render-termination` (rows [`DEPTHS`], columns
/// [`CUTOFFS`]), rounded up: those of `builtin:teapot-mirror-box` at 40×30, the deepest
/// trees of the study's scenes, so an upper estimate for the others. The test
/// `the_cost_table_follows_the_renderer` keeps it honest.
const TERMINATION_RAYS_PER_PIXEL: [[u128; 4]; 8] = [
    [6, 6, 6, 6],
    [9, 10, 10, 10],
    [12, 14, 14, 14],
    [15, 18, 18, 19],
    [21, 26, 28, 30],
    [27, 36, 40, 47],
    [35, 56, 67, 104],
    [35, 69, 96, 222],
];

/// Rays per pixel of the [`REFERENCE`] render, measured as the table's.
const REFERENCE_RAYS_PER_PIXEL: u128 = 803;

/// A render's rays through a structure other than naive cost this many times less than
/// `cost::trace` says, which is fitted to random rays through soups: in the committed
/// study (`results/study/scenes.csv`, one thread), `bvh` traced the renderer's primary,
/// shadow, reflection and refraction rays of `balls`, `teapot` and `whitted` in 3 to 40
/// ns per level of log2 of the primitives, about 10 at the median, a twentieth of
/// `cost::trace`'s 200; the divisor is half of that, leaving as much again for shading,
/// which no committed result measures apart. Naive's model (a test per primitive) fits
/// renders as it is.
const RENDER_RAY_DIVISOR: u128 = 10;

/// Rays an `ablation` render traces per pixel, for its estimated cost: `builtin:spheres`,
/// with its two lights, mirror and glass, traced 3.1 at depth 5 in `results/default/`.
const ABLATION_RAYS_PER_PIXEL: u128 = 3;

/// The estimated cost (`crate::cost`) of [`measure`] on a scene of `prims` primitives:
/// every structure built once and the experiment's renders timed through it.
pub fn cost(exp: &Experiment, prims: usize, threads: usize) -> Result<u128> {
    let [width, height] = exp.image_size;
    let pixels = u128::from(width) * u128::from(height);
    let schedule = Schedule::alone(exp.repeats, Duration::from_secs_f64(exp.cell_seconds));
    let one = |c: &AccelConfig, per_pixel: u128| {
        let t = cost::trace(c, prims, (pixels * per_pixel) as usize, threads);
        if c.is_naive() {
            t
        } else {
            t / RENDER_RAY_DIVISOR
        }
    };
    Ok(exp
        .configs()?
        .iter()
        .map(|c| {
            let timing = match exp.kind {
                // One round renders every setting and the reference; its warm-up gives
                // the images.
                Kind::RenderTermination => {
                    let sweep: u128 = TERMINATION_RAYS_PER_PIXEL
                        .iter()
                        .flatten()
                        .map(|&n| one(c, n))
                        .sum();
                    cost::timed(&schedule, sweep + one(c, REFERENCE_RAYS_PER_PIXEL))
                }
                // One round renders skips on, each rule off alone and all off.
                _ => {
                    let renders = 2 + SkipRules::NAMES.len() as u128;
                    cost::timed(&schedule, renders * one(c, ABLATION_RAYS_PER_PIXEL))
                }
            };
            cost::build(c, prims) + timing
        })
        .sum())
}

/// What every row of one scene and structure shares.
struct RowBase<'a> {
    exp: &'a Experiment,
    scene: &'a Scene,
    config: &'a AccelConfig,
    build_ms: f64,
    seed: u64,
}

impl RowBase<'_> {
    /// The row of render `r` at `variant`, timed by `passes`, with an error measure.
    fn row(
        &self,
        variant: String,
        r: &Render,
        passes: &[Pass],
        metric: &str,
        error: Option<f64>,
    ) -> Record {
        let blocks = [passes.to_vec()];
        let median = timing::wall(&blocks).map_or(0.0, |w| w.median);
        let rays = r.stats.total_rays();
        let mut row = Record {
            experiment: self.exp.kind.name().into(),
            scene: self.scene.name.clone(),
            prims: self.scene.prims.flat_len() as u64,
            accel: self.config.name().into(),
            params: self.config.params_string(),
            ray_kind: "render".into(),
            rays,
            threads: r.threads as u32,
            variant,
            build_ms: Some(self.build_ms),
            mrays_per_s: (median > 0.0).then(|| rays as f64 / (median * 1e3)),
            error_metric: metric.into(),
            error,
            seed: self.seed,
            ..Record::default()
        };
        row.set_trace(&blocks);
        row
    }
}

/// Rows of a `render-termination` or `ablation` experiment on one scene, on `threads`
/// workers; a `render-termination` experiment writes its error images under `out`.
pub fn measure(
    scene: &Scene,
    exp: &Experiment,
    threads: usize,
    seed: u64,
    out: &Path,
) -> Result<Vec<Record>> {
    let [width, height] = exp.image_size;
    let mut base = RenderOptions::new(width, height);
    base.threads = threads;
    let mut rows = Vec::new();
    for (c, config) in exp.configs()?.iter().enumerate() {
        let built = AnyAccel::build(config, &scene.prims)?;
        let at = RowBase {
            exp,
            scene,
            config,
            build_ms: built.info.build_time.as_secs_f64() * 1e3,
            seed,
        };
        match exp.kind {
            Kind::RenderTermination => {
                // Every structure renders the same bits: the first one's images stand
                // for all.
                let images = (c == 0).then_some(out);
                rows.extend(termination(&at, &built.accel, base, images)?);
            }
            Kind::Ablation => rows.extend(ablation(&at, &built.accel, base)?),
            _ => bail!("{} is not a render experiment", exp.kind.name()),
        }
    }
    Ok(rows)
}

/// The rows of every termination setting and the reference through `accel`, all timed
/// round robin; the error images go under `images` when given.
fn termination(
    at: &RowBase<'_>,
    accel: &AnyAccel<'_>,
    base: RenderOptions,
    images: Option<&Path>,
) -> Result<Vec<Record>> {
    let (exp, scene) = (at.exp, at.scene);
    let settings = settings();
    let options: Vec<RenderOptions> = settings.iter().map(|s| s.options(base)).collect();
    let cap = Duration::from_secs_f64(exp.cell_seconds);
    let (renders, passes) = timed_renders(scene, accel, &options, exp.repeats, cap)?;
    let truth = &renders[0].image;
    let reference = reference_variant();
    let mut rows = Vec::new();
    for (i, (r, t)) in renders.iter().zip(&passes).enumerate() {
        let variant = if i == 0 {
            reference.clone()
        } else {
            settings[i].variant()
        };
        // The settings were timed round by round, so each render's time is paired
        // with the reference's of the same round, as every experiment's ratios are: the
        // share of the reference's cost that a setting takes.
        let rel = timing::paired(std::slice::from_ref(t), 1.0, &passes[..1], 1.0);
        let rmse = rmse_linear(&r.image, truth);
        for (metric, error) in [
            ("rmse_linear", Some(rmse)),
            ("psnr_db", psnr_db(&r.image, truth)),
        ] {
            let mut row = at.row(variant.clone(), r, t, metric, error);
            row.set_rel(&reference, rel);
            rows.push(row);
        }
        if let Some(dir) = images
            && i > 0
        {
            let path = dir.join(error_image_path(&exp.stem(), &scene.name, &variant));
            crate::output::create_parent_dirs(&path)?;
            crate::output::AtomicFile::create(&path)?.commit(&error_image(&r.image, truth)?)?;
        }
    }
    Ok(rows)
}

/// The rows of the ablation through `accel`: skips on, each rule off alone, all off,
/// timed round robin, each paired with skips on of the same round.
fn ablation(at: &RowBase<'_>, accel: &AnyAccel<'_>, base: RenderOptions) -> Result<Vec<Record>> {
    let (exp, scene) = (at.exp, at.scene);
    let reference = "skips on";
    let variants: Vec<(String, SkipRules)> = std::iter::once((reference.to_owned(), base.skips))
        .chain(SkipRules::NAMES.into_iter().map(|name| {
            let rules = SkipRules::ALL.without(name).expect("a known rule");
            (format!("no {name}"), rules)
        }))
        .chain([("skips off".to_owned(), SkipRules::NONE)])
        .collect();
    let options: Vec<RenderOptions> = variants
        .iter()
        .map(|&(_, skips)| RenderOptions { skips, ..base })
        .collect();
    let cap = Duration::from_secs_f64(exp.cell_seconds);
    let (renders, passes) = timed_renders(scene, accel, &options, exp.repeats, cap)?;
    let on = &renders[0].image;
    let mut rows = Vec::new();
    for (((variant, _), r), t) in variants.into_iter().zip(&renders).zip(&passes) {
        // Every rule only skips work whose result is known: any change to the image is
        // a bug in a rule, not a measurement.
        if !on.bit_identical(&r.image) {
            bail!(
                "{}: turning off the skip rules ({variant}) changed the image with {}",
                scene.name,
                at.config.label()
            );
        }
        let rel = timing::paired(std::slice::from_ref(t), 1.0, &passes[..1], 1.0);
        let mut row = Record {
            mismatches: Some(0),
            ..at.row(variant, r, t, "", None)
        };
        row.set_rel(reference, rel);
        rows.push(row);
    }
    Ok(rows)
}

/// One render of a termination table.
#[derive(Debug, Default)]
struct Line {
    depth: u32,
    cutoff: String,
    reference: bool,
    variant: String,
    rays: u64,
    /// Median wall time and its interval, in milliseconds.
    time: Option<(f64, f64, f64)>,
    /// The paired ratio to the reference render's time, and its interval.
    rel: Option<(f64, f64, f64)>,
    rmse: Option<f64>,
    /// `Some(None)`: an 8-bit image equal to the reference's, of infinite PSNR.
    psnr: Option<Option<f64>>,
}

/// Which of `points` (time, error, lower error better) no other point beats: none has
/// both a time and an error at most as large, one of them smaller. A point without a
/// value is on no front.
fn pareto(points: &[Option<(f64, f64)>]) -> Vec<bool> {
    points
        .iter()
        .map(|p| {
            p.is_some_and(|(t, e)| {
                !points
                    .iter()
                    .flatten()
                    .any(|&(ot, oe)| ot <= t && oe <= e && (ot < t || oe < e))
            })
        })
        .collect()
}

/// A number for the table, to three significant digits or so.
fn num(x: f64) -> String {
    let a = x.abs();
    match a {
        _ if x == 0.0 => "0".into(),
        _ if a >= 100.0 => format!("{x:.0}"),
        _ if a >= 10.0 => format!("{x:.1}"),
        _ if a >= 1.0 => format!("{x:.2}"),
        _ if a >= 0.1 => format!("{x:.3}"),
        _ if a >= 0.01 => format!("{x:.4}"),
        _ => format!("{x:.2e}"),
    }
}

/// The `render-termination` table of the report, from its rows alone: per scene,
/// structure and thread count, one line per setting and one for the reference, with
/// rays traced, the time median and its 95% interval, both errors, whether the setting
/// is on the Pareto front of time against RMSE (both lower better) and of time against
/// PSNR (higher better; an identical image's infinite PSNR beats every finite one), and
/// a link to its error image under `images` (the experiment's folder of them).
pub fn termination_table(rows: &[Record], images: &str) -> String {
    // Groups in the order of the rows, lines in the order of their first row.
    let mut groups: Vec<((String, String, u32), Vec<Line>)> = Vec::new();
    // Bare structure names where each appears in one configuration, as other tables.
    let name_of = crate::plot::short_labels(rows);
    for r in rows.iter().filter(|r| r.skipped.is_empty()) {
        let Some((depth, cutoff, reference)) = parse_variant(&r.variant) else {
            continue;
        };
        let key = (r.scene.clone(), name_of(r), r.threads);
        let g = match groups.iter().position(|(k, _)| *k == key) {
            Some(g) => g,
            None => {
                groups.push((key, Vec::new()));
                groups.len() - 1
            }
        };
        let lines = &mut groups[g].1;
        let l = match lines.iter().position(|l| l.variant == r.variant) {
            Some(l) => l,
            None => {
                lines.push(Line {
                    depth,
                    cutoff: cutoff.to_owned(),
                    reference,
                    variant: r.variant.clone(),
                    rays: r.rays,
                    ..Line::default()
                });
                lines.len() - 1
            }
        };
        let line = &mut lines[l];
        if let (Some(m), Some(lo), Some(hi)) =
            (r.trace_ms_median, r.trace_ms_ci_lo, r.trace_ms_ci_hi)
        {
            line.time = Some((m, lo, hi));
        }
        if let (Some(m), Some(lo), Some(hi)) = (r.rel_median, r.rel_ci_lo, r.rel_ci_hi) {
            line.rel = Some((m, lo, hi));
        }
        match r.error_metric.as_str() {
            "rmse_linear" => line.rmse = r.error,
            "psnr_db" => line.psnr = Some(r.error),
            _ => {}
        }
    }
    let mut out = String::new();
    for ((scene, accel, threads), lines) in &groups {
        let time = |l: &Line| l.time.map(|t| t.0);
        let by_rmse: Vec<_> = lines.iter().map(|l| time(l).zip(l.rmse)).collect();
        // Higher PSNR is better: negated, it is an error like the RMSE.
        let by_psnr: Vec<_> = lines
            .iter()
            .map(|l| time(l).zip(l.psnr.map(|p| -p.unwrap_or(f64::INFINITY))))
            .collect();
        let (front_rmse, front_psnr) = (pareto(&by_rmse), pareto(&by_psnr));
        let _ = writeln!(
            out,
            "**{}** ({}, {threads} thread(s)):\n\n| depth | cut-off | rays | time ms (95% CI) | time ÷ reference (95% CI) | RMSE linear | PSNR dB | front: time–RMSE | front: time–PSNR | error image |\n|---:|---:|---:|---|---|---:|---:|:---:|:---:|---|",
            short_scene(scene),
            accel,
        );
        for (i, l) in lines.iter().enumerate() {
            let depth = if l.reference {
                format!("{} (reference)", l.depth)
            } else {
                l.depth.to_string()
            };
            let interval = |t: Option<(f64, f64, f64)>| {
                t.map_or(String::new(), |(m, lo, hi)| {
                    format!("{} ({}–{})", num(m), num(lo), num(hi))
                })
            };
            let (time, rel) = (interval(l.time), interval(l.rel));
            let psnr = match l.psnr {
                Some(Some(p)) => format!("{p:.1}"),
                Some(None) => "∞".into(),
                None => String::new(),
            };
            let mark = |on: bool| if on { "yes" } else { "" };
            let image = if l.reference {
                String::new()
            } else {
                let path = error_image_path(images, scene, &l.variant);
                format!("[png]({})", path.display())
            };
            let _ = writeln!(
                out,
                "| {depth} | {} | {} | {time} | {rel} | {} | {psnr} | {} | {} | {image} |",
                l.cutoff,
                l.rays,
                l.rmse.map_or(String::new(), num),
                mark(front_rmse[i]),
                mark(front_psnr[i]),
            );
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use raylab_geom::Vec3;

    fn experiment(kind: Kind, image_size: [u32; 2]) -> Experiment {
        Experiment {
            image_size,
            ..crate::spec::tests::experiment(kind)
        }
    }

    #[test]
    fn rmse_is_over_linear_channels_and_psnr_over_8_bits() {
        let a = Image::new(2, 1, vec![Vec3::ZERO, Vec3::ONE]);
        assert_eq!(rmse_linear(&a, &a), 0.0);
        assert_eq!(psnr_db(&a, &a), None, "identical: infinite");
        let b = Image::new(2, 1, vec![Vec3::ZERO, Vec3::ZERO]);
        // Three of six channels differ by 1 in linear radiance and by 255 in 8 bits.
        assert_eq!(rmse_linear(&a, &b), 0.5f64.sqrt());
        let psnr = psnr_db(&a, &b).unwrap();
        assert!((psnr - 20.0 * 2f64.sqrt().log10()).abs() < 1e-12, "{psnr}");
        // Nothing is clamped in linear radiance, everything in 8 bits.
        let bright = Image::new(1, 1, vec![Vec3::new(4.0, 1.0, 1.0)]);
        let white = Image::new(1, 1, vec![Vec3::ONE]);
        assert_eq!(rmse_linear(&bright, &white), 3f64.sqrt());
        assert_eq!(psnr_db(&bright, &white), None);
        // The darkest 8-bit step in one channel of three: RMSE 1/√3.
        let step = Image::new(1, 1, vec![Vec3::new(1.0 / (255.0 * 12.92), 0.0, 0.0)]);
        let black = Image::new(1, 1, vec![Vec3::ZERO]);
        let psnr = psnr_db(&step, &black).unwrap();
        assert!(
            (psnr - 20.0 * (255.0 * 3f64.sqrt()).log10()).abs() < 1e-12,
            "{psnr}"
        );
    }

    #[test]
    fn variants_name_the_setting_and_read_back() {
        let s = Setting {
            depth: 4,
            cutoff: 0.01,
        };
        assert_eq!(s.variant(), "depth=4,cutoff=0.01");
        assert_eq!(
            Setting {
                depth: 16,
                cutoff: 0.0
            }
            .variant(),
            "depth=16,cutoff=0"
        );
        assert_eq!(reference_variant(), "reference,depth=32,cutoff=1e-7");
        assert_eq!(
            parse_variant("depth=4,cutoff=0.01"),
            Some((4, "0.01", false))
        );
        assert_eq!(
            parse_variant(&reference_variant()),
            Some((32, "1e-7", true))
        );
        assert_eq!(parse_variant("skips on"), None);
        assert_eq!(parse_variant("depth=4,cutoff=x"), None);
        let all = settings();
        assert_eq!(all.len(), 1 + DEPTHS.len() * CUTOFFS.len());
        assert_eq!(all[0], REFERENCE);
        assert!(all[1..].iter().all(|s| s.depth < REFERENCE.depth));
        assert!(DEPTHS.iter().all(|&d| d <= RenderOptions::MAX_DEPTH_LIMIT));
    }

    #[test]
    fn error_images_put_differences_on_a_log_scale() {
        assert_eq!(error_place(0.0), 0.0);
        assert_eq!(error_place(ERROR_FLOOR), 0.0);
        assert_eq!(error_place(ERROR_TOP), 1.0);
        assert_eq!(error_place(7.0), 1.0);
        assert_eq!(error_place(f32::NAN), 1.0);
        let middle = (ERROR_FLOOR * ERROR_TOP).sqrt();
        assert!((error_place(middle) - 0.5).abs() < 1e-5);
        assert_eq!(
            scene_folder("builtin:balls?materials=glass-mirror"),
            "balls_materials=glass-mirror"
        );
        assert_eq!(scene_folder("real:bunny"), "real_bunny");
        assert_eq!(
            error_image_path(
                "render-termination",
                "builtin:whitted",
                "depth=4,cutoff=0.01"
            ),
            Path::new("render-termination/whitted/depth=4,cutoff=0.01.png")
        );
        let a = Image::new(2, 1, vec![Vec3::ZERO, Vec3::new(0.0, 2.0, 0.5)]);
        let b = Image::new(2, 1, vec![Vec3::ZERO; 2]);
        let png = image::load_from_memory(&error_image(&a, &b).unwrap())
            .unwrap()
            .to_rgb8();
        assert_eq!(png.dimensions(), (2, 1));
        assert_eq!(*png.get_pixel(0, 0), raylab_render::colour_scale(0.0));
        assert_eq!(*png.get_pixel(1, 0), raylab_render::colour_scale(1.0));
    }

    /// Two rows of a synthetic setting: its time and both errors.
    fn synthetic(variant: &str, ms: f64, rmse: f64, psnr: Option<f64>) -> [Record; 2] {
        let row = |metric: &str, error| Record {
            scene: "builtin:whitted".into(),
            accel: "bvh".into(),
            threads: 2,
            variant: variant.into(),
            rays: 1000,
            trace_ms_median: Some(ms),
            trace_ms_ci_lo: Some(ms * 0.9),
            trace_ms_ci_hi: Some(ms * 1.1),
            rel_median: Some(ms / 50.0),
            rel_ci_lo: Some(ms / 50.0 * 0.5),
            rel_ci_hi: Some(ms / 50.0 * 2.0),
            error_metric: metric.into(),
            error,
            ..Record::default()
        };
        [row("rmse_linear", Some(rmse)), row("psnr_db", psnr)]
    }

    #[test]
    fn the_table_marks_the_pareto_fronts_both_ways() {
        let rows: Vec<Record> = [
            synthetic("reference,depth=32,cutoff=1e-7", 50.0, 0.0, None),
            // Fastest: on both fronts.
            synthetic("depth=1,cutoff=0.1", 1.0, 0.3, Some(10.0)),
            // Slower and no better than depth 1 by RMSE, but better by PSNR.
            synthetic("depth=2,cutoff=0.1", 2.0, 0.3, Some(20.0)),
            // Beaten on both by depth 2 (slower, worse on both).
            synthetic("depth=3,cutoff=0.1", 3.0, 0.4, Some(15.0)),
            // Better RMSE than depth 1 and 2, worse PSNR than depth 2.
            synthetic("depth=4,cutoff=0.1", 4.0, 0.1, Some(18.0)),
            // Identical in 8 bits, faster than the reference: it beats the reference by
            // PSNR (infinite for both, and faster), not by RMSE (the reference's is 0).
            synthetic("depth=16,cutoff=0", 40.0, 1e-5, None),
        ]
        .into_iter()
        .flatten()
        .collect();
        let table = termination_table(&rows, "render-termination");
        let marks: Vec<(String, String, String)> = table
            .lines()
            .filter(|l| l.starts_with("| ") && !l.starts_with("| depth"))
            .map(|l| {
                let cells: Vec<&str> = l.split('|').map(str::trim).collect();
                (
                    cells[1].to_owned(),
                    cells[8].to_owned(),
                    cells[9].to_owned(),
                )
            })
            .collect();
        let on = |rmse: bool, psnr: bool| {
            (
                if rmse { "yes" } else { "" }.to_owned(),
                if psnr { "yes" } else { "" }.to_owned(),
            )
        };
        let got: Vec<(&str, (String, String))> = marks
            .iter()
            .map(|(d, r, p)| (d.as_str(), (r.clone(), p.clone())))
            .collect();
        assert_eq!(
            got,
            vec![
                ("32 (reference)", on(true, false)),
                ("1", on(true, true)),
                ("2", on(false, true)),
                ("3", on(false, false)),
                ("4", on(true, false)),
                ("16", on(true, true)),
            ],
            "{table}"
        );
        assert!(
            table.starts_with("**whitted** (bvh, 2 thread(s)):"),
            "{table}"
        );
        assert!(
            table.contains("| 4 | 0.1 | 1000 | 4.00 (3.60–4.40) | 0.0800 (0.0400–0.160) | 0.100 | 18.0 | yes |  | [png](render-termination/whitted/depth=4,cutoff=0.1.png) |"),
            "{table}"
        );
        assert!(table.contains("| 1.00e-5 | ∞ | yes | yes |"), "{table}");
        assert!(table.contains("| 32 (reference) | 1e-7 |"), "{table}");
    }

    #[test]
    fn ablation_rows_report_identical_images_and_fewer_rays() {
        let scene = raylab_datasets::resolve("builtin:spheres").unwrap();
        let exp = experiment(Kind::Ablation, [64, 48]);
        let dir = tempfile::tempdir().unwrap();
        let rows = measure(&scene, &exp, 1, 1, dir.path()).unwrap();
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
        // Timed round robin: every render as often as the others, each pass paired with
        // skips on of the same round, which against itself is exactly 1.
        for r in &rows {
            assert_eq!(r.repeats, rows[0].repeats, "{r:?}");
            assert_eq!(r.rel_to, "skips on", "{r:?}");
            let (lo, m, hi) = (
                r.rel_ci_lo.unwrap(),
                r.rel_median.unwrap(),
                r.rel_ci_hi.unwrap(),
            );
            assert!(0.0 < lo && lo <= m && m <= hi, "{r:?}");
        }
        assert_eq!(
            (rows[0].rel_ci_lo, rows[0].rel_median, rows[0].rel_ci_hi),
            (Some(1.0), Some(1.0), Some(1.0))
        );
        let rays = |v: &str| rows.iter().find(|r| r.variant == v).unwrap().rays;
        // The spheres scene has zero coefficients and lights behind surfaces, so those
        // two rules each save rays alone; the shadow rules save work, not rays.
        assert!(rays("no zero-coefficient") > rays("skips on"));
        assert!(rays("no light-behind") > rays("skips on"));
        assert_eq!(rays("no early-exit"), rays("skips on"));
        assert!(rays("skips off") > rays("no zero-coefficient").max(rays("no light-behind")));
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            0,
            "no images"
        );
    }

    #[test]
    fn termination_rows_errors_and_images_on_the_mirror_box() {
        let scene = raylab_datasets::resolve("builtin:teapot-mirror-box?n=64").unwrap();
        let exp = experiment(Kind::RenderTermination, [16, 12]);
        let dir = tempfile::tempdir().unwrap();
        let rows = measure(&scene, &exp, 2, 1, dir.path()).unwrap();
        assert_eq!(rows.len(), 2 * settings().len());
        let find = |variant: &str, metric: &str| {
            rows.iter()
                .find(|r| r.variant == variant && r.error_metric == metric)
                .unwrap_or_else(|| panic!("{variant} {metric}"))
        };
        let reference = reference_variant();
        assert_eq!(find(&reference, "rmse_linear").error, Some(0.0));
        assert_eq!(find(&reference, "psnr_db").error, None);
        for r in &rows {
            assert!(r.trace_ms_median.is_some() && r.repeats >= Some(6), "{r:?}");
            assert_eq!((r.threads, r.ray_kind.as_str()), (2, "render"));
            // Every render's time is paired with the reference's of the same round.
            assert_eq!(r.rel_to, reference, "{r:?}");
            let (lo, m, hi) = (
                r.rel_ci_lo.unwrap(),
                r.rel_median.unwrap(),
                r.rel_ci_hi.unwrap(),
            );
            assert!(0.0 < lo && lo <= m && m <= hi, "{r:?}");
        }
        // The reference against itself, pass by pass: exactly 1, whatever the machine did.
        let own = find(&reference, "rmse_linear");
        assert_eq!(
            (own.rel_ci_lo, own.rel_median, own.rel_ci_hi),
            (Some(1.0), Some(1.0), Some(1.0))
        );
        // At no cut-off, deeper renders trace more rays and are no further from the
        // reference.
        let uncut: Vec<(u64, f64)> = DEPTHS
            .iter()
            .map(|&depth| {
                let r = find(&Setting { depth, cutoff: 0.0 }.variant(), "rmse_linear");
                (r.rays, r.error.unwrap())
            })
            .collect();
        for w in uncut.windows(2) {
            assert!(w[1].0 > w[0].0, "rays grow with depth: {uncut:?}");
            assert!(
                w[1].1 <= w[0].1,
                "error does not grow with depth: {uncut:?}"
            );
        }
        assert!(uncut[0].1 > 0.0);
        // An image per setting, none for the reference, each the render's size.
        let folder = dir.path().join("render-termination/teapot-mirror-box_n=64");
        assert_eq!(
            std::fs::read_dir(&folder).unwrap().count(),
            settings().len() - 1
        );
        for s in &settings()[1..] {
            let path = folder.join(format!("{}.png", s.variant()));
            let img = image::open(&path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
            assert_eq!((img.width(), img.height()), (16, 12), "{path:?}");
        }
        let table = termination_table(&rows, "render-termination");
        assert_eq!(table.matches("[png](").count(), settings().len() - 1);
        assert_eq!(table.matches("(reference)").count(), 1);
    }

    /// The reference's cut-off against none at its depth, on scenes whose uncut trees a
    /// test can afford: every channel of every pixel within half of the finest 8-bit
    /// sRGB step, which no 8-bit image shows but by rounding.
    #[test]
    fn the_reference_cut_off_is_below_what_8_bits_show() {
        for (name, w, h) in [
            ("builtin:teapot-mirror-box?n=64", 16, 12),
            ("builtin:balls?level=2&materials=glass-mirror", 8, 6),
            ("builtin:whitted", 16, 12),
        ] {
            let scene = raylab_datasets::resolve(name).unwrap();
            let accel = AnyAccel::build(&AccelConfig::parse("bvh").unwrap(), &scene.prims)
                .unwrap()
                .accel;
            let base = RenderOptions::new(w, h);
            let uncut = Setting {
                cutoff: 0.0,
                ..REFERENCE
            };
            let cut = render(&scene, &accel, &REFERENCE.options(base), &|_| {}).unwrap();
            let full = render(&scene, &accel, &uncut.options(base), &|_| {}).unwrap();
            assert!(full.stats.total_rays() > cut.stats.total_rays(), "{name}");
            for y in 0..h {
                for x in 0..w {
                    let d = (cut.image.pixel(x, y) - full.image.pixel(x, y)).abs();
                    assert!(d.max_element() < ERROR_FLOOR, "{name} ({x}, {y}): {d}");
                }
            }
        }
    }

    /// [`TERMINATION_RAYS_PER_PIXEL`] and [`REFERENCE_RAYS_PER_PIXEL`] are what the
    /// renderer traces on the mirror box, within a tenth (the table is for ranking
    /// costs; it must not drift by more when the renderer or the scene change).
    #[test]
    fn the_cost_table_follows_the_renderer() {
        let scene = raylab_datasets::resolve("builtin:teapot-mirror-box").unwrap();
        let accel = AnyAccel::build(&AccelConfig::parse("bvh").unwrap(), &scene.prims)
            .unwrap()
            .accel;
        let base = RenderOptions::new(40, 30);
        let per_pixel = |s: Setting| {
            let r = render(&scene, &accel, &s.options(base), &|_| {}).unwrap();
            r.stats.total_rays() as f64 / 1200.0
        };
        let near = |table: u128, s: Setting| {
            let measured = per_pixel(s);
            assert!(
                (table as f64 - measured).abs() <= 0.1 * measured + 1.0,
                "{}: table {table}, renderer {measured}",
                s.variant()
            );
        };
        for (d, &depth) in DEPTHS.iter().enumerate() {
            for (c, &cutoff) in CUTOFFS.iter().enumerate() {
                near(TERMINATION_RAYS_PER_PIXEL[d][c], Setting { depth, cutoff });
            }
        }
        near(REFERENCE_RAYS_PER_PIXEL, REFERENCE);
    }

    /// The estimate is one warm-up and the fewest rounds (six, as the cap is spent) of
    /// every render, each at its table's rays: nothing is rendered twice.
    #[test]
    fn termination_costs_one_round_robin_of_every_render() {
        let exp = experiment(Kind::RenderTermination, [40, 30]);
        let naive = AccelConfig::parse("naive").unwrap();
        let rays = |per_pixel: u128| cost::trace(&naive, 1000, (1200 * per_pixel) as usize, 2);
        let round: u128 = TERMINATION_RAYS_PER_PIXEL
            .iter()
            .flatten()
            .map(|&n| rays(n))
            .sum::<u128>()
            + rays(REFERENCE_RAYS_PER_PIXEL);
        assert_eq!(cost(&exp, 1000, 2).unwrap(), 7 * round);
    }
}
