//! The one tidy CSV schema every measurement lands in (ARCHITECTURE.md, "Results").
//!
//! One row per (experiment, scene, structure, params, ray kind, threads, variant). Cells
//! that do not apply are empty, never zero, so a plot can tell "not measured" from 0.

use crate::timing::{self, Interval, Pass};
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One measured configuration.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// Experiment kind (`scaling`, `scenes`, `params`, `sah-vs-measured`,
    /// `kernel-precision`, `offset-epsilon`, `render-termination`, `ablation`, `threads`,
    /// `animation`, `bounds`), or `bench` (or `raylab bench --experiment`'s name).
    pub experiment: String,
    /// Scene name as resolved.
    pub scene: String,
    /// Primitives in the scene.
    pub prims: u64,
    /// Structure name.
    pub accel: String,
    /// Structure parameters, canonical `k=v,k=v`.
    pub params: String,
    /// Ray kind, or `render` for whole renders.
    pub ray_kind: String,
    /// Rays in the set.
    pub rays: u64,
    /// Rays actually timed when only a sample was (naive on large sets); empty when all were.
    pub sample: Option<u64>,
    /// Worker threads.
    pub threads: u32,
    /// What else varies within the experiment: a parameter value, a kernel, an offset
    /// method, a disabled skip rule.
    pub variant: String,
    /// Median build time over the repeats, in milliseconds.
    pub build_ms: Option<f64>,
    /// Builds timed (at least 3, interleaved with the other structures' builds).
    #[serde(default)]
    pub build_repeats: Option<u64>,
    /// Lower end of the interval of `build_ms` (the range below 6 builds).
    #[serde(default)]
    pub build_ms_ci_lo: Option<f64>,
    /// Upper end of that interval.
    #[serde(default)]
    pub build_ms_ci_hi: Option<f64>,
    /// The build interval is wider than ±5% of its median.
    #[serde(default)]
    pub build_unstable: Option<bool>,
    /// Median trace time of the (sampled) ray set, in milliseconds.
    pub trace_ms_median: Option<f64>,
    /// Fastest repeat.
    pub trace_ms_min: Option<f64>,
    /// Slowest repeat.
    pub trace_ms_max: Option<f64>,
    /// Timed repeats of the trace (interleaved with the other structures of the cell).
    #[serde(default)]
    pub repeats: Option<u64>,
    /// Lower end of the 95% interval of `trace_ms_median` (order statistics; the range
    /// below 6 repeats).
    #[serde(default)]
    pub trace_ms_ci_lo: Option<f64>,
    /// Upper end of that interval.
    #[serde(default)]
    pub trace_ms_ci_hi: Option<f64>,
    /// Median CPU time of the tracing threads (their sum for parallel passes).
    #[serde(default)]
    pub cpu_ms_median: Option<f64>,
    /// The trace interval is wider than ±5% of its median.
    #[serde(default)]
    pub unstable: Option<bool>,
    /// The structure the paired ratio is taken against (`bvh` unless the spec says); for
    /// a `render-termination` row, the reference render's variant.
    #[serde(default)]
    pub rel_to: String,
    /// Median over the interleaved rounds of this row's time per ray divided by
    /// `rel_to`'s in the same round: what survives a drifting machine. A
    /// `render-termination` row divides its whole render's time by the reference
    /// render's, since the renders trace different numbers of rays.
    #[serde(default)]
    pub rel_median: Option<f64>,
    /// Lower end of the 95% interval of `rel_median`.
    #[serde(default)]
    pub rel_ci_lo: Option<f64>,
    /// Upper end of that interval.
    #[serde(default)]
    pub rel_ci_hi: Option<f64>,
    /// The row's place in its cell (scene × ray kind × threads) by median time per ray:
    /// 1 for the fastest structure.
    #[serde(default)]
    pub rank: Option<u64>,
    /// Median over the interleaved rounds of this row's time per ray divided by that of
    /// the structure ranked next after it in the same cell (below 1: ahead of it).
    #[serde(default)]
    pub rel_next_median: Option<f64>,
    /// Lower end of the 95% interval of `rel_next_median`.
    #[serde(default)]
    pub rel_next_ci_lo: Option<f64>,
    /// Upper end of that interval.
    #[serde(default)]
    pub rel_next_ci_hi: Option<f64>,
    /// Millions of rays per second at the median.
    pub mrays_per_s: Option<f64>,
    /// Node fetches per ray, from a separate counted pass: a k-d or octree node, one
    /// wide node (however many children it tests), a grid cell.
    pub nodes_per_ray: Option<f64>,
    /// Box tests per ray, from the counted pass: each child box a node tests (up to 4
    /// in a 4-wide node, 2 in a binary one, up to 8 in obvhs's CWBVH), the root box, and
    /// one per k-d plane test, octree child step or grid cell step.
    #[serde(default)]
    pub boxes_per_ray: Option<f64>,
    /// Primitive tests per ray, from the counted pass.
    pub prims_per_ray: Option<f64>,
    /// Median time of one ray/primitive test in nanoseconds: a pass's time over the
    /// tests it made, where every ray tests every primitive (`kernel-precision`, timed
    /// with the naive structure, so that the kernel is nearly all the work).
    #[serde(default)]
    pub test_ns: Option<f64>,
    /// Lower end of the 95% interval of `test_ns`.
    #[serde(default)]
    pub test_ns_ci_lo: Option<f64>,
    /// Upper end of that interval.
    #[serde(default)]
    pub test_ns_ci_hi: Option<f64>,
    /// Memory owned by the structure.
    pub mem_bytes: Option<u64>,
    /// `mem_bytes` per primitive of the scene, so that scenes of any size compare.
    #[serde(default)]
    pub bytes_per_prim: Option<f64>,
    /// Bytes of a tree's nodes per node (`bounds`: 32 for the binary form's boxes, 64
    /// for its oriented boxes and 14-DOPs). Absent from files written before it existed,
    /// which still read.
    #[serde(default)]
    pub bytes_per_node: Option<f64>,
    /// Predicted cost under the shared SAH scoring function.
    pub sah_cost: Option<f64>,
    /// Measured cost per ray under the same constants.
    pub measured_cost: Option<f64>,
    /// Measured cost per ray of the same rays asked for every hit (`for_each_hit`), as
    /// the SAH's model assumes: rays that do not stop at the first hit
    /// (`sah-vs-measured` only).
    #[serde(default)]
    pub measured_cost_all: Option<f64>,
    /// Name of the error measure in `error` (`rmse`, `psnr_db`, `leak_rate`, ...).
    pub error_metric: String,
    /// The value of `error_metric`.
    pub error: Option<f64>,
    /// Rays whose answers differ from naive's, among `verified`.
    pub mismatches: Option<u64>,
    /// Rays whose answers were compared with naive's (a prefix of the set on scenes
    /// where naive cannot afford them all); empty when none were. Absent from files
    /// written before it existed, which still read.
    #[serde(default)]
    pub verified: Option<u64>,
    /// Seed of the scene and ray set.
    pub seed: u64,
    /// Git commit (with `-dirty` when the tree had changes).
    pub commit: String,
    /// CPU model of the machine that measured.
    pub machine: String,
    /// Host name of the machine that measured: the parts of a sharded run may come from
    /// several. Absent from files written before it existed, which still read.
    #[serde(default)]
    pub host: String,
    /// Instruction set the structure's queries ran with, for one that chooses it at run
    /// time (`bvh`: `avx512`, `avx2`, `sse2`); empty for code compiled for the target's
    /// baseline only.
    #[serde(default)]
    pub isa: String,
    /// Whether the structure's build runs in parallel on the row's threads (empty where
    /// no structure was built).
    #[serde(default)]
    pub parallel_build: Option<bool>,
    /// Why this scene was not measured (a real mesh not fetched, and how to fetch it);
    /// empty for every measured row.
    #[serde(default)]
    pub skipped: String,
}

