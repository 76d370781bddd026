//! `raylab run` of a suite spec, and `raylab plot` redrawing its charts.

use crate::common;

use common::{bad_input, raylab, stderr, write};
use raylab_accel::AccelConfig;

/// A tiny suite touching every experiment kind, small enough for the test profile: its
/// timed passes trace 1000 rays, not the default 20,000, which took most of this test's
/// time.
const TINY_SPEC: &str = r#"
suite = "tiny"
[[experiment]]
kind = "scaling"
scenes = ["builtin:soup?n={n}&seed={seed}"]
sizes = [100, 400]
ray_kinds = ["random"]
rays = 200
repeats = 2
pass_rays = 1000
[[experiment]]
kind = "scenes"
scenes = ["builtin:spheres"]
rays = 200
repeats = 2
pass_rays = 1000
[[experiment]]
kind = "sah-vs-measured"
scenes = ["builtin:soup?n=200"]
ray_kinds = ["random"]
rays = 100
repeats = 1
pass_rays = 1000
[[experiment]]
kind = "kernel-precision"
scenes = ["builtin:icosphere?level=1"]
rays = 200
repeats = 1
[[experiment]]
kind = "offset-epsilon"
scenes = ["builtin:contacts?level=0"]
structures = ["bvh"]
rays = 200
repeats = 1
[[experiment]]
kind = "render-termination"
scenes = ["builtin:spheres"]
structures = ["naive"]
image_size = [24, 18]
repeats = 1
[[experiment]]
kind = "ablation"
scenes = ["builtin:spheres"]
structures = ["naive"]
image_size = [24, 18]
repeats = 1
"#;

#[test]
fn run_writes_csv_json_plots_and_report_and_plot_redraws_them() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "tiny.toml", TINY_SPEC);
    let out = dir.path().join("res");
    let o = raylab(&[
        "run",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let printed = common::stdout(&o);
    assert!(
        printed.contains("## Summary: million rays per second")
            && printed.contains("relative to `bvh:builder=binned"),
        "run prints the summary: {printed}"
    );
    for f in [
        "scaling.csv",
        "scenes.csv",
        "sah-vs-measured.csv",
        "kernel-precision.csv",
        "offset-epsilon.csv",
        "render-termination.csv",
        "render-termination/spheres/depth=1,cutoff=0.1.png",
        "render-termination/spheres/depth=16,cutoff=0.png",
        "ablation.csv",
        "ablation.png",
        "run.json",
        "REPORT.md",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let scaling = std::fs::read_to_string(out.join("scaling.csv")).unwrap();
    let header = scaling.lines().next().unwrap();
    for col in [
        "experiment",
        "trace_ms_median",
        "trace_ms_min",
        "trace_ms_max",
        "mrays_per_s",
        "repeats",
        "trace_ms_ci_lo",
        "trace_ms_ci_hi",
        "cpu_ms_median",
        "unstable",
        "rel_to",
        "rel_median",
        "rel_ci_lo",
        "rel_ci_hi",
        "boxes_per_ray",
        "build_ms_ci_lo",
        "seed",
        "commit",
        "machine",
    ] {
        assert!(
            header.split(',').any(|c| c == col),
            "column {col} in {header}"
        );
    }
    let structures = AccelConfig::all().len();
    assert_eq!(scaling.lines().count(), 1 + 2 * structures, "{scaling}");
    let report = std::fs::read_to_string(out.join("REPORT.md")).unwrap();
    assert!(
        report.contains("## Summary") && report.contains("scaling-random-build.png"),
        "{report}"
    );
    assert!(
        report.contains("Mismatches against naive over the whole run: **0**"),
        "{report}"
    );
    assert!(
        report.contains("| 32 (reference) | 1e-7 |")
            && report.contains("[png](render-termination/spheres/depth=4,cutoff=0.01.png)"),
        "the termination table: {report}"
    );
    let json = std::fs::read_to_string(out.join("run.json")).unwrap();
    assert!(
        json.contains("\"cpu\"") && json.contains("\"ended_unix\""),
        "{json}"
    );

    // A second run replaces the results whole, and leaves no temporary directory.
    std::fs::write(out.join("stale.txt"), "from before").unwrap();
    let o = raylab(&[
        "run",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quick",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!out.join("stale.txt").exists() && out.join("REPORT.md").is_file());
    assert!(
        temporaries(dir.path()).is_empty(),
        "{:?}",
        temporaries(dir.path())
    );

    let png = out.join("scaling-random-build.png");
    std::fs::remove_file(&png).unwrap();
    let header_only = write(dir.path(), "empty.csv", scaling.lines().next().unwrap());
    let e = bad_input(&raylab(&["plot", header_only.to_str().unwrap()]));
    assert!(e.contains("no rows to plot"), "{e}");
    let o = raylab(&["plot", out.join("scaling.csv").to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(png.is_file(), "plot redraws from the CSV alone");
}

#[test]
fn bad_specs_name_the_file_and_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(
        dir.path(),
        "typo.toml",
        &TINY_SPEC.replace("repeats = 1\n", "repeets = 1\n"),
    );
    let e = bad_input(&raylab(&[
        "run",
        spec.to_str().unwrap(),
        "--out",
        dir.path().to_str().unwrap(),
    ]));
    assert!(e.contains("typo.toml") && e.contains("repeets"), "{e}");
    let e = bad_input(&raylab(&["run", "no-such-spec.toml"]));
    assert!(e.contains("no-such-spec.toml"), "{e}");
}

/// The entries of `dir` whose names start with `.raylab`: temporary files or directories.
fn temporaries(dir: &std::path::Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".raylab"))
        .collect()
}

#[test]
fn a_spec_is_checked_whole_before_anything_runs_or_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("res");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("REPORT.md"), "the previous run").unwrap();
    let second_scene_unknown = TINY_SPEC.replacen(
        "scenes = [\"builtin:spheres\"]\nrays = 200",
        "scenes = [\"builtin:nope\"]\nrays = 200",
        1,
    );
    assert_ne!(second_scene_unknown, TINY_SPEC);
    let cases = [
        (
            TINY_SPEC.replacen("rays = 200", "rays = 1000000000000", 1),
            "rays: 1000000000000 is more than the limit",
        ),
        (
            second_scene_unknown,
            "experiment 2 (scenes): scene 'builtin:nope'",
        ),
        (
            TINY_SPEC.replace("sizes = [100, 400]", "sizes = [1000000000000]"),
            "sizes: 1000000000000 is not in 1..=16000000",
        ),
    ];
    for (text, why) in cases {
        let spec = write(dir.path(), "bad.toml", &text);
        for quick in [false, true] {
            let mut args = vec![
                "run",
                spec.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ];
            if quick {
                args.push("--quick");
            }
            let e = bad_input(&raylab(&args));
            assert!(e.contains(why), "{why}: {e}");
            assert_eq!(
                std::fs::read_to_string(out.join("REPORT.md")).unwrap(),
                "the previous run"
            );
            assert_eq!(
                std::fs::read_dir(&out).unwrap().count(),
                1,
                "nothing written"
            );
            assert!(
                temporaries(dir.path()).is_empty(),
                "{:?}",
                temporaries(dir.path())
            );
        }
    }
}
