//! `REPORT.md`: the tables and plots of a run, each with a one-line caption.

use crate::analysis;
use crate::provenance::Provenance;
use crate::record::Record;
use crate::spec::{Experiment, Kind};
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write;
use std::path::PathBuf;
use std::time::Duration;

/// One experiment's results as the report shows them.
pub struct Section {
    /// The experiment as run.
    pub experiment: Experiment,
    pub csv: PathBuf,
    pub rows: Vec<Record>,
    /// Its charts: file stem and the files written.
    pub plots: Vec<(String, Vec<PathBuf>)>,
}

fn caption(kind: Kind) -> &'static str {
    match kind {
        Kind::Scaling => {
            "How build time, trace time per ray, work per ray and memory grow with the number of primitives."
        }
        Kind::Scenes => {
            "Every structure on every scene and ray kind: the winner of each cell, when a build pays off, and every row's throughput."
        }
        Kind::Params => {
            "Each point is one parameter setting: build time against trace time; the front marks settings nothing beats on both."
        }
        Kind::SahVsMeasured => {
            "Predicted SAH cost of each tree against the cost its rays measured, with the same constants."
        }
        Kind::KernelPrecision => {
            "Each triangle kernel (f32 watertight, f32 Möller–Trumbore, f64 watertight) on rays aimed at vertices and edge midpoints (from inside closed meshes), grazing rays and random rays, with the scene at the origin, moved 1e2 to 1e6 away and scaled by 1e-4 and 1e4: the time of one ray/triangle test against leaks (the f64 reference hits, the kernel finds nothing), wrong primitives (against the f64 reference, where it is not ambiguous) and t error. A wrong primitive near a vertex is a neighbour of the right one: f32 cannot tell them apart there."
        }
        Kind::OffsetEpsilon => {
            "Secondary rays from every primary hit, one leaving the surface and one refracted into it, with the origin moved off the surface by a fixed fraction of the scene's extent or by the error-bounded offset, at the origin and 1e4 extents away: self-hits against missed contacts and tunnelling, all against an f64 reference from the exact hit point, and the time of spawning and tracing them."
        }
        Kind::RenderTermination => {
            "Render time against image error over depth limit × strength cut-off, on scenes of deep ray trees, against a far deeper reference that cuts only rays too weak for 8 bits to show: RMSE over linear radiance and PSNR of the 8-bit sRGB images, an error image per setting, and the Pareto fronts of time against each."
        }
        Kind::Threads => {
            "Build and trace speed-up over one thread, and efficiency (speed-up ÷ threads), per structure; serial builds are marked."
        }
        Kind::Animation => {
            "Instances moving over frames (two keyframes each, linear between): each frame the top level over the instances is rebuilt, or the first frame's tree refitted, or the scene flattened and built whole; the update's time, then the trace time and work of the same rays after it. The bottom levels are built once and are not in the update times."
        }
        Kind::Bounds => {
            "One binary BVH (bvh:width=2) with three kinds of node bound over the same tree and leaves: axis-aligned boxes, oriented boxes fitted by PCA, and 14-DOPs (Kay & Kajiya 1986); boxes and primitives tested per ray, bytes per node, build time (with every node's fit) and trace time per ray, each with its ratio to the boxes'. An oriented-box or 14-DOP test counts as one box test although it costs more."
        }
        Kind::Ablation => {
            "Render time and rays traced with every skip rule on, each one off alone, and all off, timed round robin, each render's time paired with the one with all on of the same round (the ratio); every image was asserted bit-identical to the one with all on."
        }
    }
}

pub(crate) fn cell(v: Option<f64>) -> String {
    match v {
        None => String::new(),
        Some(0.0) => "0".into(),
        Some(x) if x.abs() >= 100.0 => format!("{x:.0}"),
        Some(x) if x.abs() >= 1.0 => format!("{x:.2}"),
        Some(x) if x.abs() >= 0.01 => format!("{x:.3}"),
        Some(x) => format!("{x:.1e}"),
    }
}

/// A scene name without the `builtin:` prefix, as tables show it.
pub fn short_scene(s: &str) -> &str {
    s.strip_prefix("builtin:").unwrap_or(s)
}