/// `bytes` per primitive of a scene of `prims` (none for an empty scene).
pub fn per_prim(bytes: u64, prims: u64) -> Option<f64> {
    (prims > 0).then(|| bytes as f64 / prims as f64)
}

impl Record {
    /// Fills the trace timing columns from a cell's interleaved passes: the median and
    /// range of the wall times, their 95% interval, the CPU median and `unstable`.
    pub fn set_trace(&mut self, blocks: &[Vec<Pass>]) {
        let wall = timing::wall(blocks);
        let passes = || blocks.iter().flatten();
        self.trace_ms_median = wall.map(|w| w.median);
        self.trace_ms_min = passes().map(Pass::wall_ms).reduce(f64::min);
        self.trace_ms_max = passes().map(Pass::wall_ms).reduce(f64::max);
        self.repeats = Some(passes().count() as u64);
        self.trace_ms_ci_lo = wall.map(|w| w.lo);
        self.trace_ms_ci_hi = wall.map(|w| w.hi);
        self.cpu_ms_median = timing::cpu_median(blocks);
        self.unstable = wall.map(|w| w.unstable());
    }

    /// Fills the build columns from the build times in milliseconds, by block (process):
    /// the interval is taken over the blocks, as the traces' is.
    pub fn set_build(&mut self, blocks: &[Vec<f64>]) {
        let build = Interval::of_blocks(blocks);
        self.build_ms = build.map(|b| b.median);
        self.build_repeats = build.map(|b| b.n as u64);
        self.build_ms_ci_lo = build.map(|b| b.lo);
        self.build_ms_ci_hi = build.map(|b| b.hi);
        self.build_unstable = build.map(|b| b.unstable());
    }

