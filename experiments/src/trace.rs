//! `raylab trace`: the rays of a CSV file through each structure, one output row per ray
//! and structure.
//!
//! Only the accelerator is asked: a scene's unbounded planes belong to no structure and
//! are not traced. Everything is read, checked, built and traced before the output file
//! is written, and it is written atomically, so a bad input never leaves a partial file.

use crate::output::{AtomicFile, STDOUT, create_parent_dirs};
use crate::raysfile;
use anyhow::{Context, Result, bail};
use raylab_accel::{AccelConfig, Accelerator, AnyAccel, NoStats, PrimitiveSet};
use raylab_geom::{Hit, Located, Ray};
use rayon::prelude::*;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Arguments of `raylab trace`.
#[derive(Debug, clap::Args)]
pub struct TraceArgs {
    /// Scene to trace against, e.g. `builtin:spheres`.
    #[arg(long)]
    scene: String,
    /// Rays: CSV with a header naming ox,oy,oz,dx,dy,dz and optionally tmin,tmax.
    #[arg(long, value_name = "RAYS.csv")]
    rays: PathBuf,
    /// Structures to trace, e.g. `naive,grid:lambda=4`, or `all`.
    #[arg(long)]
    accel: String,
    /// Which query to answer for each ray.
    #[arg(long, value_enum)]
    query: Query,
    /// Where to write the hits (replaced atomically; parent directories are created).
    #[arg(long, value_name = "HITS.csv")]
    out: PathBuf,
    /// Tracing threads; 0 uses every core. The output is the same for any count.
    #[arg(long, default_value_t = 0, allow_negative_numbers = true, value_parser = crate::args::threads)]
    threads: usize,
    /// Triangle kernel every structure uses: `watertight` (default), `moller-trumbore`,
    /// or `f64` (the watertight test in f64: slower, and exact far from the origin).
    #[arg(long, default_value = "watertight")]
    kernel: raylab_geom::TriangleKernel,
}

/// The query `trace` answers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Query {
    /// The closest hit: primitive, t and barycentrics.
    Closest,
    /// Whether anything is hit.
    Any,
}

impl Query {
    /// Header of the output CSV for this query.
    fn header(self) -> &'static [&'static str] {
        match self {
            Query::Closest => &[
                "ray", "accel", "params", "hit", "prim", "instance", "t", "u", "v",
            ],
            Query::Any => &["ray", "accel", "params", "hit"],
        }
    }

    /// The name used on the command line.
    fn name(self) -> &'static str {
        match self {
            Query::Closest => "closest",
            Query::Any => "any",
        }
    }
}

/// One structure's answer for one ray.
#[derive(Clone, Copy, Debug)]
enum Answer {
    /// A closest-hit query's result.
    Closest(Option<Hit>),
    /// An any-hit query's result.
    Any(bool),
}

impl Answer {
    /// Asks `accel` the query for `ray`.
    fn of(accel: &AnyAccel<'_>, query: Query, ray: &Ray) -> Self {
        match query {
            Query::Closest => Answer::Closest(accel.closest_hit(ray, &mut NoStats)),
            Query::Any => Answer::Any(accel.any_hit(ray, &mut NoStats)),
        }
    }

    /// Whether the ray hit something.
    fn is_hit(&self) -> bool {
        match self {
            Answer::Closest(hit) => hit.is_some(),
            Answer::Any(hit) => *hit,
        }
    }

    /// Equality to the bit, so that agreement means identical output rows.
    fn same_as(&self, other: &Answer) -> bool {
        let bits = |h: &Hit| (h.prim, h.t.to_bits(), h.u.to_bits(), h.v.to_bits());
        match (self, other) {
            (Answer::Closest(a), Answer::Closest(b)) => {
                a.as_ref().map(bits) == b.as_ref().map(bits)
            }
            (Answer::Any(a), Answer::Any(b)) => a == b,
            _ => false,
        }
    }

    /// The output fields after `ray,accel,params`; f32 in shortest round-trip form. A
    /// hit's `instance` is the index of the scene's instance that holds the primitive,
    /// empty for the scene's own triangles and spheres.
    fn fields(&self, prims: &PrimitiveSet) -> Vec<String> {
        match self {
            Answer::Closest(Some(h)) => vec![
                "true".into(),
                h.prim.to_string(),
                match prims.locate(h.prim) {
                    Located::Direct(_) => String::new(),
                    Located::Instance { instance, .. } => instance.to_string(),
                },
                h.t.to_string(),
                h.u.to_string(),
                h.v.to_string(),
            ],
            Answer::Closest(None) => vec![
                "false".into(),
                String::new(),
                String::new(),
                String::new(),
                String::new(),
                String::new(),
            ],
            Answer::Any(hit) => vec![hit.to_string()],
        }
    }
}

