//! `raylab render`: one picture of a scene through one structure with the shared Whitted
//! renderer, optionally with a heat map of the structure's work per pixel.
//!
//! Every argument is checked and the output files are opened (as temporary files beside
//! their targets) before anything is built or traced; the files are renamed into place
//! only when all are encoded, so bad input never leaves a partial file.
//!
//! The heat map `HEAT.png` is exactly the picture's size, so it can be laid over it; its
//! colour bar, titled and labelled with the counts, is `HEAT-scale.png` beside it.

use crate::output::{AtomicFile, STDOUT, create_parent_dirs};
use anyhow::{Context, Result, bail};
use raylab_accel::{AccelConfig, AnyAccel};
use raylab_geom::offset::DEFAULT_FIXED_EPSILON;
use raylab_render::{
    HeatMap, HeatMetric, ImageFormat, OriginOffset, Render, RenderOptions, SkipRules, colour_scale,
    encode_png, heat_map, render,
};
use raylab_scene::Scene;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Arguments of `raylab render`.
#[derive(Debug, clap::Args)]
pub struct RenderArgs {
    /// Scene to render, e.g. `builtin:spheres`.
    #[arg(long)]
    scene: String,
    /// The one structure to render with, e.g. `naive`.
    #[arg(long)]
    accel: String,
    /// Image width in pixels.
    #[arg(long, default_value_t = 640)]
    width: u32,
    /// Image height in pixels.
    #[arg(long, default_value_t = 480)]
    height: u32,
    /// Bounces after the primary ray before the recursion stops.
    #[arg(long, default_value_t = RenderOptions::DEFAULT_MAX_DEPTH)]
    max_depth: u32,
    /// Secondary rays whose accumulated strength would fall below this are not traced.
    #[arg(long, default_value_t = RenderOptions::DEFAULT_MIN_STRENGTH)]
    min_strength: f32,
    /// Weight reflection and refraction by Schlick's Fresnel approximation.
    #[arg(long, value_enum, default_value_t = Switch::Off)]
    fresnel: Switch,
    /// The skip rules (off only to measure what they save; the image is the same).
    #[arg(long, value_enum, default_value_t = Switch::On)]
    skips: Switch,
    /// Turn off only these skip rules: a comma-separated list of zero-coefficient,
    /// light-behind, early-exit, unfiltered.
    #[arg(long, value_name = "RULES", conflicts_with = "skips")]
    skips_off: Option<String>,
    /// Secondary-ray origin offset: `error-bounded` (Wächter & Binder 2019), `fixed`
    /// (1e-4), or `fixed:EPSILON`.
    #[arg(long, default_value = "error-bounded")]
    offset: String,
    /// Worker threads; 0 uses every core.
    #[arg(long, default_value_t = 0, allow_negative_numbers = true, value_parser = crate::args::threads)]
    threads: usize,
    /// Also count the structure's work per pixel and draw it as a heat map.
    #[arg(long, value_enum)]
    heatmap: Option<HeatArg>,
    /// Where the heat map goes (required with --heatmap); its colour bar goes beside it,
    /// as `HEAT-scale.png`.
    #[arg(long, value_name = "HEAT.png")]
    heatmap_out: Option<PathBuf>,
    /// Where the picture goes, by extension 8-bit sRGB `.png`, or linear float `.exr` or
    /// `.pfm` (replaced atomically; parent directories are created).
    #[arg(long, value_name = "IMG.png|IMG.exr|IMG.pfm")]
    out: PathBuf,
    /// Triangle kernel every structure uses: `watertight` (default), `moller-trumbore`,
    /// or `f64` (the watertight test in f64: slower, and exact far from the origin).
    #[arg(long, default_value = "watertight")]
    kernel: raylab_geom::TriangleKernel,
}

/// An on/off command-line switch.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Switch {
    /// Enabled.
    On,
    /// Disabled.
    Off,
}

impl Switch {
    /// Whether it is on.
    fn is_on(self) -> bool {
        self == Switch::On
    }

    /// How it is written on the command line.
    fn name(self) -> &'static str {
        match self {
            Switch::On => "on",
            Switch::Off => "off",
        }
    }
}

/// The count a heat map shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum HeatArg {
    /// Nodes (or cells) visited per pixel.
    Nodes,
    /// Primitives tested per pixel.
    Prims,
}

impl From<HeatArg> for HeatMetric {
    fn from(h: HeatArg) -> Self {
        match h {
            HeatArg::Nodes => HeatMetric::NodesVisited,
            HeatArg::Prims => HeatMetric::PrimsTested,
        }
    }
}