    /// Fills the paired-ratio columns; nothing when there is no ratio.
    pub fn set_rel(&mut self, rel_to: &str, ratio: Option<Interval>) {
        if let Some(r) = ratio {
            self.rel_to = rel_to.to_owned();
            self.rel_median = Some(r.median);
            self.rel_ci_lo = Some(r.lo);
            self.rel_ci_hi = Some(r.hi);
        }
    }
}

/// The `isa` column of a structure that ran with `isa`: the set's name, or empty for one
/// that chooses no set at run time.
pub fn isa_column(isa: Option<raylab_accel::Isa>) -> String {
    isa.map_or_else(String::new, |i| i.name().to_owned())
}

/// Reads every record of a CSV written in this schema, naming the file and line on error.
pub fn read_csv(path: &Path) -> Result<Vec<Record>> {
    let mut reader = csv::Reader::from_path(path)
        .with_context(|| format!("cannot read '{}'", path.display()))?;
    let mut out = Vec::new();
    for (i, row) in reader.deserialize().enumerate() {
        let record: Record =
            row.with_context(|| format!("{}:{}: not a raylab results row", path.display(), i + 2))?;
        out.push(record);
    }
    Ok(out)
}

/// Serialises records as CSV with a header.
pub fn to_csv(records: &[Record]) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    if records.is_empty() {
        // serde writes the header with the first row; an empty result still gets one.
        w.serialize(Record::default())?;
        let bytes = w.into_inner().map_err(|e| e.into_error())?;
        let header_end = bytes
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |i| i + 1);
        return Ok(bytes[..header_end].to_vec());
    }
    for r in records {
        w.serialize(r.tidied())?;
    }
    Ok(w.into_inner().map_err(|e| e.into_error())?)
}

/// `x` at [`DIGITS`] significant digits: the nearest f64 to that decimal, which Rust's
/// shortest round-trip formatting then prints as exactly those digits, so a CSV reads
/// `0.021683`, not the `0.021682999999999997` of a sum of durations.
pub fn significant(x: f64) -> f64 {
    if !x.is_finite() || x == 0.0 {
        return x;
    }
    format!("{:.*e}", DIGITS - 1, x).parse().unwrap_or(x)
}

/// Significant digits of every float in a results CSV: more than any timing's precision
/// (their intervals are ±1% at best) and than a per-ray count needs.
const DIGITS: usize = 6;

