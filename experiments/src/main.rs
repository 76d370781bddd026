//! `raylab`: cross-check acceleration structures, trace ray files, render, run experiments,
//! list and write scenes.
//!
//! Exit codes: 0 success, 1 `check` or `bench` found mismatches in a structure that
//! answers with raylab's kernels (Embree's are reported only) or `stress` a non-zero
//! required-zero count, 2 bad input (usage errors from clap, and every error this binary
//! reports as one `raylab: error: ...` line).

mod analysis;
mod animation;
mod args;
mod bench;
mod bounds;
mod check;
mod cost;
mod kernels;
mod measure;
mod merge;
mod offsets;
// `gen` is a reserved keyword in edition 2024; the file keeps the subcommand's name.
#[path = "gen.rs"]
mod generate;
mod output;
mod plot;
mod progress;
mod provenance;
mod raysfile;
mod record;
mod render;
mod renders;
mod report;
mod run;
mod scenes;
mod shard;
mod spec;
mod stress;
mod sweep;
mod table;
mod timing;
mod trace;

use anyhow::Context;
use clap::{Parser, Subcommand};
use std::io::Write;
use std::process::ExitCode;

/// Command line of the `raylab` binary.
#[derive(Debug, Parser)]
#[command(
    name = "raylab",
    version,
    about = "Compare ray-tracing acceleration structures"
)]
struct Cli {
    /// Print no progress bars, scene summaries or notes: standard error carries errors
    /// only.
    #[arg(long, short, global = true)]
    quiet: bool,
    /// What to do.
    #[command(subcommand)]
    command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
enum Command {
    /// Trace seeded ray sets through structures and count disagreements with naive.
    Check(check::CheckArgs),
    /// Time builds and traversals of structures on one scene and ray kind.
    Bench(bench::BenchArgs),
    /// Trace the rays of a CSV file and write one hit row per ray and structure.
    Trace(trace::TraceArgs),
    /// Render a scene with the Whitted renderer through one structure, to PNG.
    Render(render::RenderArgs),
    /// List the built-in scene generators and their parameters, and the real meshes.
    Scenes,
    /// Write a built-in scene as OBJ + MTL.
    Gen(generate::GenArgs),
    /// Run a suite of experiments (the default suite when no spec is given), or one
    /// shard of it.
    Run(run::RunArgs),
    /// Join the shards of a run (`run --shard K/N`) into the results of the whole run.
    Merge(merge::MergeArgs),
    /// Redraw the plots of a results CSV file (PNG and SVG).
    Plot(PlotArgs),
    /// Run the stress suite (leaks, shared edges, far from the origin, degenerate rays
    /// and scenes, self-intersection) over every structure and both triangle kernels.
    Stress(stress::StressArgs),
}

/// Arguments of `raylab plot`.
#[derive(Debug, clap::Args)]
struct PlotArgs {
    /// A results CSV written by `raylab run` or `raylab bench`.
    csv: std::path::PathBuf,
    /// Where to write the plots (default: beside the CSV).
    #[arg(long)]
    out: Option<std::path::PathBuf>,
}

/// Exit code when `check` or `bench` finds a structure with raylab's kernels that
/// disagrees with the reference, or `stress` a non-zero required-zero count.
const EXIT_MISMATCH: u8 = 1;
/// Exit code for bad input of any kind (the same code clap uses for usage errors).
const EXIT_BAD_INPUT: u8 = 2;

/// Prints a scene's summary and what its loader or generator assumed, on standard error
/// (standard output carries the results).
fn print_scene_notes(scene: &raylab_scene::Scene) {
    if progress::quiet() {
        return;
    }
    eprintln!("raylab: scene {}", scene.summary());
    for note in &scene.notes {
        progress::note(&scene.name, note);
    }
}

/// [`print_scene_notes`] for the commands that trace rays through the structures alone
/// (`trace`, `check`, `bench`, `run`): they say that the scene's planes, which `render`
/// draws, take no part, since no finite structure holds an unbounded plane.
fn print_traced_scene_notes(scene: &raylab_scene::Scene) {
    print_scene_notes(scene);
    if !scene.planes.is_empty() {
        progress::note(
            &scene.name,
            &format!(
                "its {} plane(s) are drawn by render but not traced here: rays meet the \
                 structure's primitives only",
                scene.planes.len()
            ),
        );
    }
}

/// Says, for each structure that answers with its own kernels (Embree), how its
/// mismatches are counted.
fn print_kernel_notes(configs: &[raylab_accel::AccelConfig]) {
    for c in configs.iter().filter(|c| !c.own_kernels()) {
        progress::note(
            c.name(),
            "answers with its own kernels; its mismatches count rays whose hit or miss or \
             primitive ids differ from naive's, not bits",
        );
    }
}

/// clap's usage error as one line: its first paragraph (the message and any list of
/// missing arguments) joined, without the `error:` prefix, the usage and the help hint,
/// so that usage errors look like every other error of this binary.
fn one_line(e: &clap::Error) -> String {
    let text = e.render().to_string();
    let mut paragraphs = text.split("\n\n");
    let first = paragraphs.next().unwrap_or_default();
    // clap's tips ("a similar argument exists: '--quick'") follow in paragraphs of their
    // own; they are what the user needs, so they join the line.
    let tips = paragraphs
        .flat_map(str::lines)
        .map(str::trim)
        .filter(|l| l.starts_with("tip:"));
    let joined: Vec<&str> = first
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .chain(tips)
        .collect();
    joined.join(" ").trim_start_matches("error: ").to_owned()
}

/// Says where the report of a run or merge into `dir` is.
fn wrote_report(dir: std::path::PathBuf) -> anyhow::Result<bool> {
    let mut out = std::io::stdout().lock();
    writeln!(out, "wrote {}", dir.join("REPORT.md").display()).context(output::STDOUT)?;
    Ok(true)
}

fn main() -> ExitCode {
    // A process `raylab stress` started to measure one build's memory does only that.
    if raylab_stress::answer_build_probe() {
        return ExitCode::SUCCESS;
    }
    output::remove_pending_on_interrupt();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        // --help and --version print to stdout and succeed; a bare `raylab` prints the
        // help, which is what a user who typed nothing needs.
        Err(e)
            if !e.use_stderr()
                || e.kind() == clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand =>
        {
            e.exit()
        }
        Err(e) => {
            eprintln!("raylab: error: {}", one_line(&e));
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    progress::set_quiet(cli.quiet);
    let result = match &cli.command {
        Command::Check(args) => check::run(args).map(|mismatches| mismatches == 0),
        Command::Bench(args) => bench::run(args).map(|mismatches| mismatches == 0),
        Command::Trace(args) => trace::run(args).map(|()| true),
        Command::Stress(args) => stress::run(args).map(|failed| failed == 0),
        Command::Render(args) => render::run(args).map(|()| true),
        Command::Gen(args) => generate::run(args).map(|()| true),
        Command::Scenes => scenes::print(&mut std::io::stdout().lock())
            .context(output::STDOUT)
            .map(|()| true),
        Command::Run(args) if args.is_timing_block() => run::time_block(args).map(|()| true),
        Command::Run(args) => run::run(args).and_then(wrote_report),
        Command::Merge(args) => merge::run(args).and_then(wrote_report),
        Command::Plot(args) => {
            let dir = args.out.clone().unwrap_or_else(|| {
                args.csv
                    .parent()
                    .map(|p| p.to_path_buf())
                    .unwrap_or_default()
            });
            plot::plot_file(&args.csv, &dir).and_then(|files| {
                let mut out = std::io::stdout().lock();
                for f in files {
                    writeln!(out, "wrote {}", f.display()).context(output::STDOUT)?;
                }
                Ok(true)
            })
        }
    };
    match result {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(EXIT_MISMATCH),
        Err(e) => {
            // `{:#}` puts anyhow's whole context chain on one line.
            eprintln!("raylab: error: {e:#}");
            ExitCode::from(EXIT_BAD_INPUT)
        }
    }
}
