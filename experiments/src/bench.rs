//! `raylab bench`: build and trace time of each structure on one scene and ray kind,
//! checked against naive before any speed is reported.
//!
//! For each structure: builds (median over `--repeats` when a build is cheap) and checks
//! against naive; then one warm-up pass each, and `--repeats` timed passes (median, min,
//! max) of the query the ray kind calls for (closest hit for primary, secondary and
//! random rays; any hit for shadow rays), taken round robin across the structures; then
//! a separate counted pass for the work per ray. The ray set is made once and shared.
//! Rows are in the one results schema ([`Record`], which `raylab plot` redraws);
//! `run.json` beside the CSV records the machine, the compiler and the command line.

use crate::measure::{self, Query};
use crate::output::{AtomicFile, STDOUT, create_parent_dirs};
use crate::provenance::git_commit;
use crate::record::{Record, to_csv};
use crate::timing::{self, Interval, Pass, Schedule};
use anyhow::{Context, Result};
use raylab_accel::{AccelConfig, Accelerator, Answers, AnyAccel, BuildInfo, Built, SahConstants};
use raylab_geom::Ray;
use raylab_scene::{RayKind, Scene, generate_rays};
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Arguments of `raylab bench`.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// Scene name, e.g. `builtin:soup?n=100000`.
    #[arg(long)]
    scene: String,
    /// Structures to measure, e.g. `bvh,obvhs-cwbvh,obvhs-bvh2`, or `all`.
    #[arg(long)]
    accel: String,
    /// Ray kind: primary, shadow, reflection, refraction, secondary or random. With
    /// `--rays-file`, only which query is timed: any hit for shadow, closest hit for the
    /// others.
    #[arg(long, default_value = "random", value_parser = crate::args::ray_kind)]
    kind: RayKind,
    /// Time these rays (the CSV `raylab trace` reads: ox,oy,oz,dx,dy,dz and optionally
    /// tmin,tmax) instead of generating a set; the rows' ray kind is `file`.
    #[arg(long, value_name = "RAYS.csv", conflicts_with_all = ["rays", "seed"])]
    rays_file: Option<PathBuf>,
    /// Rays in the set (shadow and secondary sets can come out smaller).
    #[arg(long, default_value_t = 100_000, allow_negative_numbers = true, value_parser = crate::args::rays)]
    rays: usize,
    /// Timed passes per structure (after one warm-up pass).
    #[arg(long, default_value_t = 5, allow_negative_numbers = true, value_parser = crate::args::repeats)]
    repeats: usize,
    /// Threads, for building as well as tracing: every build runs on a pool of this many
    /// (the BVH's binned, median and midpoint builders use them); 1 traces on the calling
    /// thread without a pool, 0 uses every core.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true, value_parser = crate::args::threads)]
    threads: usize,
    /// Seed of the ray set.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Name of the experiment, for the CSV's first column.
    #[arg(long, default_value = "bench")]
    experiment: String,
    /// The structure every row's paired time ratio is taken against, one of `--accel`
    /// (e.g. `bvh:width=2`); by default `bvh` when it is benched, else the first.
    #[arg(long, value_name = "ACCEL")]
    rel_to: Option<String>,
    /// Also write the rows as CSV here (and `run.json` beside it).
    #[arg(long, value_name = "OUT.csv")]
    csv: Option<PathBuf>,
    /// Triangle kernel every structure uses: `watertight` (default), `moller-trumbore`,
    /// or `f64` (the watertight test in f64: slower, and exact far from the origin).
    #[arg(long, default_value = "watertight")]
    kernel: raylab_geom::TriangleKernel,
}

/// The most ray/primitive tests the naive reference may make to check one structure:
/// above it, answers are checked on the first `NAIVE_BUDGET / prims` rays only (a few
/// seconds of one core, not minutes).
const NAIVE_BUDGET: u64 = 200_000_000;