/// `*` after a timing whose 95% interval is wider than ±5%.
fn flag(r: &Record) -> &'static str {
    if r.unstable == Some(true) { " *" } else { "" }
}

/// A ratio with its interval: `0.52 (0.50–0.55)`.
fn ratio_cell(r: &Record) -> String {
    match (r.rel_median, r.rel_ci_lo, r.rel_ci_hi) {
        (Some(m), Some(lo), Some(hi)) => format!("{:.2} ({:.2}–{:.2})", m, lo, hi),
        _ => String::new(),
    }
}

/// Throughput in Mrays/s, one row per scene and ray kind, one column per structure.
fn summary_table(rows: &[Record]) -> String {
    pivot(rows, |r| {
        r.mrays_per_s
            .map(|_| format!("{}{}", cell(r.mrays_per_s), flag(r)))
    })
}

/// The paired ratio of each structure's time per ray to the reference's, with its 95%
/// interval, laid out as [`summary_table`].
fn ratio_table(rows: &[Record]) -> String {
    pivot(rows, |r| r.rel_median.map(|_| ratio_cell(r)))
}

/// One row per scene and ray kind, one column per structure, `value` in the cells.
fn pivot(rows: &[Record], value: impl Fn(&Record) -> Option<String>) -> String {
    let mut structures: Vec<String> = Vec::new();
    let mut table: BTreeMap<(String, String), BTreeMap<String, String>> = BTreeMap::new();
    // Bare names where each structure appears in one configuration; the full
    // configurations are in the rows below and in the CSV.
    let name_of = crate::plot::short_labels(rows);
    for r in rows {
        let Some(v) = value(r) else { continue };
        let name = name_of(r);
        if !structures.contains(&name) {
            structures.push(name.clone());
        }
        table
            .entry((short_scene(&r.scene).to_owned(), r.ray_kind.clone()))
            .or_default()
            .insert(name, v);
    }
    let mut out = format!("| scene | rays | {} |\n", structures.join(" | "));
    let _ = writeln!(out, "|---|---|{}", "---:|".repeat(structures.len()));
    for ((scene, kind), cells) in &table {
        let vals: Vec<&str> = structures
            .iter()
            .map(|s| cells.get(s).map_or("", String::as_str))
            .collect();
        let _ = writeln!(out, "| {scene} | {kind} | {} |", vals.join(" | "));
    }
    out
}

fn rows_table(rows: &[Record]) -> String {
    let mut out = String::from(
        "| scene | structure | variant | rays | threads | build ms | trace ms (95% CI) | repeats | Mrays/s | ratio (95% CI) | nodes/ray | boxes/ray | prims/ray | MiB | SAH | error | mismatches |\n|---|---|---|---:|---:|---:|---|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        let trace = match (r.trace_ms_median, r.trace_ms_ci_lo, r.trace_ms_ci_hi) {
            (Some(m), Some(lo), Some(hi)) => format!(
                "{} ({}–{}){}",
                cell(Some(m)),
                cell(Some(lo)),
                cell(Some(hi)),
                flag(r)
            ),
            _ => String::new(),
        };
        let rays = match r.sample {
            Some(s) if s < r.rays => format!("{} of {} {}", s, r.rays, r.ray_kind),
            _ => format!("{} {}", r.rays, r.ray_kind),
        };
        let error = r
            .error
            .map(|e| format!("{} {}", cell(Some(e)), r.error_metric))
            .unwrap_or_default();
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            short_scene(&r.scene),
            r.accel,
            r.variant,
            rays,
            r.threads,
            cell(r.build_ms),
            trace,
            r.repeats.map(|n| n.to_string()).unwrap_or_default(),
            cell(r.mrays_per_s),
            ratio_cell(r),
            cell(r.nodes_per_ray),
            cell(r.boxes_per_ray),
            cell(r.prims_per_ray),
            cell(r.mem_bytes.map(|b| b as f64 / (1024.0 * 1024.0))),
            cell(r.sah_cost),
            error,
            r.mismatches.map(|m| m.to_string()).unwrap_or_default(),
        );
    }
    out
}