/// Parses `--offset`.
fn parse_offset(text: &str) -> Result<OriginOffset> {
    match text.split_once(':') {
        None if text == "error-bounded" => Ok(OriginOffset::ErrorBounded),
        None if text == "fixed" => Ok(OriginOffset::Fixed(DEFAULT_FIXED_EPSILON)),
        Some(("fixed", eps)) => match eps.parse::<f32>() {
            Ok(e) => Ok(OriginOffset::Fixed(e)),
            Err(_) => bail!("--offset: '{eps}' is not a number"),
        },
        _ => {
            bail!("--offset: unknown offset '{text}' (valid: error-bounded, fixed, fixed:EPSILON)")
        }
    }
}

/// The skip rules `--skips` and `--skips-off` leave on.
fn skip_rules(args: &RenderArgs) -> Result<SkipRules> {
    let Some(list) = &args.skips_off else {
        return Ok(if args.skips.is_on() {
            SkipRules::ALL
        } else {
            SkipRules::NONE
        });
    };
    let mut rules = SkipRules::ALL;
    for name in list.split(',').map(str::trim).filter(|n| !n.is_empty()) {
        rules = rules.without(name).ok_or_else(|| {
            anyhow::anyhow!(
                "--skips-off: unknown rule '{name}' (valid: {})",
                SkipRules::NAMES.join(", ")
            )
        })?;
    }
    Ok(rules)
}

/// The skip rules as the summary prints them: `on`, `off`, or the ones left off.
fn skips_name(rules: SkipRules) -> String {
    if rules == SkipRules::ALL {
        return "on".into();
    }
    if rules == SkipRules::NONE {
        return "off".into();
    }
    let off: Vec<_> = SkipRules::NAMES
        .into_iter()
        .filter(|n| rules.without(n) == Some(rules))
        .collect();
    format!("on but {}", off.join(", "))
}

/// What `--heatmap` asks for: the count, and the files of the map and its colour bar.
#[derive(Clone, Debug)]
struct HeatOut {
    metric: HeatMetric,
    map: PathBuf,
    scale: PathBuf,
}

/// `HEAT-scale.png` beside `HEAT.png`.
fn scale_path(map: &Path) -> PathBuf {
    let stem = map.file_stem().unwrap_or_default().to_string_lossy();
    map.with_file_name(format!("{stem}-scale.png"))
}

/// The checked options of one run.
fn options(args: &RenderArgs) -> Result<(RenderOptions, Option<HeatOut>)> {
    let heat = match (args.heatmap, &args.heatmap_out) {
        (Some(h), Some(path)) => Some(HeatOut {
            metric: HeatMetric::from(h),
            map: path.clone(),
            scale: scale_path(path),
        }),
        (None, None) => None,
        (Some(_), None) => bail!("--heatmap needs --heatmap-out HEAT.png"),
        (None, Some(_)) => bail!("--heatmap-out needs --heatmap nodes|prims"),
    };
    ImageFormat::of(&args.out).map_err(|e| anyhow::anyhow!("--out {e}"))?;
    if let Some(heat) = &heat {
        if ImageFormat::of(&heat.map) != Ok(ImageFormat::Png) {
            bail!(
                "--heatmap-out '{}': a heat map is a colour picture, written as .png",
                heat.map.display()
            );
        }
        if heat.map == args.out {
            bail!(
                "--heatmap-out and --out are the same file '{}'",
                heat.map.display()
            );
        }
        if heat.scale == args.out {
            bail!(
                "--out '{}' is where the heat map's colour bar goes; choose another name",
                args.out.display()
            );
        }
    }
    let options = RenderOptions {
        width: args.width,
        height: args.height,
        max_depth: args.max_depth,
        min_strength: args.min_strength,
        fresnel: args.fresnel.is_on(),
        offset: parse_offset(&args.offset)?,
        skips: skip_rules(args)?,
        threads: args.threads,
        counted: heat.is_some(),
    };
    options.validate()?;
    Ok((options, heat))
}

/// Renders, writes the picture (and heat map), and prints the summary.
pub fn run(args: &RenderArgs) -> Result<()> {
    let configs = AccelConfig::parse_list(&args.accel).context("--accel")?;
    let [config] = configs.as_slice() else {
        bail!(
            "--accel: render takes one structure, got {} ({})",
            configs.len(),
            args.accel
        );
    };
    let (options, heat) = options(args)?;
    let scene = crate::args::resolve_scene(&args.scene, args.kernel)?;
    create_parent_dirs(&args.out)?;
    let out_file = AtomicFile::create(&args.out)?;
    let heat_files = match &heat {
        Some(heat) => {
            create_parent_dirs(&heat.map)?;
            Some((
                AtomicFile::create(&heat.map)?,
                AtomicFile::create(&heat.scale)?,
            ))
        }
        None => None,
    };
    crate::print_scene_notes(&scene);

    let built = AnyAccel::build(config, &scene.prims)?;
    let bar = crate::progress::bar(
        u64::from(options.width) * u64::from(options.height),
        "rendering pixels",
    );
    let result = render(&scene, &built.accel, &options, &|n| bar.inc(n));
    bar.finish_and_clear();
    let result = result?;

    let format = ImageFormat::of(&args.out).map_err(|e| anyhow::anyhow!("--out {e}"))?;
    let picture = result
        .image
        .encode(format)
        .context("cannot encode the picture")?;
    let heat_png = match (&heat, &result.work) {
        (Some(heat), Some(work)) => {
            let (w, h) = (result.image.width(), result.image.height());
            let map = heat_map(work, w, h, heat.metric);
            let bytes = encode_png(&map.image).context("cannot encode the heat map")?;
            let scale =
                crate::plot::colour_bar(heat.metric.title(), map.max, |t| colour_scale(t).0)?;
            Some((heat.metric, map, bytes, scale))
        }
        _ => None,
    };
    out_file.commit(&picture)?;
    if let (Some((map_file, scale_file)), Some((_, _, map, scale))) = (heat_files, &heat_png) {
        map_file.commit(map)?;
        scale_file.commit(scale)?;
    }

    let summary = Summary {
        args,
        scene: &scene,
        accel: &config.label(),
        build: built.info.build_time,
        options: &options,
        result: &result,
        heat: heat
            .as_ref()
            .zip(heat_png.as_ref())
            .map(|(out, (m, map, _, _))| (*m, map, out)),
    };
    summary.write(&mut std::io::stdout().lock()).context(STDOUT)
}

