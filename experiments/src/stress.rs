//! `raylab stress`: the stress suite of `raylab_stress` (leaks, shared edges, far
//! from the origin, degenerate rays and scenes, self-intersection) for every registered
//! structure and both triangle kernels, as a table and optionally a CSV.
//!
//! The CSV has its own schema, one row per case × structure × kernel:
//! `case,structure,kernel,rays,failures,worst_error,build_bytes,required_zero,skipped,note,commit`.
//! `worst_error` is empty where the case has no error measure; `build_bytes` is the peak
//! build memory in bytes on `build-memory` rows and empty elsewhere; `skipped` is true
//! where the case's input is absent (the bunny not fetched), and `note` says why, or
//! that naive traced fewer rays, or which bound was checked.

use crate::output::{AtomicFile, STDOUT, create_parent_dirs};
use anyhow::{Context, Result};
use raylab_stress::{self as stress, Budget, Row};
use std::io::Write;
use std::path::PathBuf;

/// Arguments of `raylab stress`.
#[derive(Debug, clap::Args)]
pub struct StressArgs {
    /// The test-suite size (seconds) instead of the full one (minutes).
    #[arg(long)]
    quick: bool,
    /// Also write the rows as CSV here (parent directories are created).
    #[arg(long, value_name = "OUT.csv")]
    csv: Option<PathBuf>,
}

/// Runs every case and prints the table; returns how many rows have a non-zero
/// required-zero count.
pub fn run(args: &StressArgs) -> Result<u64> {
    // Before the work: an unwritable path is bad input, reported at once.
    let csv_out = match &args.csv {
        Some(path) => {
            create_parent_dirs(path)?;
            Some(AtomicFile::create(path)?)
        }
        None => None,
    };
    let budget = if args.quick {
        Budget::Quick
    } else {
        Budget::Full
    };
    // Each measured build runs in a fresh `raylab`, which main() hands to
    // `answer_build_probe` before parsing arguments.
    let bar = crate::progress::bar(stress::GROUPS.len() as u64, "stress");
    let rows = stress::all(budget, &stress::ProbeCommand::default(), |i, name| {
        bar.set_position(i as u64);
        bar.set_message(name);
    });
    bar.finish_and_clear();
    if let (Some(file), Some(path)) = (csv_out, &args.csv) {
        let csv = csv_bytes(&rows, &crate::provenance::git_commit())
            .with_context(|| format!("cannot write '{}'", path.display()))?;
        file.commit(&csv)?;
    }
    let failed = rows.iter().filter(|r| r.failed()).count() as u64;
    let mut out = std::io::stdout().lock();
    write_table(&mut out, &rows).context(STDOUT)?;
    if let Some(path) = &args.csv {
        writeln!(out, "wrote {} ({} rows)", path.display(), rows.len()).context(STDOUT)?;
    }
    let skipped = rows.iter().filter(|r| r.skipped).count();
    if skipped > 0 {
        writeln!(out, "skipped: {skipped} rows (their notes say why)").context(STDOUT)?;
    }
    if failed == 0 {
        writeln!(out, "required-zero failures: 0")
    } else {
        writeln!(out, "required-zero failures: {failed} rows (FAILED)")
    }
    .context(STDOUT)?;
    Ok(failed)
}

/// The worst error as a cell: empty where the case has none.
fn error_cell(row: &Row) -> String {
    row.worst_error
        .map(|e| format!("{e:.3e}"))
        .unwrap_or_default()
}

/// The peak build memory as a cell, in MiB: empty where the row has none.
fn memory_cell(row: &Row) -> String {
    row.build_bytes
        .map(|b| format!("{:.1}", b as f64 / (1u64 << 20) as f64))
        .unwrap_or_default()
}