/// The summary tables of the `scenes` experiment (throughput, and time per ray relative
/// to the reference with its interval), as the report and `raylab run`'s standard output
/// show them; `None` when the suite has no `scenes` experiment.
pub fn summary(sections: &[Section]) -> Option<String> {
    let s = sections
        .iter()
        .find(|s| s.experiment.kind == Kind::Scenes)?;
    let mut out = format!(
        "## Summary: million rays per second\n\n{}",
        summary_table(&s.rows)
    );
    let reference = s.rows.iter().find(|r| !r.rel_to.is_empty());
    if let Some(reference) = reference {
        let _ = writeln!(
            out,
            "\n## Summary: time per ray relative to `{}` (paired, 95% interval)\n\n{}",
            reference.rel_to,
            ratio_table(&s.rows)
        );
    }
    Some(out)
}

/// The machines that measured: `CPU (N cores)`, and for a merged run how many shards
/// ran on which hosts of each.
fn machines(p: &Provenance) -> String {
    if p.parts.is_empty() {
        return format!("{} ({} cores)", p.cpu, p.cores);
    }
    let mut hosts: BTreeMap<(&str, usize), BTreeSet<&str>> = BTreeMap::new();
    for m in p.measurers() {
        hosts
            .entry((m.cpu.as_str(), m.cores))
            .or_default()
            .insert(m.host.as_str());
    }
    let list: Vec<String> = hosts
        .iter()
        .map(|((cpu, cores), hosts)| {
            let noun = if hosts.len() == 1 { "host" } else { "hosts" };
            let hosts: Vec<&str> = hosts.iter().copied().collect();
            format!("{cpu} ({cores} cores; {noun} {})", hosts.join(", "))
        })
        .collect();
    format!("{} in {} shards", list.join(" and "), p.parts.len())
}

/// How the run's structure cells were timed: blocks and the rounds each makes at least,
/// per experiment where they differ.
fn block_plan(sections: &[Section], quick: bool) -> String {
    let mut plans: BTreeMap<(usize, usize), Vec<String>> = BTreeMap::new();
    for s in sections {
        let e = &s.experiment;
        if crate::sweep::times_structures(e.kind) {
            let rounds = crate::sweep::block_schedule(e).min_rounds;
            plans.entry((e.blocks, rounds)).or_default().push(e.stem());
        }
    }
    let plan =
        |(blocks, rounds): (usize, usize)| format!("{blocks} blocks of at least {rounds} rounds");
    let text = match plans.len() {
        0 => plan((crate::timing::BLOCKS, crate::spec::BLOCK_ROUNDS)),
        1 => plans.into_keys().map(plan).collect(),
        _ => plans
            .into_iter()
            .map(|(k, names)| format!("{} ({})", plan(k), names.join(", ")))
            .collect::<Vec<_>>()
            .join(", "),
    };
    if quick {
        format!(
            "{text} (`--quick` takes at most {})",
            crate::spec::QUICK_BLOCKS
        )
    } else {
        text
    }
}

