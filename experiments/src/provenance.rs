//! Where a measurement came from: machine, toolchain, commit, command line, time.

use serde::Serialize;
use std::sync::OnceLock;
use std::time::{SystemTime, UNIX_EPOCH};
use sysinfo::{CpuRefreshKind, MemoryRefreshKind, RefreshKind, System};

/// The contents of `run.json`, written beside every run's CSV files.
#[derive(Clone, Debug, Serialize)]
pub struct Provenance {
    /// CPU model (brand string).
    pub cpu: String,
    /// Logical cores available to the process.
    pub cores: usize,
    /// Total memory in bytes.
    pub memory_bytes: Option<u64>,
    /// `rustc -V` of the compiler that built this binary.
    pub rustc: &'static str,
    /// Build profile of this binary (measurements from a debug build are not comparable).
    pub profile: &'static str,
    /// Git commit, with `-dirty` when the work tree had changes.
    pub commit: String,
    /// Enabled cargo features of raylab.
    pub features: Vec<&'static str>,
    /// The widest instruction set this CPU offers the structures that choose one at run
    /// time (the CSV's `isa` column says which each row used).
    pub isa: &'static str,
    pub command: Vec<String>,
    /// Start, seconds since the Unix epoch.
    pub started_unix: u64,
    /// End, seconds since the Unix epoch (0 until the run ends).
    pub ended_unix: u64,
}

impl Provenance {
    /// Reads the machine and repository as they are now.
    pub fn capture() -> Self {
        Self {
            cpu: cpu_model(),
            // The cores this process may use (affinity and cgroup quotas included), which
            // is what its parallel passes get; sysinfo counts the machine's.
            cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
            memory_bytes: memory_bytes(),
            rustc: env!("RAYLAB_RUSTC_VERSION"),
            profile: if cfg!(debug_assertions) {
                "debug"
            } else {
                "release"
            },
            commit: git_commit(),
            features: Vec::new(),
            isa: raylab_accel::Isa::widest().name(),
            command: std::env::args().collect(),
            started_unix: now_unix(),
            ended_unix: 0,
        }
    }

    /// Marks the run as finished now.
    pub fn finish(&mut self) {
        self.ended_unix = now_unix();
    }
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
        let mut p = Provenance::capture();
        assert!(!p.cpu.is_empty() && p.cores >= 1);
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
