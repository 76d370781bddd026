//! `raylab merge DIR... --out DIR`: joins the shards of a run (`raylab run --shard K/N`)
//! into what one run of the spec writes: the same CSVs with the rows in the same order,
//! and the plots, `spec.toml`, `run.json` and `REPORT.md`, made by the run's own code
//! ([`crate::run::write_results`]), so they are written as atomically as a run's, and
//! the render error images each part wrote beside its CSVs.
//!
//! The parts must be of one spec (the fingerprint of its experiments as run, so
//! `--quick` too), one commit and build profile and one N, and together hold every K
//! from 1 to N once. Anything else is refused, naming the two directories and what
//! differs, or the missing shards, before anything is written. Each part's `run.json`
//! says which slots of each experiment its CSV holds (`crate::shard::ShardRecord`); the
//! rows are put back in slot order.

use crate::output;
use crate::provenance::{Part, Provenance};
use crate::record::read_csv;
use crate::run::{self, Loaded, Slots, slot_count};
use crate::shard::ShardRecord;
use crate::{renders, report};
use anyhow::{Context, Result, anyhow, bail, ensure};
use std::collections::{BTreeMap, BTreeSet};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Arguments of `raylab merge`.
#[derive(Debug, clap::Args)]
pub struct MergeArgs {
    /// The output directories of all N shards of one run (`raylab run --shard K/N`).
    #[arg(required = true, value_name = "DIR")]
    parts: Vec<PathBuf>,
    /// Output directory (default: results/<suite>).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// A shard's output directory and what its `run.json` says.
struct PartDir {
    dir: PathBuf,
    run: Provenance,
    record: ShardRecord,
}

/// Shards named when some are missing, before the rest are counted.
const MISSING_LISTED: usize = 20;

/// Merges the parts; returns the output directory.
pub fn run(args: &MergeArgs) -> Result<PathBuf> {
    let mut parts = args
        .parts
        .iter()
        .map(|d| read_part(d))
        .collect::<Result<Vec<_>>>()?;
    check(&parts)?;
    parts.sort_by_key(|p| p.record.shard.index);
    let first = &parts[0];
    let spec_path = first.dir.join("spec.toml");
    let text = std::fs::read_to_string(&spec_path)
        .with_context(|| format!("cannot read '{}'", spec_path.display()))?;
    let loaded = Loaded::parse(text, &spec_path.display().to_string(), first.run.spec.quick)?;
    ensure!(
        loaded.identity == first.run.spec,
        "'{}' is not the spec its run.json names (fingerprint {} against {})",
        spec_path.display(),
        loaded.identity.fingerprint,
        first.run.spec.fingerprint
    );
    let measured = gather(&parts, &loaded)?;

    let out = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("results").join(&loaded.spec.suite));
    let staging = run::staging(&out)?;
    for exp in &loaded.experiments {
        for part in &parts {
            renders::copy_images(exp, &part.dir, staging.path())?;
        }
    }
    let mut provenance = Provenance::capture(loaded.identity.clone());
    let hosts: BTreeSet<String> = parts.iter().flat_map(|p| p.run.hosts.clone()).collect();
    provenance.hosts = hosts.into_iter().collect();
    // The report's run time is the parts' measuring time, however they overlapped.
    let seconds: u64 = parts
        .iter()
        .map(|p| p.run.ended_unix.saturating_sub(p.run.started_unix))
        .sum();
    provenance.parts = parts
        .into_iter()
        .map(|p| Part {
            dir: p.dir.display().to_string(),
            run: p.run,
        })
        .collect();
    let sections = run::write_results(
        staging,
        &out,
        &loaded,
        measured,
        provenance,
        Duration::from_secs(seconds),
    )?;
    let mut stdout = std::io::stdout().lock();
    if let Some(summary) = report::summary(&sections) {
        writeln!(stdout, "{summary}").context(output::STDOUT)?;
    }
    Ok(out)
}

/// Reads a shard's `run.json`.
fn read_part(dir: &Path) -> Result<PartDir> {
    let path = dir.join("run.json");
    let text = std::fs::read(&path).with_context(|| format!("cannot read '{}'", path.display()))?;
    let run: Provenance = serde_json::from_slice(&text)
        .with_context(|| format!("'{}': not the run.json of a raylab run", path.display()))?;
    let record = run.shard.clone().ok_or_else(|| {
        anyhow!(
            "'{}' is not a shard: its run.json names no --shard",
            dir.display()
        )
    })?;
    Ok(PartDir {
        dir: dir.to_owned(),
        run,
        record,
    })
}