/// Renders the whole report of a run (or a merged one) that took `elapsed`.
pub fn render(p: &Provenance, sections: &[Section], elapsed: Duration) -> String {
    let mut out = format!("# raylab results: suite `{}`", p.spec.suite);
    if p.spec.quick {
        out.push_str(" (quick)");
    }
    if let Some(record) = &p.shard {
        let _ = write!(
            out,
            ", shard {} of {}",
            record.shard.index, record.shard.count
        );
    }
    out.push_str("\n\n");
    // A merge's own toolchain is not the one that measured; the parts agree on commit
    // and profile (the merge checks), so the first part's stand for all.
    let measured = p.measurers()[0];
    let _ = writeln!(
        out,
        "Measured on {}, {}, {} build, commit `{}`, in {:.0} s. Every structure's answers were compared with the naive structure's before its speed was recorded (the `mismatches` column).\n\n\
         **How to read the timings.** Every structure cell (scene × ray kind × threads) is timed in {}, each block in a process of its own, because processes disagree by more than the passes within one do. Within a block the structures are timed round robin after one warm-up pass each, repeat r of every structure before repeat r + 1 of any, the order rotated each round. Tables use the wall clock (what a user waits for; the CSV has the tracing threads' CPU time beside it, which is lower where the machine took the core away). A timing's 95% interval is Student's t interval of the mean of the block medians' logarithms (processes move a time by a factor, and so the interval never reaches below zero), widened to contain the order-statistic interval of all passes (Kalibera and Jones 2013); builds are timed once per block, with the same interval over blocks; a `*` marks a timing whose interval is wider than ±5%. The **ratio** is a structure's time per ray divided by the reference's in the same round, its median over all rounds, with the same interval over blocks: on a shared machine it is the figure that survives drift, so compare structures by it. A cell that two experiments measure (same scene, ray kind, rays, threads, repeats and structures) is measured once and shown in both. Counts come from a separate counted pass and are exact.\n",
        machines(p),
        measured.rustc,
        measured.profile,
        measured.commit,
        elapsed.as_secs_f64(),
        block_plan(sections, p.spec.quick),
    );
    if p.hosts.len() > 1 {
        let _ = writeln!(
            out,
            "The shards ran on {} hosts ({}): ratios are taken within a cell, on one host, but absolute times of two hosts compare only where the machines are alike (the CSV's `host` column says which measured each row).\n",
            p.hosts.len(),
            p.hosts.join(", ")
        );
    }
    if let Some(summary) = summary(sections) {
        let _ = writeln!(out, "{summary}");
    }
    let unstable = sections
        .iter()
        .flat_map(|s| &s.rows)
        .filter(|r| r.unstable.is_some());
    let (n, bad) = unstable.fold((0, 0), |(n, b), r| {
        (n + 1, b + usize::from(r.unstable == Some(true)))
    });
    let _ = writeln!(
        out,
        "Timings whose interval is wider than ±5% (`*`): {bad} of {n}.\n"
    );
    let mismatched: u64 = sections
        .iter()
        .flat_map(|s| &s.rows)
        .filter_map(|r| r.mismatches)
        .sum();
    let _ = writeln!(
        out,
        "Mismatches against naive over the whole run: **{mismatched}**.\n"
    );
    for s in sections {
        let file = s
            .csv
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_default();
        let _ = writeln!(
            out,
            "## {} ([{file}]({file}))\n\n{}\n",
            s.experiment.stem(),
            caption(s.experiment.kind)
        );
        let _ = write!(out, "{}", analysis::skipped_lines(&s.rows));
        match s.experiment.kind {
            Kind::SahVsMeasured => {
                let _ = writeln!(
                    out,
                    "Correlation of the predicted SAH cost with what was measured, per scene and ray kind over all the structures of the experiment, each family (k-d trees, BVHs) and each structure's parameter sweep, wherever three or more structures make a group (Pearson's r, Spearman's ρ), under the scoring constants C_t = C_i = 1 (a box or plane test and a primitive test cost the same):\n\n{}",
                    analysis::sah_table(&s.rows)
                );
            }
            Kind::Scenes => {
                let _ = writeln!(
                    out,
                    "**Winners.** The fastest structure of every cell, by median time per ray, with its paired time ratio to the runner-up (below 1: faster; a tie when the interval reaches 1) and both structures' work per ray:\n\n{}",
                    analysis::winners_table(&s.rows)
                );
                let _ = writeln!(
                    out,
                    "**When a build pays off.** Total time = build + N × time per ray, from the medians (intervals from the ends of both intervals); which structure finishes N rays soonest as N grows, and the ray count after which each build beats tracing with naive:\n\n{}",
                    analysis::payoff_table(&s.rows)
                );
                for ((scene, threads), kind, costs) in analysis::payoff_cells(&s.rows) {
                    let _ = writeln!(
                        out,
                        "<details><summary>Crossovers on {} ({kind} rays, {threads} thread(s)): after how many rays the row's structure is done sooner than the column's</summary>\n\n{}\n</details>\n",
                        short_scene(&scene),
                        analysis::crossover_matrix(&costs)
                    );
                }
            }
            Kind::Threads => {
                let _ = writeln!(out, "{}", analysis::threads_table(&s.rows));
            }
            Kind::KernelPrecision => {
                let _ = writeln!(out, "{}", crate::kernels::table(&s.rows));
            }
            Kind::OffsetEpsilon => {
                let _ = writeln!(out, "{}", crate::offsets::table(&s.rows));
            }
            Kind::Animation => {
                let _ = writeln!(out, "{}", crate::animation::table(&s.rows));
            }
            Kind::Bounds => {
                let _ = writeln!(out, "{}", crate::bounds::table(&s.rows));
            }
            Kind::RenderTermination => {
                let _ = writeln!(
                    out,
                    "Every setting and the reference timed round robin; **rays** is every ray the render traced (primary, shadow, reflection, refraction); PSNR ∞ means an 8-bit image equal to the reference's (its `psnr_db` row's `error` is empty in the CSV). A setting is on a **front** when no other render is at least as fast and at least as close to the reference, one of the two strictly. Error images: per pixel the largest channel difference from the reference in linear radiance, viridis on a log scale from {:.1e} (half the finest 8-bit step; below, the darkest colour) to {} (above, the brightest), alike for every scene and setting.\n\n{}",
                    crate::renders::ERROR_FLOOR,
                    crate::renders::ERROR_TOP,
                    crate::renders::termination_table(&s.rows, &s.experiment.stem())
                );
            }
            _ => {}
        }
        for (stem, _) in &s.plots {
            let _ = writeln!(out, "![{stem}]({stem}.png)\n");
        }
        let _ = writeln!(
            out,
            "<details><summary>All rows</summary>\n\n{}\n</details>\n",
            rows_table(&s.rows)
        );
    }
    out
}

