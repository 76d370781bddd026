//! `raylab run`: runs a suite of experiments and writes, under `results/<suite>/`, one
//! tidy CSV per experiment, `run.json`, the plots and `REPORT.md`.
//!
//! The spec is checked whole before anything runs (every scene resolves, every structure
//! parses, every size is within the limits), and everything is written into a temporary
//! directory beside the output that replaces it only when the run is complete: a failed
//! or interrupted run leaves the previous results as they were, and no temporary files.

use crate::output::{self, AtomicFile};
use crate::progress::bar as progress;
use crate::provenance::Provenance;
use crate::record::{Record, to_csv};
use crate::spec::{DEFAULT_SPEC, Experiment, Kind, Spec};
use crate::sweep::{self, Cells, UnitBlock};
use crate::timing;
use crate::{kernels, plot, renders, report};
use anyhow::{Context, Result};
use raylab_scene::Scene;
use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `raylab run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Experiment spec (TOML); the built-in default suite when omitted.
    spec: Option<PathBuf>,
    /// Output directory (default: results/<suite>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Shrink every experiment (fewer rays and repeats, small sizes) for a fast look.
    #[arg(long)]
    quick: bool,
    /// Internal: time only this block of every structure cell, in this process, and
    /// write what was measured to `--block-out` (the run starts one such process per
    /// block).
    #[arg(long, hide = true, requires = "block_out")]
    timing_block: Option<usize>,
    /// Internal: where a `--timing-block` process writes its measurements.
    #[arg(long, hide = true)]
    block_out: Option<PathBuf>,
}

impl RunArgs {
    /// Whether this process is one timing block of a run rather than the run.
    pub fn is_timing_block(&self) -> bool {
        self.timing_block.is_some()
    }

    fn load(&self) -> Result<(Spec, Vec<Experiment>)> {
        let spec = match &self.spec {
            Some(path) => Spec::load(path)?,
            None => Spec::parse(DEFAULT_SPEC, "the default suite")?,
        };
        let experiments = spec
            .experiments
            .iter()
            .map(|e| if self.quick { e.quick() } else { e.clone() })
            .collect();
        Ok((spec, experiments))
    }
}

/// What every row of a run shares.
struct RunContext {
    seed: u64,
    commit: String,
    machine: String,
}

/// Runs the suite; returns the output directory.
pub fn run(args: &RunArgs) -> Result<PathBuf> {
    let (spec, experiments) = args.load()?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("results").join(&spec.suite));
    let scenes = check_scenes(&experiments, spec.seed)?;
    let mut cells = Cells::plan(&experiments, spec.seed)?;
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_owned(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent)
        .with_context(|| format!("cannot create '{}'", parent.display()))?;
    if out.is_file() {
        anyhow::bail!("cannot write '{}': it is a file", out.display());
    }
    let staging = tempfile::Builder::new()
        .prefix(".raylab-run-")
        .tempdir_in(&parent)
        .map_err(|e| std::io::Error::from(e.kind()))
        .with_context(|| format!("cannot create '{}'", out.display()))?;
    output::pending(staging.path());
    let dir = staging.path().to_owned();
    let mut provenance = Provenance::capture();
    write_json(&dir.join("run.json"), &provenance)?;
    let ctx = RunContext {
        seed: spec.seed,
        commit: provenance.commit.clone(),
        machine: provenance.cpu.clone(),
    };

    let started = Instant::now();
    let bar = progress((timing::BLOCKS + cells.len()) as u64, "structures");
    for block in 0..timing::BLOCKS {
        bar.set_message(format!("timing block {} of {}", block + 1, timing::BLOCKS));
        cells.add_block(timing_process(args, block, &dir)?)?;
        bar.inc(1);
    }
    cells.finish(&scenes, &bar)?;
    bar.finish_and_clear();
    let mut sections = Vec::new();
    for (e, exp) in experiments.iter().enumerate() {
        let csv_path = dir.join(format!("{}.csv", exp.stem()));
        let mut rows = if sweep::times_structures(exp.kind) {
            cells.rows(e, exp)
        } else {
            measure_other(exp, &scenes, ctx.seed)?
        };
        rows.extend(
            exp.skipped_scenes(ctx.seed)
                .into_iter()
                .map(|(scene, why)| Record {
                    experiment: exp.kind.name().into(),
                    scene,
                    seed: ctx.seed,
                    skipped: why,
                    ..Record::default()
                }),
        );
        let rows: Vec<Record> = rows
            .into_iter()
            .map(|mut r| {
                r.commit = ctx.commit.clone();
                r.machine = ctx.machine.clone();
                r
            })
            .collect();
        AtomicFile::create(&csv_path)?.commit(&to_csv(&rows)?)?;
        let plots = plot::charts_for(&rows)
            .into_iter()
            .map(|(stem, chart)| plot::draw(&chart, &dir, &stem).map(|files| (stem, files)))
            .collect::<Result<Vec<_>>>()?;
        sections.push(report::Section {
            experiment: exp.clone(),
            csv: csv_path,
            rows,
            plots,
        });
    }
    provenance.finish();
    write_json(&dir.join("run.json"), &provenance)?;
    let text = report::render(
        &spec.suite,
        &provenance,
        &sections,
        started.elapsed(),
        args.quick,
    );
    AtomicFile::create(&dir.join("REPORT.md"))?.commit(text.as_bytes())?;
    publish(staging, &out)?;
    let mut stdout = std::io::stdout().lock();
    if let Some(summary) = report::summary(&sections) {
        writeln!(stdout, "{summary}").context(output::STDOUT)?;
    }
    Ok(out)
}

/// Runs one timing block of every structure cell in a process of its own (this binary,
/// `run --timing-block`), and reads back what it measured.
fn timing_process(args: &RunArgs, block: usize, dir: &Path) -> Result<Vec<UnitBlock>> {
    let file = dir.join(format!("block-{block}.json"));
    let exe = std::env::current_exe().context("cannot find the raylab binary to time a block")?;
    let mut command = std::process::Command::new(exe);
    command.arg("run");
    command.args(args.spec.iter());
    if args.quick {
        command.arg("--quick");
    }
    command
        .arg("--timing-block")
        .arg(block.to_string())
        .arg("--block-out")
        .arg(&file);
    let status = command
        .status()
        .context("cannot start the process of a timing block")?;
    anyhow::ensure!(
        status.success(),
        "timing block {} failed ({status})",
        block + 1
    );
    let text = std::fs::read(&file).with_context(|| format!("cannot read '{}'", file.display()))?;
    let measured = serde_json::from_slice(&text)
        .with_context(|| format!("'{}': not a timing block", file.display()))?;
    std::fs::remove_file(&file).with_context(|| format!("cannot remove '{}'", file.display()))?;
    Ok(measured)
}

/// `raylab run --timing-block K`: times block K of every structure cell of the spec and
/// writes the passes and build times to `--block-out`, as JSON.
pub fn time_block(args: &RunArgs) -> Result<()> {
    let (spec, experiments) = args.load()?;
    let (Some(block), Some(out)) = (args.timing_block, &args.block_out) else {
        anyhow::bail!("--timing-block needs --block-out");
    };
    let mut cells = Cells::plan(&experiments, spec.seed)?;
    let mut scenes = HashMap::new();
    for name in cells.scene_names() {
        let scene = raylab_datasets::resolve(&name).with_context(|| format!("scene '{name}'"))?;
        scenes.insert(name, scene);
    }
    let measured = cells.time_block(&scenes, block)?;
    write_json(out, &measured)
}

/// Resolves every scene of every experiment once, so that a misspelt scene or a size
/// beyond the generators' limits fails before anything is measured or written, and
/// prints each one's summary and the defaults its loader assumed. Returns them by name,
/// for the whole run.
fn check_scenes(experiments: &[Experiment], seed: u64) -> Result<HashMap<String, Scene>> {
    let mut scenes: HashMap<String, Scene> = HashMap::new();
    let mut order = Vec::new();
    for (i, exp) in experiments.iter().enumerate() {
        for name in exp.scene_names(seed) {
            if let std::collections::hash_map::Entry::Vacant(slot) = scenes.entry(name.clone()) {
                let scene = raylab_datasets::resolve(&name).with_context(|| {
                    format!("experiment {} ({}): scene '{name}'", i + 1, exp.kind.name())
                })?;
                order.push(name);
                slot.insert(scene);
            }
        }
    }
    // Only once every scene is known good: bad input prints one line, the error.
    for name in &order {
        crate::print_traced_scene_notes(&scenes[name]);
    }
    let skipped: std::collections::BTreeMap<String, String> = experiments
        .iter()
        .flat_map(|e| e.skipped_scenes(seed))
        .collect();
    for (name, why) in &skipped {
        crate::progress::note(name, &format!("skipped: {why}"));
    }
    Ok(scenes)
}

/// Moves the finished `staging` directory onto `out`: the previous results aside first,
/// then the new ones in, then the previous ones removed.
fn publish(staging: tempfile::TempDir, out: &Path) -> Result<()> {
    let cannot = || format!("cannot write '{}'", out.display());
    let new = staging.keep();
    let old = if out.exists() {
        let old = new.with_extension("old");
        output::pending(&old);
        std::fs::rename(out, &old).with_context(cannot)?;
        Some(old)
    } else {
        None
    };
    if let Err(e) = std::fs::rename(&new, out) {
        if let Some(old) = &old {
            let _ = std::fs::rename(old, out);
        }
        let _ = std::fs::remove_dir_all(&new);
        return Err(e).with_context(cannot);
    }
    output::done(&new);
    if let Some(old) = old {
        std::fs::remove_dir_all(&old).with_context(cannot)?;
        output::done(&old);
    }
    Ok(())
}

fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<()> {
    let text = serde_json::to_string_pretty(value)?;
    AtomicFile::create(path)?.commit(text.as_bytes())
}

/// Runs an experiment that times kernels or renders rather than structures.
fn measure_other(
    exp: &Experiment,
    scenes: &HashMap<String, Scene>,
    seed: u64,
) -> Result<Vec<Record>> {
    let names = exp.scene_names(seed);
    let bar = progress(names.len() as u64, exp.kind.name());
    let mut rows: Vec<Record> = Vec::new();
    for name in &names {
        bar.set_message(name.clone());
        let scene = &scenes[name];
        for &threads in &exp.threads {
            rows.extend(match exp.kind {
                Kind::TimeVsError => kernels::measure(scene, exp, threads, seed)?,
                _ => renders::measure(scene, exp, threads, seed)?,
            });
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok(rows)
}
