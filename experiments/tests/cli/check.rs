//! `raylab check`: every structure against naive, its table and its CSV, and its errors.

use crate::common;

use common::{bad_input, raylab, stderr, stdout};
use raylab_accel::AccelConfig;

#[test]
fn check_all_structures_on_spheres_agrees() {
    let o = raylab(&["check", "--scene", "builtin:spheres", "--accel", "all"]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(0), "{out}{}", stderr(&o));
    let mut lines = out.lines();
    let header: Vec<&str> = lines.next().unwrap().split_whitespace().collect();
    assert_eq!(
        header,
        [
            "scene",
            "accel",
            "kind",
            "rays",
            "mismatches",
            "nodes/ray",
            "prims/ray"
        ]
    );
    let rows: Vec<Vec<&str>> = lines
        .clone()
        .take_while(|l| l.starts_with("builtin:"))
        .map(|l| l.split_whitespace().collect())
        .collect();
    let kinds = [
        "primary",
        "shadow",
        "reflection",
        "refraction",
        "secondary",
        "random",
    ];
    let labels: Vec<String> = AccelConfig::all().iter().map(AccelConfig::label).collect();
    assert_eq!(rows.len(), kinds.len() * labels.len(), "{out}");
    for row in &rows {
        assert!(labels.iter().any(|l| l == row[1]), "{row:?}");
        assert_eq!(row.len(), 7, "{row:?}");
        assert_eq!(row[0], "builtin:spheres");
        assert!(kinds.contains(&row[2]), "{row:?}");
        assert_eq!(row[4], "0", "no mismatches: {row:?}");
    }
    assert_eq!(out.lines().last(), Some("mismatches: 0"), "{out}");
}

#[test]
fn check_writes_csv_and_creates_its_directory() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("results/run1/check.csv");
    let o = raylab(&[
        "check",
        "--scene",
        "builtin:spheres,builtin:soup?n=200&seed=2",
        "--accel",
        "naive",
        "--kinds",
        "primary,random",
        "--rays",
        "100",
        "--seed",
        "7",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some(
            "scene,prims,accel,params,ray_kind,rays,mismatches,nodes_per_ray,prims_per_ray,seed,commit"
        )
    );
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 4, "{text}");
    assert!(
        rows[0].starts_with("builtin:spheres,5,naive,,primary,100,0,"),
        "{text}"
    );
    assert!(
        rows[3].starts_with("builtin:soup?n=200&seed=2,200,naive,,random,100,0,0,200,7,"),
        "{text}"
    );
}

#[test]
fn check_unknown_structure_is_one_line_naming_it() {
    let o = raylab(&[
        "check",
        "--scene",
        "builtin:spheres",
        "--accel",
        "naive,octtree",
    ]);
    let err = bad_input(&o);
    assert!(err.contains("'octtree'"), "{err}");
}

#[test]
fn check_unknown_scene_parameter_and_kind_exit_2() {
    let err = bad_input(&raylab(&[
        "check",
        "--scene",
        "builtin:nope",
        "--accel",
        "all",
    ]));
    assert!(err.contains("'nope'"), "{err}");
    let err = bad_input(&raylab(&[
        "check",
        "--scene",
        "builtin:soup?n=10&m=3",
        "--accel",
        "all",
    ]));
    assert!(err.contains("'m'"), "{err}");
    let err = bad_input(&raylab(&[
        "check",
        "--scene",
        "builtin:spheres",
        "--accel",
        "naive:leaf=4",
    ]));
    assert!(err.contains("'leaf'"), "{err}");
    let err = bad_input(&raylab(&[
        "check",
        "--scene",
        "builtin:spheres",
        "--accel",
        "all",
        "--kinds",
        "primary,diffuse",
    ]));
    assert!(err.contains("'diffuse'"), "{err}");
}

/// `--quiet`, before or after the subcommand: the same table on standard output, and
/// nothing on standard error, where the scene's summary and notes went before.
#[test]
fn quiet_leaves_stderr_to_errors() {
    // builtin:spheres has a plane, which check notes it does not trace.
    let args = [
        "check",
        "--scene",
        "builtin:spheres",
        "--accel",
        "bvh",
        "--rays",
        "50",
    ];
    let loud = raylab(&args);
    assert_eq!(loud.status.code(), Some(0), "{}", stderr(&loud));
    assert!(stderr(&loud).contains("raylab: note: builtin:spheres: its 1 plane(s)"));
    for quiet in [
        [&["--quiet"][..], &args[..]].concat(),
        [&args[..], &["-q"][..]].concat(),
    ] {
        let o = raylab(&quiet);
        assert_eq!(o.status.code(), Some(0), "{quiet:?}: {}", stderr(&o));
        assert_eq!(stderr(&o), "", "{quiet:?}");
        assert_eq!(stdout(&o), stdout(&loud), "{quiet:?}");
    }
    // Errors are still reported.
    let err = bad_input(&raylab(&[
        "--quiet",
        "check",
        "--scene",
        "builtin:nope",
        "--accel",
        "bvh",
    ]));
    assert!(err.contains("nope"), "{err}");
}
