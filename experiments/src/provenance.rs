//! Where a measurement came from: machine, toolchain, commit, spec, command line, time.

use crate::shard::ShardRecord;
use serde::{Deserialize, Serialize};
use std::sync::OnceLock;
use std::time::{SystemTime, UNIX_EPOCH};
use sysinfo::{CpuRefreshKind, MemoryRefreshKind, RefreshKind, System};

/// The contents of `run.json`, written beside every run's CSV files; `raylab merge` reads
/// its parts' back.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Provenance {
    /// CPU model (brand string).
    pub cpu: String,
    /// Logical cores available to the process.
    pub cores: usize,
    /// Total memory in bytes.
    pub memory_bytes: Option<u64>,
    /// The machine's host name (`unknown` where the system does not say).
    pub host: String,
    /// `rustc -V` of the compiler that built this binary.
    pub rustc: String,
    /// Build profile of this binary (measurements from a debug build are not comparable).
    pub profile: String,
    /// Git commit, with `-dirty` when the work tree had changes.
    pub commit: String,
    /// Enabled cargo features of raylab.
    pub features: Vec<String>,
    /// The widest instruction set this CPU offers the structures that choose one at run
    /// time (the CSV's `isa` column says which each row used).
    pub isa: String,
    pub command: Vec<String>,
    /// Start, seconds since the Unix epoch.
    pub started_unix: u64,
    /// End, seconds since the Unix epoch (0 until the run ends).
    pub ended_unix: u64,
    /// The spec that ran (for a merge: the parts').
    pub spec: SpecIdentity,
    /// The hosts that measured the rows of the CSVs: this one for a run, every part's
    /// for a merge. Ratios are taken within a cell, so each is of one host's passes.
    pub hosts: Vec<String>,
    /// For `raylab run --shard`: which part this is and which rows it holds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<ShardRecord>,
    /// For `raylab merge`: each part's own `run.json`, in shard order. The fields above
    /// then describe the merge (its host, command and times).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub parts: Vec<Part>,
}

/// Which spec a run ran, so that `raylab merge` can tell the parts of one run from parts
/// of another.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SpecIdentity {
    pub suite: String,
    /// [`crate::shard::fingerprint`] of the spec as run (its experiments after `--quick`)
    /// in canonical JSON: a comment or a layout change keeps it, any change to what
    /// runs changes it.
    pub fingerprint: String,
    /// Whether the run was `--quick` (already in the fingerprint; kept to say so).
    pub quick: bool,
}

/// One part of a merged run: where it was read from and its `run.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Part {
    pub dir: String,
    pub run: Provenance,
}

impl Provenance {
    /// Reads the machine and repository as they are now, for a run of `spec`.
    pub fn capture(spec: SpecIdentity) -> Self {
        let host = host_name();
        Self {
            cpu: cpu_model(),
            // The cores this process may use (affinity and cgroup quotas included), which
            // is what its parallel passes get; sysinfo counts the machine's.
            cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
            memory_bytes: memory_bytes(),
            host: host.clone(),
            rustc: env!("RAYLAB_RUSTC_VERSION").to_owned(),
            profile: build_profile().to_owned(),
            commit: git_commit(),
            features: Vec::new(),
            isa: raylab_accel::Isa::widest().name().to_owned(),
            command: std::env::args().collect(),
            started_unix: now_unix(),
            ended_unix: 0,
            spec,
            hosts: vec![host],
            shard: None,
            parts: Vec::new(),
        }
    }

    /// Marks the run as finished now.
    pub fn finish(&mut self) {
        self.ended_unix = now_unix();
    }

    /// The runs that measured: the parts of a merge, or this run itself.
    pub fn measurers(&self) -> Vec<&Provenance> {
        if self.parts.is_empty() {
            vec![self]
        } else {
            self.parts.iter().map(|p| &p.run).collect()
        }
    }
}

/// `debug` or `release`: the profile of this binary.
pub fn build_profile() -> &'static str {
    if cfg!(debug_assertions) {
        "debug"
    } else {
        "release"
    }
}

/// The machine's host name, or `unknown`; read once, since every row carries it.
pub fn host_name() -> String {
    static HOST: OnceLock<String> = OnceLock::new();
    HOST.get_or_init(|| {
        System::host_name()
            .map(|h| h.trim().to_owned())
            .filter(|h| !h.is_empty())
            .unwrap_or_else(|| "unknown".to_owned())
    })
    .clone()
}

fn now_unix() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

/// The machine as sysinfo sees it, read once: the CPU model is asked for in every row.
fn system() -> &'static System {
    static SYSTEM: OnceLock<System> = OnceLock::new();
    SYSTEM.get_or_init(|| {
        System::new_with_specifics(
            RefreshKind::nothing()
                .with_cpu(CpuRefreshKind::nothing())
                .with_memory(MemoryRefreshKind::nothing().with_ram()),
        )
    })
}

/// The CPU model name, or `unknown`.
pub fn cpu_model() -> String {
    system()
        .cpus()
        .first()
        .map(|c| c.brand().trim())
        .filter(|b| !b.is_empty())
        .unwrap_or("unknown")
        .to_owned()
}

/// Total memory in bytes, or `None` where the system does not say.
fn memory_bytes() -> Option<u64> {
    Some(system().total_memory()).filter(|&b| b > 0)
}

/// The commit this binary was built from, with `-dirty` when the working tree had
/// changes, as the build script recorded it; empty for a build outside a git checkout.
/// It is the binary's own, whatever directory the command runs in.
pub fn git_commit() -> String {
    let sha = option_env!("VERGEN_GIT_SHA").unwrap_or_default();
    let dirty = option_env!("VERGEN_GIT_DIRTY") == Some("true");
    if sha.is_empty() {
        String::new()
    } else {
        format!("{sha}{}", if dirty { "-dirty" } else { "" })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn captures_something_for_every_field() {
        let spec = SpecIdentity {
            suite: "s".into(),
            fingerprint: "0".into(),
            quick: false,
        };
        let mut p = Provenance::capture(spec);
        assert!(!p.cpu.is_empty() && p.cores >= 1 && !p.host.is_empty());
        assert_eq!(p.hosts, vec![p.host.clone()]);
        assert!(p.memory_bytes.is_some_and(|b| b > 1 << 20), "{p:?}");
        assert!(p.rustc.starts_with("rustc "), "{}", p.rustc);
        assert!(p.started_unix > 0);
        p.finish();
        assert!(p.ended_unix >= p.started_unix);
    }

    /// The same model name as before sysinfo, so rows of old and new runs still group.
    #[cfg(target_os = "linux")]
    #[test]
    fn cpu_model_is_cpuinfo_s_model_name() {
        let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap();
        let model = cpuinfo
            .lines()
            .find_map(|l| l.strip_prefix("model name")?.split_once(':'))
            .map(|(_, v)| v.trim());
        if let Some(model) = model {
            assert_eq!(cpu_model(), model);
        }
    }
}