/// Traces the file, writes the hits and prints a summary.
pub fn run(args: &TraceArgs) -> Result<()> {
    let configs = AccelConfig::parse_list(&args.accel).context("--accel")?;
    let scene = crate::args::resolve_scene(&args.scene, args.kernel)?;
    let rays = raysfile::read(&args.rays)?;
    let scene_path = Path::new(&args.scene);
    for (input, what) in [(args.rays.as_path(), "--rays"), (scene_path, "--scene")] {
        if same_file(input, &args.out) {
            bail!(
                "--out '{}' is the {what} input: writing it would destroy it",
                args.out.display()
            );
        }
    }
    // Before the expensive part, so an unwritable output fails fast.
    create_parent_dirs(&args.out)?;
    let out_file = AtomicFile::create(&args.out)?;
    // Only once every input is known good: bad input prints one line, the error.
    crate::print_traced_scene_notes(&scene);

    let pool = crate::measure::pool(crate::args::resolve_threads(args.threads))?;
    let results: Vec<(AccelConfig, Vec<Answer>)> = configs
        .iter()
        .map(|config| {
            let built = AnyAccel::build(config, &scene.prims)?;
            // Collected in ray order, so the file does not depend on the thread count.
            let answers = pool.install(|| {
                rays.par_iter()
                    .map(|r| Answer::of(&built.accel, args.query, r))
                    .collect()
            });
            Ok((config.clone(), answers))
        })
        .collect::<Result<_>>()?;
    let csv = hits_csv(args.query, &scene.prims, &results)
        .with_context(|| format!("cannot write '{}'", args.out.display()))?;
    out_file.commit(&csv)?;

    let mut out = std::io::stdout().lock();
    write_summary(&mut out, args, scene.prims.flat_len(), rays.len(), &results).context(STDOUT)
}

/// The hits as CSV: every ray of the first structure, then of the second, and so on.
fn hits_csv(
    query: Query,
    prims: &PrimitiveSet,
    results: &[(AccelConfig, Vec<Answer>)],
) -> std::io::Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(query.header())?;
    for (config, answers) in results {
        for (ray, answer) in answers.iter().enumerate() {
            let mut record = vec![
                ray.to_string(),
                config.name().to_owned(),
                config.params_string(),
            ];
            record.extend(answer.fields(prims));
            w.write_record(&record)?;
        }
    }
    w.into_inner().map_err(|e| e.into_error())
}

/// Rays, structures, hits per structure, and whether they all agreed.
fn write_summary(
    out: &mut impl Write,
    args: &TraceArgs,
    prims: usize,
    rays: usize,
    results: &[(AccelConfig, Vec<Answer>)],
) -> std::io::Result<()> {
    writeln!(
        out,
        "traced {rays} rays from {} against {} ({prims} prims), query {}, {} structures",
        args.rays.display(),
        args.scene,
        args.query.name(),
        results.len()
    )?;
    let labels: Vec<String> = results.iter().map(|(c, _)| c.label()).collect();
    let width = labels.iter().map(String::len).max().unwrap_or(0);
    for (label, (_, answers)) in labels.iter().zip(results) {
        let hits = answers.iter().filter(|a| a.is_hit()).count();
        writeln!(out, "  {label:<width$}  {hits} hits")?;
    }
    if let Some(((_, first), others)) = results.split_first() {
        let first_label = &labels[0];
        let disagreeing = (0..rays)
            .filter(|&i| others.iter().any(|(_, a)| !a[i].same_as(&first[i])))
            .count();
        if disagreeing == 0 {
            writeln!(out, "all structures agree on every ray")?;
        } else {
            writeln!(
                out,
                "structures DISAGREE on {disagreeing} of {rays} rays (compared with {first_label})"
            )?;
        }
    }
    writeln!(
        out,
        "wrote {} ({} rows)",
        args.out.display(),
        rays * results.len()
    )
}

/// Whether `a` and `b` name one existing file (through links and `..` alike).
fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}