/// Everything the summary reports.
struct Summary<'a> {
    args: &'a RenderArgs,
    scene: &'a Scene,
    accel: &'a str,
    build: Duration,
    options: &'a RenderOptions,
    result: &'a Render,
    heat: Option<(HeatMetric, &'a HeatMap, &'a HeatOut)>,
}

impl Summary<'_> {
    /// The summary: what was rendered, time and speed, rays by kind, what the skip
    /// rules and termination criteria saved, and the files written.
    fn write(&self, out: &mut impl Write) -> std::io::Result<()> {
        let (o, r, s) = (self.options, self.result, &self.result.stats);
        writeln!(
            out,
            "rendered {} (prims {}, planes {}, lights {}) with {} at {}x{}, {} threads",
            self.args.scene,
            self.scene.prims.len(),
            self.scene.planes.len(),
            self.scene.lights.len(),
            self.accel,
            o.width,
            o.height,
            r.threads
        )?;
        let offset = match o.offset {
            OriginOffset::ErrorBounded => "error-bounded".to_owned(),
            OriginOffset::Fixed(e) => format!("fixed:{e}"),
        };
        writeln!(
            out,
            "options: max depth {}, min strength {}, fresnel {}, skip rules {}, offset {offset}",
            o.max_depth,
            o.min_strength,
            self.args.fresnel.name(),
            skips_name(o.skips),
        )?;
        let secs = r.elapsed.as_secs_f64();
        let mrays = if secs > 0.0 {
            s.total_rays() as f64 / secs / 1e6
        } else {
            0.0
        };
        writeln!(
            out,
            "time: build {:.3} ms, render {:.1} ms, {mrays:.3} Mrays/s{}",
            self.build.as_secs_f64() * 1e3,
            secs * 1e3,
            if o.counted { " (counted)" } else { "" }
        )?;
        let list = |pairs: &[(&str, u64)]| {
            pairs
                .iter()
                .map(|(name, n)| format!("{name} {n}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        writeln!(
            out,
            "rays: {}, total {} (total internal reflections {})",
            list(&s.by_kind()),
            s.total_rays(),
            s.total_internal_reflections
        )?;
        writeln!(out, "skipped: {}", list(&s.skipped()))?;
        writeln!(out, "terminated: {}", list(&s.terminated()))?;
        if let Some((metric, map, _)) = self.heat {
            let rays = s.total_rays().max(1) as f64;
            writeln!(
                out,
                "work: {} nodes visited ({:.2}/ray), {} prims tested ({:.2}/ray); heat map of {} per pixel: min {}, max {}",
                s.work.nodes_visited,
                s.work.nodes_visited as f64 / rays,
                s.work.prims_tested,
                s.work.prims_tested as f64 / rays,
                metric.name(),
                map.min,
                map.max
            )?;
        }
        writeln!(out, "wrote {}", self.args.out.display())?;
        if let Some((_, _, files)) = self.heat {
            writeln!(out, "wrote {}", files.map.display())?;
            writeln!(out, "wrote {}", files.scale.display())?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_parse() {
        assert_eq!(
            parse_offset("error-bounded").unwrap(),
            OriginOffset::ErrorBounded
        );
        assert_eq!(
            parse_offset("fixed").unwrap(),
            OriginOffset::Fixed(DEFAULT_FIXED_EPSILON)
        );
        assert_eq!(
            parse_offset("fixed:0.01").unwrap(),
            OriginOffset::Fixed(0.01)
        );
        assert!(
            parse_offset("fixed:x")
                .unwrap_err()
                .to_string()
                .contains("'x'")
        );
        assert!(
            parse_offset("wb")
                .unwrap_err()
                .to_string()
                .contains("valid")
        );
    }
}