/// The line of a Markdown `table` that has a cell holding exactly `key`.
#[cfg(test)]
pub(crate) fn table_line(table: &str, key: &str) -> String {
    table
        .lines()
        .find(|l| l.contains(&format!("| {key} |")))
        .unwrap_or_else(|| panic!("no line for {key} in\n{table}"))
        .to_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_pivots_structures_into_columns() {
        let r = |accel: &str, kind: &str, m: f64| Record {
            scene: "builtin:soup".into(),
            accel: accel.into(),
            ray_kind: kind.into(),
            mrays_per_s: Some(m),
            ..Record::default()
        };
        let t = summary_table(&[
            r("naive", "random", 0.01),
            r("bvh", "random", 12.5),
            r("bvh", "primary", 30.0),
        ]);
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines[0], "| scene | rays | naive | bvh |");
        assert_eq!(lines[2], "| soup | primary |  | 30.00 |");
        assert_eq!(lines[3], "| soup | random | 0.010 | 12.50 |");
    }

    #[test]
    fn the_block_plan_says_what_each_experiment_ran() {
        let spec = crate::spec::Spec::parse(
            "suite = \"x\"\n\
             [[experiment]]\nkind = \"scenes\"\nscenes = [\"builtin:spheres\"]\n\
             [[experiment]]\nkind = \"threads\"\nscenes = [\"builtin:spheres\"]\nblocks = 3\nblock_rounds = 2\n\
             [[experiment]]\nkind = \"render-termination\"\nscenes = [\"builtin:spheres\"]\n",
            "x.toml",
        )
        .unwrap();
        let sections: Vec<Section> = spec
            .experiments
            .into_iter()
            .map(|experiment| Section {
                experiment,
                csv: PathBuf::new(),
                rows: Vec::new(),
                plots: Vec::new(),
            })
            .collect();
        assert_eq!(
            block_plan(&sections, false),
            "3 blocks of at least 2 rounds (threads), 5 blocks of at least 3 rounds (scenes)"
        );
        assert_eq!(
            block_plan(&sections[..1], true),
            "5 blocks of at least 3 rounds (`--quick` takes at most 3)"
        );
        assert_eq!(
            block_plan(&sections[2..], false),
            "5 blocks of at least 3 rounds"
        );
    }
}