/// Below this build time a structure is built `--repeats` times for a median.
const CHEAP_BUILD: Duration = Duration::from_millis(500);

/// One structure's measurements.
#[derive(Clone, Debug)]
struct Row {
    config: AccelConfig,
    /// Rays traced in each timed pass.
    rays: usize,
    /// Rays in the set (more than `rays` for naive on a sample).
    rays_in_set: usize,
    /// Build times, in milliseconds.
    builds: Vec<f64>,
    /// Timed passes, in round order (index r of two rows is one interleaved pair).
    passes: Vec<Pass>,
    /// Work per ray from the counted pass; `None` where the structure cannot count it.
    nodes_per_ray: Option<f64>,
    boxes_per_ray: Option<f64>,
    prims_per_ray: Option<f64>,
    /// Paired ratio of time per ray to the reference structure's, and its label.
    rel: Option<(String, Interval)>,
    info: BuildInfo,
    /// Rays whose answers differ from naive's, among `verified`.
    mismatches: u64,
    verified: usize,
}

impl Row {
    fn wall(&self) -> Interval {
        timing::wall(std::slice::from_ref(&self.passes)).expect("at least one repeat")
    }

    fn mrays_per_s(&self) -> f64 {
        let ms = self.wall().median;
        if ms > 0.0 {
            self.rays as f64 / ms / 1e3
        } else {
            0.0
        }
    }
}

/// Everything about the run that is not per structure.
#[derive(Clone, Debug, Serialize)]
struct RunInfo {
    command: Vec<String>,
    cpu: String,
    cores: usize,
    host: String,
    rustc: String,
    profile: &'static str,
    /// The widest instruction set this CPU offers (each row's `isa` says which it used).
    isa: &'static str,
    commit: String,
    scene: String,
    prims: usize,
    ray_kind: String,
    threads: usize,
    repeats: usize,
    seed: u64,
}