/// Refuses parts of different runs, parts given twice and missing parts.
fn check(parts: &[PartDir]) -> Result<()> {
    let first = &parts[0];
    let count = first.record.shard.count;
    for p in &parts[1..] {
        let (a, b) = (first.dir.display(), p.dir.display());
        let (x, y) = (&first.run, &p.run);
        if x.spec != y.spec {
            let what = if x.spec.suite != y.spec.suite {
                format!("suite '{}' against '{}'", x.spec.suite, y.spec.suite)
            } else if x.spec.quick != y.spec.quick {
                "one ran with --quick, the other without".to_owned()
            } else {
                format!(
                    "spec fingerprint {} against {}",
                    x.spec.fingerprint, y.spec.fingerprint
                )
            };
            bail!("'{a}' and '{b}' are parts of different specs: {what}");
        }
        if x.commit != y.commit {
            bail!(
                "'{a}' and '{b}' were measured at different commits: '{}' against '{}'",
                x.commit,
                y.commit
            );
        }
        if x.profile != y.profile {
            bail!(
                "'{a}' and '{b}' were measured by different builds: {} against {}",
                x.profile,
                y.profile
            );
        }
        if p.record.shard.count != count {
            bail!(
                "'{a}' is shard {} and '{b}' shard {}: parts of different splits",
                first.record.shard,
                p.record.shard
            );
        }
    }
    let mut given: BTreeMap<usize, &Path> = BTreeMap::new();
    for p in parts {
        let k = p.record.shard.index;
        if let Some(other) = given.insert(k, &p.dir) {
            bail!(
                "'{}' and '{}' are both shard {}",
                other.display(),
                p.dir.display(),
                p.record.shard
            );
        }
    }
    // Walk K upwards only until enough missing ones are named: N may be large.
    let mut missing = Vec::new();
    let mut k = 1;
    while k <= count && missing.len() < MISSING_LISTED {
        if !given.contains_key(&k) {
            missing.push(k.to_string());
        }
        k += 1;
    }
    let absent = count - given.len();
    if absent > 0 {
        if absent > missing.len() {
            missing.push(format!("{} more", absent - missing.len()));
        }
        let (noun, verb) = if absent == 1 {
            ("shard", "is")
        } else {
            ("shards", "are")
        };
        bail!("{noun} {} of {count} {verb} missing", missing.join(", "));
    }
    Ok(())
}

/// Every experiment's rows, put back in slot order from the parts' CSVs.
fn gather(parts: &[PartDir], loaded: &Loaded) -> Result<Vec<Slots>> {
    let seed = loaded.spec.seed;
    let experiments = &loaded.experiments;
    let mut measured: Vec<Slots> = experiments
        .iter()
        .map(|e| vec![None; slot_count(e, seed)])
        .collect();
    // Which part filled each slot, to name both if another claims it too.
    let mut holder: Vec<Vec<Option<&Path>>> =
        measured.iter().map(|s| vec![None; s.len()]).collect();
    for part in parts {
        let json = part.dir.join("run.json");
        ensure!(
            part.record.slots.len() == experiments.len(),
            "'{}' lists the rows of {} experiments where the spec has {}",
            json.display(),
            part.record.slots.len(),
            experiments.len()
        );
        for (e, exp) in experiments.iter().enumerate() {
            let csv = part.dir.join(format!("{}.csv", exp.stem()));
            let rows = read_csv(&csv)?;
            let listed: usize = part.record.slots[e].iter().map(|s| s.rows).sum();
            ensure!(
                rows.len() == listed,
                "'{}' has {} rows where '{}' lists {listed}",
                csv.display(),
                rows.len(),
                json.display()
            );
            let mut rows = rows.into_iter();
            for s in &part.record.slots[e] {
                let at = format!("slot {} of experiment {} ({})", s.slot, e + 1, exp.stem());
                let slot = measured[e]
                    .get_mut(s.slot)
                    .ok_or_else(|| anyhow!("'{}' lists {at}, which it has not", json.display()))?;
                if let Some(other) = holder[e][s.slot] {
                    bail!(
                        "'{}' and '{}' both hold {at}: the parts split the spec differently (were their scenes the same?)",
                        other.display(),
                        part.dir.display()
                    );
                }
                *slot = Some(rows.by_ref().take(s.rows).collect());
                holder[e][s.slot] = Some(&part.dir);
            }
        }
    }
    for (e, (exp, slots)) in experiments.iter().zip(&measured).enumerate() {
        if let Some(slot) = slots.iter().position(Option::is_none) {
            bail!(
                "no part holds slot {slot} of experiment {} ({}): the parts split the spec differently (were their scenes the same?)",
                e + 1,
                exp.stem()
            );
        }
    }
    Ok(measured)
}
