//! `raylab check`: every requested structure against the naive reference, on the seeded
//! ray sets of each scene.
//!
//! A ray counts as a mismatch when any of the three queries differs from naive: the
//! closest hit (primitive and the exact values of t, u, v), the any-hit answer, or the set
//! of all hits. Work counters come from the closest-hit pass.

use crate::output::{AtomicFile, STDOUT, create_parent_dirs};
use crate::record::significant;
use anyhow::{Context, Result, anyhow, bail};
use indicatif::ProgressBar;
use raylab_accel::{AccelConfig, Accelerator, AnyAccel, Built, Counted, Counters};
use raylab_scene::{RayKind, Scene, generate_rays};
use std::io::Write;
use std::path::PathBuf;

/// Arguments of `raylab check`.
#[derive(Debug, clap::Args)]
pub struct CheckArgs {
    /// Scene name (`builtin:soup?n=1000&seed=2`), comma-separated names, or `all`.
    #[arg(long)]
    scene: String,
    /// Structures to check, e.g. `naive,grid:lambda=4`, or `all`.
    #[arg(long)]
    accel: String,
    /// Ray kinds, comma-separated (primary, shadow, reflection, refraction, secondary,
    /// random), or `all`.
    #[arg(long, default_value = "all")]
    kinds: String,
    /// Rays per kind (shadow and secondary sets can come out smaller).
    #[arg(long, default_value_t = 2000, allow_negative_numbers = true, value_parser = crate::args::rays)]
    rays: usize,
    /// Seed of the ray sets.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Also write the rows as CSV here (parent directories are created).
    #[arg(long, value_name = "OUT.csv")]
    csv: Option<PathBuf>,
    /// Checking threads; 0 uses every core. The rows are the same for any count.
    #[arg(long, default_value_t = 0, allow_negative_numbers = true, value_parser = crate::args::threads)]
    threads: usize,
    /// Triangle kernel every structure uses: `watertight` (default), `moller-trumbore`,
    /// or `f64` (the watertight test in f64: slower, and exact far from the origin).
    #[arg(long, default_value = "watertight")]
    kernel: raylab_geom::TriangleKernel,
}

/// Header of the CSV that `--csv` writes.
const CSV_HEADER: [&str; 11] = [
    "scene",
    "prims",
    "accel",
    "params",
    "ray_kind",
    "rays",
    "mismatches",
    "nodes_per_ray",
    "prims_per_ray",
    "seed",
    "commit",
];

/// One (scene, structure, ray kind) result.
#[derive(Clone, Debug)]
struct Row {
    /// Scene name as given.
    scene: String,
    /// Primitives in the scene.
    prims: usize,
    /// The structure checked.
    config: AccelConfig,
    /// Which ray set.
    kind: RayKind,
    /// Rays traced.
    rays: usize,
    /// Rays where some query disagreed with naive.
    mismatches: u64,
    /// Work of the closest-hit pass, summed over the rays.
    counters: Counters,
    /// Which of the counters the structure reports (the others are shown empty).
    counted: Counted,
}

impl Row {
    /// `total / rays`, or 0 for an empty ray set.
    fn per_ray(&self, total: u64) -> f64 {
        if self.rays == 0 {
            0.0
        } else {
            total as f64 / self.rays as f64
        }
    }

    /// Nodes per ray, or `None` when the structure does not count them.
    fn nodes_per_ray(&self) -> Option<f64> {
        self.counted
            .nodes_visited(&self.counters)
            .map(|n| self.per_ray(n))
    }

    /// Primitive tests per ray, or `None` when the structure does not count them.
    fn prims_per_ray(&self) -> Option<f64> {
        self.counted
            .prims_tested(&self.counters)
            .map(|n| self.per_ray(n))
    }
}

/// Runs the check and prints its table; returns the total number of mismatches.
pub fn run(args: &CheckArgs) -> Result<u64> {
    let configs = AccelConfig::parse_list(&args.accel).context("--accel")?;
    let kinds = parse_kinds(&args.kinds)?;
    let names = parse_scene_list(&args.scene)?;
    // Resolve every scene before any work, so a typo in the last name fails fast.
    let scenes = names
        .iter()
        .map(|name| crate::args::resolve_scene(name, args.kernel))
        .collect::<Result<Vec<_>>>()?;
    let csv_out = match &args.csv {
        Some(path) => {
            create_parent_dirs(path)?;
            Some(AtomicFile::create(path)?)
        }
        None => None,
    };
    // Only once every input is known good: bad input prints one line, the error.
    scenes.iter().for_each(crate::print_traced_scene_notes);
    crate::print_kernel_notes(&configs);

    let pool = crate::measure::pool(crate::args::resolve_threads(args.threads))?;
    // One step per structure and ray kind of each scene: the comparison that takes time.
    let bar = crate::progress::bar(
        (scenes.len() * kinds.len() * configs.len()) as u64,
        "checking",
    );
    let mut rows = Vec::new();
    for scene in &scenes {
        bar.set_message(scene.name.clone());
        rows.extend(check_scene(
            scene, &configs, &kinds, args.rays, args.seed, &pool, &bar,
        )?);
    }
    bar.finish_and_clear();
    let total: u64 = rows.iter().map(|r| r.mismatches).sum();
    let required = required_mismatches(rows.iter().map(|r| (&r.config, r.mismatches)));

    // The file first: it is the durable result, and stdout may be a closed pipe.
    if let (Some(file), Some(path)) = (csv_out, &args.csv) {
        let csv = csv_bytes(&rows, args.seed, &crate::provenance::git_commit())
            .with_context(|| format!("cannot write '{}'", path.display()))?;
        file.commit(&csv)?;
    }
    let mut out = std::io::stdout().lock();
    write_table(&mut out, &rows).context(STDOUT)?;
    if let Some(path) = &args.csv {
        writeln!(out, "wrote {} ({} rows)", path.display(), rows.len()).context(STDOUT)?;
    }
    writeln!(out, "{}", mismatch_summary(total, required)).context(STDOUT)?;
    Ok(required)
}