/// Runs the benchmark, prints its table; returns the number of mismatching rays.
pub fn run(args: &BenchArgs) -> Result<u64> {
    let configs = AccelConfig::parse_list(&args.accel).context("--accel")?;
    // Checked before anything is built, so a wrong name costs no run.
    let rel_to = match &args.rel_to {
        Some(spec) => {
            let label = AccelConfig::parse(spec).context("--rel-to")?.label();
            anyhow::ensure!(
                configs.iter().any(|c| c.label() == label),
                "--rel-to: {label} is not one of the structures --accel names"
            );
            label
        }
        None => AccelConfig::parse("bvh")?.label(),
    };
    let kind = args.kind;
    // Read first, so that a bad file is the one line printed.
    let from_file = args
        .rays_file
        .as_deref()
        .map(crate::raysfile::read)
        .transpose()?;
    let threads = crate::args::resolve_threads(args.threads);
    let scene = crate::args::resolve_scene(&args.scene, args.kernel)?;
    let out = match &args.csv {
        Some(path) => {
            create_parent_dirs(path)?;
            let json = run_json_path(path);
            Some((
                AtomicFile::create(path)?,
                AtomicFile::create(&json)?,
                path.clone(),
                json,
            ))
        }
        None => None,
    };
    crate::print_traced_scene_notes(&scene);
    crate::print_kernel_notes(&configs);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start the building and tracing threads")?;

    let rays = match from_file {
        Some(rays) => rays,
        None => {
            // Ray sets start at primary hits for shadow and secondary rays: any structure
            // finds the same ones (the conformance suite proves it), and a BVH finds them
            // fast.
            let finder_config = AccelConfig::parse("bvh")?;
            let finder = pool.install(|| AnyAccel::build(&finder_config, &scene.prims))?;
            generate_rays(&scene, &finder.accel, kind, args.rays, args.seed)
        }
    };
    anyhow::ensure!(!rays.is_empty(), "no rays to time");
    let verified = verified_count(rays.len(), scene.prims.len());
    let reference = measure::reference(&scene.prims, &rays[..verified]);

    let query = measure::query_for(kind);
    // Per structure: its builds and check, the warm-up and timed passes, the counted pass.
    let per_structure = 1 + (1 + args.repeats) + 1;
    let bar = crate::progress::bar((configs.len() * per_structure) as u64, "benching");
    let built: Vec<Checked<'_>> = configs
        .iter()
        .map(|c| {
            bar.set_message(format!("building {}", c.label()));
            let checked = check(&scene, c, &rays, &reference, args, &pool);
            bar.inc(1);
            checked
        })
        .collect::<Result<_>>()?;
    bar.set_message("timing");
    // Round robin, rotated: repeat r of every structure before repeat r + 1 of any, so
    // that a slow spell of a shared machine lands on all of them alike, not on one; and
    // exactly --repeats of them, so a bench run takes the time it was asked for.
    let schedule = Schedule {
        min_rounds: args.repeats,
        max_rounds: args.repeats,
        cap: Duration::ZERO,
    };
    let passes = timing::interleave(&built, schedule, |b| {
        let pass = Pass::time_on(&pool, || {
            std::hint::black_box(measure::trace(&b.built.accel, b.timed, query, &pool));
        });
        bar.inc(1);
        pass
    });
    bar.set_message("counting");
    let mut rows: Vec<Row> = built
        .into_iter()
        .zip(passes)
        .map(|(b, p)| {
            let row = finish(b, p, query, rays.len(), &pool);
            bar.inc(1);
            row
        })
        .collect();
    bar.finish_and_clear();
    // Ratios against `--rel-to`, else the default BVH when it was benched, else the
    // first structure.
    let reference = rows
        .iter()
        .position(|r| r.config.label() == rel_to)
        .unwrap_or(0);
    let (ref_label, ref_passes, ref_rays) = (
        rows[reference].config.label(),
        rows[reference].passes.clone(),
        rows[reference].rays,
    );
    for r in &mut rows {
        r.rel = timing::paired(
            std::slice::from_ref(&r.passes),
            r.rays as f64,
            std::slice::from_ref(&ref_passes),
            ref_rays as f64,
        )
        .map(|i| (ref_label.clone(), i));
    }
    let commit = git_commit();
    let mismatches =
        crate::check::required_mismatches(rows.iter().map(|r| (&r.config, r.mismatches)));

    if let Some((csv_file, json_file, csv_path, json_path)) = out {
        let csv = to_csv(&records(&rows, &scene, &kind_name(args), args, &commit))
            .with_context(|| format!("cannot write '{}'", csv_path.display()))?;
        csv_file.commit(&csv)?;
        let info = RunInfo {
            command: std::env::args().collect(),
            cpu: crate::provenance::cpu_model(),
            cores: std::thread::available_parallelism().map_or(0, |n| n.get()),
            host: crate::provenance::host_name(),
            // The compiler that built this binary, not whatever rustc is on PATH now.
            rustc: env!("RAYLAB_RUSTC_VERSION").to_owned(),
            profile: crate::provenance::build_profile(),
            isa: raylab_accel::Isa::widest().name(),
            commit,
            scene: scene.name.clone(),
            prims: scene.prims.len(),
            ray_kind: kind_name(args),
            threads,
            repeats: args.repeats,
            seed: args.seed,
        };
        let mut json = serde_json::to_vec_pretty(&info).context("run.json")?;
        json.push(b'\n');
        json_file
            .commit(&json)
            .with_context(|| format!("cannot write '{}'", json_path.display()))?;
    }
    let mut stdout = std::io::stdout().lock();
    write_table(&mut stdout, &scene, &kind_name(args), &rows).context(STDOUT)?;
    if let Some(path) = &args.csv {
        writeln!(stdout, "wrote {} ({} rows)", path.display(), rows.len()).context(STDOUT)?;
    }
    Ok(mismatches)
}