/// One aligned line per row; a required-zero row that failed is marked `FAIL`, a
/// reported row with failures `(reported)`, a row that could not run `skipped`; the
/// note follows the status.
fn write_table(out: &mut impl Write, rows: &[Row]) -> std::io::Result<()> {
    let case_w = rows.iter().map(|r| r.case.len()).max().unwrap_or(4).max(4);
    let acc_w = rows
        .iter()
        .map(|r| r.structure.len())
        .max()
        .unwrap_or(9)
        .max(9);
    writeln!(
        out,
        "{:case_w$}  {:acc_w$}  {:15}  {:>8}  {:>8}  {:>10}  {:>9}  status",
        "case", "structure", "kernel", "rays", "failures", "worst_err", "build_MiB"
    )?;
    for r in rows {
        let status = match (r.skipped, r.failures, r.required_zero) {
            (true, _, _) => "skipped",
            (_, 0, _) => "ok",
            (_, _, true) => "FAIL",
            (_, _, false) => "(reported)",
        };
        let line = format!(
            "{:case_w$}  {:acc_w$}  {:15}  {:>8}  {:>8}  {:>10}  {:>9}  {status}  {}",
            r.case,
            r.structure,
            r.kernel.name(),
            r.rays,
            r.failures,
            error_cell(r),
            memory_cell(r),
            r.note,
        );
        writeln!(out, "{}", line.trim_end())?;
    }
    Ok(())
}

/// The rows as CSV bytes.
fn csv_bytes(rows: &[Row], commit: &str) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "case",
        "structure",
        "kernel",
        "rays",
        "failures",
        "worst_error",
        "build_bytes",
        "required_zero",
        "skipped",
        "note",
        "commit",
    ])?;
    for r in rows {
        w.write_record([
            r.case.clone(),
            r.structure.clone(),
            r.kernel.name().into(),
            r.rays.to_string(),
            r.failures.to_string(),
            r.worst_error
                .map(|e| crate::record::significant(e).to_string())
                .unwrap_or_default(),
            r.build_bytes.map(|b| b.to_string()).unwrap_or_default(),
            r.required_zero.to_string(),
            r.skipped.to_string(),
            r.note.clone(),
            commit.into(),
        ])?;
    }
    Ok(w.into_inner().map_err(|e| e.into_error())?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use raylab_geom::TriangleKernel;

    fn row(failures: u64, required_zero: bool, worst_error: Option<f64>) -> Row {
        Row {
            case: "leaks/cube".into(),
            structure: "naive".into(),
            kernel: TriangleKernel::MollerTrumbore,
            rays: 10,
            failures,
            worst_error,
            build_bytes: None,
            required_zero,
            skipped: false,
            note: String::new(),
        }
    }

    #[test]
    fn table_marks_required_and_reported_failures() {
        let mut out = Vec::new();
        let skipped = Row {
            rays: 0,
            skipped: true,
            note: "skipped: absent".into(),
            ..row(0, true, None)
        };
        let memory = Row {
            build_bytes: Some(3 << 19),
            ..row(0, true, None)
        };
        write_table(
            &mut out,
            &[
                row(0, true, None),
                row(2, true, Some(1e-6)),
                row(3, false, None),
                skipped,
                memory,
            ],
        )
        .unwrap();
        let text = String::from_utf8(out).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 6);
        assert!(
            lines[1].ends_with("ok")
                && lines[2].ends_with("FAIL")
                && lines[3].ends_with("(reported)")
                && lines[4].ends_with("skipped  skipped: absent")
        );
        assert!(lines[2].contains("1.000e-6") && lines[2].contains("moller-trumbore"));
        assert!(lines[5].contains("  1.5  ok"), "{}", lines[5]);
    }

    #[test]
    fn csv_has_one_row_per_result_and_empty_missing_errors() {
        let memory = Row {
            build_bytes: Some(4096),
            note: "bound 1, 2".into(),
            ..row(0, true, None)
        };
        let bytes = csv_bytes(
            &[row(0, true, None), row(1, false, Some(0.5)), memory],
            "abc",
        )
        .unwrap();
        let text = String::from_utf8(bytes).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines[0],
            "case,structure,kernel,rays,failures,worst_error,build_bytes,required_zero,skipped,note,commit"
        );
        assert_eq!(
            lines[1],
            "leaks/cube,naive,moller-trumbore,10,0,,,true,false,,abc"
        );
        assert_eq!(
            lines[2],
            "leaks/cube,naive,moller-trumbore,10,1,0.5,,false,false,,abc"
        );
        assert_eq!(
            lines[3],
            "leaks/cube,naive,moller-trumbore,10,0,,4096,true,false,\"bound 1, 2\",abc"
        );
    }
}