impl Record {
    /// A copy with every float at [`DIGITS`] significant digits.
    fn tidied(&self) -> Record {
        let mut r = self.clone();
        for x in [
            &mut r.build_ms,
            &mut r.build_ms_ci_lo,
            &mut r.build_ms_ci_hi,
            &mut r.trace_ms_median,
            &mut r.trace_ms_min,
            &mut r.trace_ms_max,
            &mut r.trace_ms_ci_lo,
            &mut r.trace_ms_ci_hi,
            &mut r.cpu_ms_median,
            &mut r.rel_median,
            &mut r.rel_ci_lo,
            &mut r.rel_ci_hi,
            &mut r.rel_next_median,
            &mut r.rel_next_ci_lo,
            &mut r.rel_next_ci_hi,
            &mut r.mrays_per_s,
            &mut r.nodes_per_ray,
            &mut r.boxes_per_ray,
            &mut r.prims_per_ray,
            &mut r.bytes_per_node,
            &mut r.test_ns,
            &mut r.test_ns_ci_lo,
            &mut r.test_ns_ci_hi,
            &mut r.sah_cost,
            &mut r.measured_cost,
            &mut r.measured_cost_all,
            &mut r.error,
        ] {
            *x = x.map(significant);
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_with_empty_cells() {
        let r = Record {
            experiment: "scaling".into(),
            scene: "builtin:soup?n=1000".into(),
            prims: 1000,
            accel: "naive".into(),
            rays: 10,
            threads: 1,
            trace_ms_median: Some(1.5),
            seed: 1,
            ..Record::default()
        };
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.csv");
        std::fs::write(&path, to_csv(std::slice::from_ref(&r)).unwrap()).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(
            text.starts_with("experiment,scene,prims,accel,params,ray_kind,rays,"),
            "{text}"
        );
        assert!(
            text.contains(",1.5,,"),
            "missing values are empty cells: {text}"
        );
        assert_eq!(read_csv(&path).unwrap(), vec![r]);
    }

    #[test]
    fn files_from_before_the_host_column_still_read() {
        let r = Record {
            experiment: "scenes".into(),
            host: "node7".into(),
            ..Record::default()
        };
        let text = String::from_utf8(to_csv(std::slice::from_ref(&r)).unwrap()).unwrap();
        let column = text
            .lines()
            .next()
            .unwrap()
            .split(',')
            .position(|c| c == "host")
            .unwrap();
        let old: String = text
            .lines()
            .map(|l| {
                let mut cells: Vec<&str> = l.split(',').collect();
                cells.remove(column);
                cells.join(",") + "\n"
            })
            .collect();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("old.csv");
        std::fs::write(&path, old).unwrap();
        let read = read_csv(&path).unwrap();
        assert_eq!(read[0].host, "");
        assert_eq!(read[0].experiment, "scenes");
    }

    #[test]
    fn empty_result_has_a_header_and_bad_rows_name_the_line() {
        let header = String::from_utf8(to_csv(&[]).unwrap()).unwrap();
        assert_eq!(header.lines().count(), 1);
        assert!(header.starts_with("experiment,"));
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.csv");
        std::fs::write(&path, format!("{header}scaling,s,notanumber\n")).unwrap();
        let e = format!("{:#}", read_csv(&path).unwrap_err());
        assert!(e.contains("bad.csv:2"), "{e}");
    }

    #[test]
    fn floats_are_written_at_six_significant_digits_without_binary_noise() {
        let r = Record {
            trace_ms_median: Some(0.021682999999999997),
            rel_median: Some(1.0 / 3.0),
            error: Some(2.9999999999999997e-5),
            mrays_per_s: Some(1234567.8),
            nodes_per_ray: Some(0.0),
            ..Record::default()
        };
        let text = String::from_utf8(to_csv(&[r]).unwrap()).unwrap();
        for cell in [
            ",0.021683,",
            ",0.333333,",
            ",0.00003,",
            ",1234570.0,",
            ",0.0,",
        ] {
            assert!(text.contains(cell), "{cell} in {text}");
        }
        assert!(!text.contains("9999"), "{text}");
    }
}