/// `OUT.run.json` beside `OUT.csv`.
fn run_json_path(csv: &Path) -> PathBuf {
    csv.with_extension("run.json")
}

/// Rays checked against naive: all, or as many as [`NAIVE_BUDGET`] allows.
fn verified_count(rays: usize, prims: usize) -> usize {
    let budget = (NAIVE_BUDGET / prims.max(1) as u64).max(1);
    rays.min(budget as usize)
}

/// A built structure, checked against naive, waiting for its timed passes.
struct Checked<'p> {
    built: Built<'p>,
    /// Build times, in milliseconds.
    builds: Vec<f64>,
    /// The rays it is timed on: all of them, or naive's affordable prefix.
    timed: &'p [Ray],
    mismatches: u64,
    verified: usize,
}

/// Builds one structure (median over `--repeats` builds when a build is cheap) and
/// checks its answers against naive's. It is built inside `pool`, so that `--threads`
/// governs a parallel build as it does the tracing.
fn check<'p>(
    scene: &'p Scene,
    config: &AccelConfig,
    rays: &'p [Ray],
    reference: &[Answers],
    args: &BenchArgs,
    pool: &rayon::ThreadPool,
) -> Result<Checked<'p>> {
    let build = || pool.install(|| AnyAccel::build(config, &scene.prims));
    let mut built = build()?;
    let mut builds = vec![ms(built.info.build_time)];
    if built.info.build_time < CHEAP_BUILD {
        for _ in 1..args.repeats.max(3) {
            built = build()?;
            builds.push(ms(built.info.build_time));
        }
    }
    let mismatches = measure::mismatches(reference, &built.accel, &rays[..reference.len()]);
    // Naive itself is timed on the verified sample only: that is what was affordable.
    let timed = if config.is_naive() {
        &rays[..reference.len()]
    } else {
        rays
    };
    Ok(Checked {
        built,
        builds,
        timed,
        mismatches,
        verified: reference.len(),
    })
}

/// The row of a structure whose passes were timed: their order statistics, and the
/// work per ray from a separate counted pass.
fn finish(
    c: Checked<'_>,
    passes: Vec<Pass>,
    query: Query,
    rays_in_set: usize,
    pool: &rayon::ThreadPool,
) -> Row {
    let counters = measure::count(&c.built.accel, c.timed, query, pool);
    let counted = c.built.accel.counted();
    let per_ray = |total: Option<u64>| total.map(|t| t as f64 / c.timed.len().max(1) as f64);
    Row {
        config: c.built.config.clone(),
        rays: c.timed.len(),
        rays_in_set,
        builds: c.builds,
        passes,
        nodes_per_ray: per_ray(counted.nodes_visited(&counters)),
        boxes_per_ray: per_ray(counted.boxes_tested(&counters)),
        prims_per_ray: per_ray(counted.prims_tested(&counters)),
        rel: None,
        info: c.built.info,
        mismatches: c.mismatches,
        verified: c.verified,
    }
}

/// Milliseconds with microsecond resolution.
fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// The ray kind the rows name: the generated kind, or `file` for `--rays-file`.
fn kind_name(args: &BenchArgs) -> String {
    if args.rays_file.is_some() {
        "file".to_owned()
    } else {
        args.kind.to_string()
    }
}

