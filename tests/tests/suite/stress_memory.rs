//! The stress suite's build-memory rows at the quick size: a 100k-triangle soup
//! and 5k copies of one triangle, every structure's peak build memory within
//! `BUILD_BYTES_PER_PRIM` and its answers on the soup equal to naive's. Each build is
//! measured in a fresh run of this test binary, which answers through
//! `answer_build_probe` instead of testing.

use raylab_accel::AccelConfig;
use raylab_stress::{self as stress, BUILD_BYTES_PER_PRIM, Budget, ProbeCommand};

// The full name in the one test binary, module path included, for `--exact`.
const NAME: &str = "stress_memory::builds_stay_within_the_memory_bound_and_answer_as_naive";

#[test]
fn builds_stay_within_the_memory_bound_and_answer_as_naive() {
    if stress::answer_build_probe() {
        return;
    }
    let probe = ProbeCommand {
        args: ["--exact", NAME, "--nocapture", "--test-threads=1"]
            .map(String::from)
            .to_vec(),
    };
    let rows = stress::build_memory(Budget::Quick, &probe);
    let structures = AccelConfig::all().len();
    let memory: Vec<_> = rows
        .iter()
        .filter(|r| r.case.starts_with("build-memory/"))
        .collect();
    // Two scenes, two kernels, every structure.
    assert_eq!(memory.len(), 2 * 2 * structures);
    for r in &memory {
        let bytes = r.build_bytes.expect("every build is measured");
        assert!(
            !r.failed(),
            "{} {}: {bytes} bytes over {BUILD_BYTES_PER_PRIM} per primitive",
            r.case,
            r.structure
        );
    }
    let answers: Vec<_> = rows
        .iter()
        .filter(|r| r.case == "degenerate-scene/million")
        .collect();
    assert_eq!(answers.len(), 2 * structures);
    for r in answers {
        assert!(
            r.rays > 0 && !r.failed(),
            "{}: {} of {}",
            r.structure,
            r.failures,
            r.rays
        );
    }
}