/// The mismatches that fail `check` and `bench`: those of the structures that answer
/// with raylab's kernels, which must equal naive bit for bit. A structure with kernels
/// of its own (Embree) can differ from naive at a shared edge or a tie, so its
/// mismatches are reported and do not fail the command.
pub(crate) fn required_mismatches<'a>(rows: impl Iterator<Item = (&'a AccelConfig, u64)>) -> u64 {
    rows.filter(|(c, _)| c.own_kernels()).map(|(_, m)| m).sum()
}

/// The last line of `check`: every mismatch, and which of them fail it.
fn mismatch_summary(total: u64, required: u64) -> String {
    match (total, required) {
        (0, _) => "mismatches: 0".to_owned(),
        (t, 0) => format!(
            "mismatches: {t}, all from structures with kernels of their own (reported, not \
             required to be zero)"
        ),
        (t, r) if t == r => format!("mismatches: {t} (FAILED)"),
        (t, r) => format!("mismatches: {t}, {r} from structures with raylab's kernels (FAILED)"),
    }
}

/// Splits `--kinds` into ray kinds; `all` stands for every kind.
fn parse_kinds(text: &str) -> Result<Vec<RayKind>> {
    let mut kinds = Vec::new();
    for piece in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        if piece == "all" {
            kinds.extend(RayKind::ALL);
        } else {
            kinds.push(piece.parse().map_err(|e: String| anyhow!("--kinds: {e}"))?);
        }
    }
    if kinds.is_empty() {
        bail!("--kinds: no ray kind given");
    }
    Ok(kinds)
}

/// Splits `--scene` into names; `all` stands for every built-in scene at its defaults.
/// Scene names never contain commas, so a plain split is enough.
fn parse_scene_list(text: &str) -> Result<Vec<String>> {
    let mut names = Vec::new();
    for piece in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        if piece == "all" {
            names.extend(raylab_datasets::builtin_names());
        } else {
            names.push(piece.to_owned());
        }
    }
    if names.is_empty() {
        bail!("--scene: no scene given");
    }
    Ok(names)
}

/// Builds the structures over `scene` and compares each with naive on every kind.
fn check_scene(
    scene: &Scene,
    configs: &[AccelConfig],
    kinds: &[RayKind],
    count: usize,
    seed: u64,
    pool: &rayon::ThreadPool,
    bar: &ProgressBar,
) -> Result<Vec<Row>> {
    let naive = Built::naive(&scene.prims);
    let built: Vec<_> = configs
        .iter()
        .map(|c| AnyAccel::build(c, &scene.prims))
        .collect::<Result<_, _>>()?;
    let mut rows = Vec::new();
    for &kind in kinds {
        // One ray set per kind, shared by every structure.
        let rays = generate_rays(scene, &naive.accel, kind, count, seed);
        let reference = pool.install(|| crate::measure::reference(&scene.prims, &rays));
        for b in &built {
            let mismatches =
                pool.install(|| crate::measure::mismatches(&reference, &b.accel, &rays));
            // Work is counted in a pass of its own, so the comparison above stays
            // uncounted; chunk totals are summed, the same for any thread count.
            let counters =
                crate::measure::count(&b.accel, &rays, crate::measure::Query::Closest, pool);
            rows.push(Row {
                scene: scene.name.clone(),
                prims: scene.prims.len(),
                config: b.config.clone(),
                kind,
                rays: rays.len(),
                mismatches,
                counters,
                counted: b.accel.counted(),
            });
            bar.inc(1);
        }
    }
    Ok(rows)
}