/// The rows in the one results schema ([`Record`]), so `raylab plot` draws them too.
fn records(rows: &[Row], scene: &Scene, kind: &str, args: &BenchArgs, commit: &str) -> Vec<Record> {
    let machine = crate::provenance::cpu_model();
    let host = crate::provenance::host_name();
    rows.iter()
        .map(|r| {
            let mut row = Record {
                experiment: args.experiment.clone(),
                scene: scene.name.clone(),
                prims: scene.prims.flat_len() as u64,
                accel: r.config.name().to_owned(),
                params: r.config.params_string(),
                ray_kind: kind.to_owned(),
                rays: r.rays_in_set as u64,
                sample: (r.rays < r.rays_in_set).then_some(r.rays as u64),
                threads: crate::args::resolve_threads(args.threads) as u32,
                variant: r.config.params_string(),
                mrays_per_s: Some(r.mrays_per_s()),
                nodes_per_ray: r.nodes_per_ray,
                boxes_per_ray: r.boxes_per_ray,
                prims_per_ray: r.prims_per_ray,
                mem_bytes: Some(r.info.bytes),
                bytes_per_prim: crate::record::per_prim(
                    r.info.bytes,
                    scene.prims.flat_len() as u64,
                ),
                sah_cost: r.info.sah_cost,
                isa: crate::record::isa_column(r.info.isa),
                measured_cost: r.boxes_per_ray.zip(r.prims_per_ray).map(|(b, p)| {
                    SahConstants::SCORING.traversal * b + SahConstants::SCORING.intersection * p
                }),
                mismatches: Some(r.mismatches),
                verified: Some(r.verified as u64),
                seed: args.seed,
                commit: commit.to_owned(),
                machine: machine.clone(),
                host: host.clone(),
                ..Record::default()
            };
            row.set_build(std::slice::from_ref(&r.builds));
            row.set_trace(std::slice::from_ref(&r.passes));
            if let Some((label, ratio)) = &r.rel {
                row.set_rel(label, Some(*ratio));
            }
            row
        })
        .collect()
}

/// Prints the rows as an aligned table.
fn write_table(
    out: &mut impl Write,
    scene: &Scene,
    kind: &str,
    rows: &[Row],
) -> std::io::Result<()> {
    let mib = |b: u64| b as f64 / (1024.0 * 1024.0);
    writeln!(
        out,
        "{} ({} prims, {:.1} MiB of primitives), {} rays, {}",
        scene.name,
        scene.prims.flat_len(),
        mib(scene.prims.bytes()),
        kind,
        crate::provenance::cpu_model()
    )?;
    const HEADER: [&str; 13] = [
        "accel",
        "rays",
        "build ms",
        "MiB",
        "trace ms",
        "95% CI",
        "Mrays/s",
        "ratio",
        "ratio 95% CI",
        "nodes/ray",
        "boxes/ray",
        "prims/ray",
        "mismatches",
    ];
    let opt = |v: Option<f64>| v.map_or("-".to_owned(), |x| format!("{x:.1}"));
    let cells: Vec<[String; 13]> = rows
        .iter()
        .map(|r| {
            let wall = r.wall();
            let flag = if wall.unstable() { " *" } else { "" };
            [
                r.config.label(),
                r.rays.to_string(),
                Interval::of(&r.builds).map_or("-".into(), |b| format!("{:.1}", b.median)),
                format!("{:.1}", mib(r.info.bytes)),
                format!("{:.1}{flag}", wall.median),
                format!("{:.1}-{:.1}", wall.lo, wall.hi),
                format!("{:.3}", r.mrays_per_s()),
                r.rel
                    .as_ref()
                    .map_or("-".into(), |(_, i)| format!("{:.3}", i.median)),
                r.rel
                    .as_ref()
                    .map_or("-".into(), |(_, i)| format!("{:.3}-{:.3}", i.lo, i.hi)),
                opt(r.nodes_per_ray),
                opt(r.boxes_per_ray),
                opt(r.prims_per_ray),
                format!("{}/{}", r.mismatches, r.verified),
            ]
        })
        .collect();
    let mut right = [true; 13];
    right[0] = false;
    crate::table::write_aligned(out, HEADER, right, &cells)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_naive_sample_fits_the_budget() {
        assert_eq!(verified_count(1000, 10), 1000);
        assert_eq!(verified_count(100_000, 100_000), 2000);
        assert_eq!(verified_count(10, 1_000_000_000), 1);
        assert_eq!(verified_count(0, 0), 0);
        assert_eq!(
            run_json_path(Path::new("out/b.csv")),
            Path::new("out/b.run.json")
        );
    }
}
