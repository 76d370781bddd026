//! `raylab stress`: the quick suite end to end.

use crate::common;

use common::{bad_input, raylab, stderr, stdout};
use raylab_accel::AccelConfig;

#[test]
fn stress_to_an_unwritable_csv_fails_before_the_work() {
    let err = bad_input(&raylab(&[
        "stress",
        "--quick",
        "--csv",
        "/proc/raylab-stress.csv",
    ]));
    assert!(err.contains("/proc/raylab-stress.csv"), "{err}");
}

#[test]
fn stress_quick_prints_every_row_writes_the_csv_and_passes() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("out/stress.csv");
    let o = raylab(&["stress", "--quick", "--csv", csv.to_str().unwrap()]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(0), "{out}\n{}", stderr(&o));
    assert!(out.ends_with("required-zero failures: 0\n"), "{out}");
    // Structure labels and case names hold commas: read it as CSV.
    let rows: Vec<csv::StringRecord> = csv::Reader::from_path(&csv)
        .unwrap()
        .records()
        .map(Result::unwrap)
        .collect();
    let structures = AccelConfig::all().len();
    assert_eq!(
        rows.len() % (2 * structures),
        0,
        "case × structure × kernel"
    );
    for case in [
        "leaks/torus",
        "shared-edges/tie-rule",
        "far/",
        "degenerate-rays/",
        "degenerate-scene/copies",
        "self-hit/robust/",
    ] {
        assert!(
            rows.iter().any(|r| r[0].starts_with(case)),
            "{case} missing"
        );
        assert!(out.contains(case), "{case} not printed");
    }
    for r in &rows {
        // Skipped rows (the bunny not fetched) and build-memory rows trace no rays.
        assert!(
            r[3].parse::<u64>().unwrap() > 0 || &r[8] == "true" || !r[6].is_empty(),
            "{r:?} traced no rays"
        );
        assert!(
            &r[7] == "false" || &r[4] == "0",
            "{r:?}: a required-zero count is not zero"
        );
    }
    assert!(
        rows.iter()
            .any(|r| r[0] == *"build-memory/million" && r[6].parse::<u64>().is_ok()),
        "build memory measured"
    );
}
