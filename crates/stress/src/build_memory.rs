//! Case 5 at scale: a million-primitive scene and copies of one triangle, every
//! structure's peak build memory against a bound, each build measured in a process of
//! its own (see `memory.rs`).

use crate::{
    AccelConfig, Budget, KERNELS, Row, SEED, agreement, degenerate::copied_triangle, memory,
    naive_answers, prim_set, rays_into, triangles_of,
};
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use raylab_accel::AnyAccel;
use raylab_geom::Triangle;
use std::panic::{AssertUnwindSafe, catch_unwind};

/// The most a build may use, in bytes per primitive, above the primitives themselves:
/// the required-zero bound of the `build-memory` rows. The worst measured at a million
/// primitives is well below it (README, "Stress"); what it catches is memory growing
/// faster than the primitive count, as the grid's did over copies of a scene-wide
/// triangle (5 GB for 100k) before its reference budget.
pub const BUILD_BYTES_PER_PRIM: u64 = 1024;

/// How [`build_memory`] starts a fresh process for each build it measures: this
/// executable with `args`, which must call [`answer_build_probe`] before anything else
/// (the `raylab` binary does so first thing; a test passes its own name).
#[derive(Clone, Debug, Default)]
pub struct ProbeCommand {
    /// Arguments for the executable.
    pub args: Vec<String>,
}

/// The scenes of [`build_memory`] by name.
fn memory_scene(name: &str, budget: Budget) -> Vec<Triangle> {
    match name {
        "million" => triangles_of(&format!(
            "builtin:soup?n={}&seed=7",
            budget.pick(100_000, 1_000_000)
        )),
        "copies" => vec![copied_triangle(); budget.pick(5000, 100_000)],
        _ => panic!("no build-memory scene '{name}'"),
    }
}

/// In a process that [`build_memory`] started to measure one build: makes the scene,
/// builds the structure, prints [`memory::ANSWER`] and the peak (or `none`), and returns
/// true. In any other process, returns false at once.
pub fn answer_build_probe() -> bool {
    let Ok(build) = std::env::var(memory::PROBE_ENV) else {
        return false;
    };
    let parts: Vec<&str> = build.split('|').collect();
    let [scene, budget, structure, kernel] = parts[..] else {
        panic!("{}: bad value '{build}'", memory::PROBE_ENV);
    };
    let budget = if budget == "full" {
        Budget::Full
    } else {
        Budget::Quick
    };
    let kernel = *KERNELS
        .iter()
        .find(|&&k| k.name() == kernel)
        .unwrap_or_else(|| panic!("unknown kernel '{kernel}'"));
    let config = AccelConfig::parse(structure).unwrap_or_else(|e| panic!("{structure}: {e}"));
    let prims = prim_set(&memory_scene(scene, budget), &[], kernel);
    let (built, peak) = memory::peak_growth(|| AnyAccel::build(&config, &prims));
    drop(built);
    match peak {
        Some(bytes) => println!("{}{bytes}", memory::ANSWER),
        None => println!("{}none", memory::ANSWER),
    }
    true
}

/// Case 5 at scale: a million-primitive soup (100k in the quick run) and 100k copies of
/// one triangle (5k quick). Every structure's peak build memory (the rise of the
/// resident set's high-water mark during its build, in a process that does nothing
/// else, see `memory.rs`) is checked against [`BUILD_BYTES_PER_PRIM`], and on the soup
/// its answers are compared with naive's on a ray sample (naive: every ray tests every
/// primitive).
pub fn build_memory(budget: Budget, probe: &ProbeCommand) -> Vec<Row> {
    let exe = std::env::current_exe();
    let budget_name = match budget {
        Budget::Quick => "quick",
        Budget::Full => "full",
    };
    let mut out = Vec::new();
    for (name, sample) in [("million", budget.pick(100, 200)), ("copies", 0)] {
        let tris = memory_scene(name, budget);
        for kernel in KERNELS {
            let prims = prim_set(&tris, &[], kernel);
            let rays = rays_into(&prims, sample, &mut Pcg64Mcg::seed_from_u64(SEED));
            let expected = naive_answers(&prims, &rays);
            let bound = BUILD_BYTES_PER_PRIM * prims.len() as u64;
            for config in AccelConfig::all() {
                let row = |case: String| Row {
                    case,
                    structure: config.label(),
                    kernel,
                    rays: 0,
                    failures: 1,
                    worst_error: None,
                    build_bytes: None,
                    required_zero: true,
                    skipped: false,
                    note: String::new(),
                };
                let build = format!("{name}|{budget_name}|{}|{}", config.label(), kernel.name());
                let peak = match &exe {
                    Ok(exe) => memory::peak_in_child(exe, &probe.args, &build),
                    Err(e) => Err(format!("no executable to measure in: {e}")),
                };
                // The structure's own count stands in only where the mark cannot be
                // read; the note says which it is.
                let own = || {
                    catch_unwind(AssertUnwindSafe(|| AnyAccel::build(&config, &prims)))
                        .map_err(|_| "the build panicked".to_owned())
                        .and_then(|built| built.map_err(|e| e.to_string()))
                        .map(|built| built.info.bytes)
                };
                let measured = match peak {
                    Ok(Some(bytes)) => Ok((bytes, "peak resident-set growth")),
                    Ok(None) => own().map(|b| (b, "VmHWM unavailable: the structure's own bytes")),
                    Err(e) => Err(e),
                };
                let mut memory_row = row(format!("build-memory/{name}"));
                match measured {
                    Ok((bytes, what)) => {
                        memory_row.failures = (bytes > bound) as u64;
                        memory_row.build_bytes = Some(bytes);
                        memory_row.note =
                            format!("{what}; bound {BUILD_BYTES_PER_PRIM} B/prim = {bound} B");
                    }
                    Err(e) => memory_row.note = e,
                }
                out.push(memory_row);
                if sample > 0 {
                    let agree = catch_unwind(AssertUnwindSafe(|| {
                        AnyAccel::build(&config, &prims)
                            .map(|built| agreement(&built.accel, &rays, &expected))
                    }));
                    let mut answer_row = row(format!("degenerate-scene/{name}"));
                    if let Ok(Ok(t)) = agree {
                        answer_row.rays = t.rays;
                        answer_row.failures = t.failures;
                    }
                    answer_row.note = format!("against naive on {sample} rays");
                    out.push(answer_row);
                }
            }
        }
    }
    out
}