/// Prints the rows as an aligned table: text left, numbers right, one header line.
fn write_table(out: &mut impl Write, rows: &[Row]) -> std::io::Result<()> {
    const HEADER: [&str; 7] = [
        "scene",
        "accel",
        "kind",
        "rays",
        "mismatches",
        "nodes/ray",
        "prims/ray",
    ];
    const RIGHT: [bool; 7] = [false, false, false, true, true, true, true];
    let cells: Vec<[String; 7]> = rows
        .iter()
        .map(|r| {
            [
                r.scene.clone(),
                r.config.label(),
                r.kind.to_string(),
                r.rays.to_string(),
                r.mismatches.to_string(),
                r.nodes_per_ray().map_or("-".into(), |v| format!("{v:.2}")),
                r.prims_per_ray().map_or("-".into(), |v| format!("{v:.2}")),
            ]
        })
        .collect();
    crate::table::write_aligned(out, HEADER, RIGHT, &cells)
}

/// The rows as CSV under [`CSV_HEADER`].
fn csv_bytes(rows: &[Row], seed: u64, commit: &str) -> std::io::Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(CSV_HEADER)?;
    for r in rows {
        w.write_record([
            r.scene.clone(),
            r.prims.to_string(),
            r.config.name().to_owned(),
            r.config.params_string(),
            r.kind.to_string(),
            r.rays.to_string(),
            r.mismatches.to_string(),
            r.nodes_per_ray()
                .map_or(String::new(), |v| significant(v).to_string()),
            r.prims_per_ray()
                .map_or(String::new(), |v| significant(v).to_string()),
            seed.to_string(),
            commit.to_owned(),
        ])?;
    }
    w.into_inner().map_err(|e| e.into_error())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Only the structures with raylab's kernels must agree; the summary says which
    /// mismatches failed the command. (Embree, the one structure with kernels of its own,
    /// is tested by `cli embree` with the feature.)
    #[test]
    fn only_mismatches_of_raylabs_kernels_fail() {
        let bvh = AccelConfig::parse("bvh").unwrap();
        let grid = AccelConfig::parse("grid").unwrap();
        assert_eq!(required_mismatches([(&bvh, 0), (&grid, 0)].into_iter()), 0);
        assert_eq!(required_mismatches([(&bvh, 2), (&grid, 3)].into_iter()), 5);
        assert_eq!(mismatch_summary(0, 0), "mismatches: 0");
        assert_eq!(mismatch_summary(5, 5), "mismatches: 5 (FAILED)");
        let only_own = mismatch_summary(3, 0);
        assert!(
            only_own.starts_with("mismatches: 3, all from structures with kernels of their own"),
            "{only_own}"
        );
        assert!(!only_own.contains("FAILED"));
        let mixed = mismatch_summary(4, 1);
        assert!(
            mixed.ends_with("1 from structures with raylab's kernels (FAILED)"),
            "{mixed}"
        );
    }

    #[test]
    fn lists_split_and_expand_all() {
        assert_eq!(parse_kinds("all").unwrap(), RayKind::ALL.to_vec());
        assert_eq!(
            parse_kinds(" shadow ,random").unwrap(),
            vec![RayKind::Shadow, RayKind::Random]
        );
        let e = parse_kinds("primary,diffuse").unwrap_err().to_string();
        assert!(e.starts_with("--kinds: unknown ray kind 'diffuse'"), "{e}");
        assert!(parse_kinds(" , ").is_err());
        assert_eq!(
            parse_scene_list("builtin:soup?n=10&seed=2,builtin:spheres").unwrap(),
            vec!["builtin:soup?n=10&seed=2", "builtin:spheres"]
        );
        assert_eq!(
            parse_scene_list("all").unwrap(),
            raylab_datasets::builtin_names()
        );
        assert!(parse_scene_list("").is_err());
    }

    #[test]
    fn naive_agrees_with_itself_and_counts_work() {
        let scene = raylab_datasets::resolve("builtin:soup?n=50&seed=3").unwrap();
        let pool = crate::measure::pool(2).unwrap();
        let bar = ProgressBar::hidden();
        let rows = check_scene(
            &scene,
            &[AccelConfig::naive()],
            &RayKind::ALL,
            64,
            5,
            &pool,
            &bar,
        )
        .unwrap();
        assert_eq!(rows.len(), RayKind::ALL.len());
        assert_eq!(
            bar.position(),
            RayKind::ALL.len() as u64,
            "one step per structure and kind"
        );
        for r in &rows {
            assert_eq!(r.mismatches, 0, "{r:?}");
            assert_eq!(r.counters.prims_tested, 50 * r.rays as u64, "{r:?}");
        }
        let mut table = Vec::new();
        write_table(&mut table, &rows).unwrap();
        let table = String::from_utf8(table).unwrap();
        assert!(table.starts_with("scene "), "{table}");
        assert_eq!(table.lines().count(), RayKind::ALL.len() + 1, "{table}");
        let csv = String::from_utf8(csv_bytes(&rows, 5, "abc1234").unwrap()).unwrap();
        assert!(csv.starts_with(&(CSV_HEADER.join(",") + "\n")), "{csv}");
        assert!(
            csv.contains("builtin:soup?n=50&seed=3,50,naive,,primary,"),
            "{csv}"
        );
        assert!(csv.lines().nth(1).unwrap().ends_with(",5,abc1234"), "{csv}");
    }
}
