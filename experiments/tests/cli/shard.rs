//! `raylab run --shard K/N` and `raylab merge`: three shards of a spec, merged, hold the
//! rows one run of the spec writes; the merge refuses parts that do not make one run.

use crate::common;

use common::{bad_input, csv_rows, raylab, stderr, write};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// A tiny suite with structure cells, one of them shared by two experiments (scaling's
/// n=400 soup is the scenes experiment's second cell), and pieces that time kernels and
/// renders. `cell_seconds = 0` stops every timing at its fewest rounds, and passes of
/// 2000 rays keep those rounds short.
const SPEC: &str = r#"
suite = "split"
[[experiment]]
kind = "scaling"
scenes = ["builtin:soup?n={n}&seed={seed}"]
sizes = [100, 400]
structures = ["bvh", "grid"]
ray_kinds = ["random"]
rays = 200
repeats = 2
cell_seconds = 0
pass_rays = 2000
[[experiment]]
kind = "scenes"
scenes = ["builtin:spheres", "builtin:soup?n=400&seed={seed}"]
structures = ["bvh", "grid"]
ray_kinds = ["random"]
rays = 200
repeats = 2
cell_seconds = 0
pass_rays = 2000
[[experiment]]
kind = "sah-vs-measured"
scenes = ["builtin:soup?n=400&seed={seed}", "builtin:soup?n=100&seed={seed}&size=4"]
structures = ["bvh", "grid"]
ray_kinds = ["random"]
rays = 200
repeats = 2
cell_seconds = 0
pass_rays = 2000
[[experiment]]
kind = "kernel-precision"
scenes = ["builtin:icosphere?level=1"]
rays = 200
repeats = 1
cell_seconds = 0
[[experiment]]
kind = "ablation"
scenes = ["builtin:spheres"]
structures = ["naive"]
image_size = [24, 18]
repeats = 1
cell_seconds = 0
[[experiment]]
kind = "render-termination"
scenes = ["builtin:spheres"]
structures = ["naive"]
image_size = [24, 18]
repeats = 1
cell_seconds = 0
"#;

const CSVS: [&str; 6] = [
    "scaling.csv",
    "scenes.csv",
    "sah-vs-measured.csv",
    "kernel-precision.csv",
    "ablation.csv",
    "render-termination.csv",
];

/// Columns that name a row: the cell and what varies in it.
const KEY: [&str; 7] = [
    "experiment",
    "scene",
    "accel",
    "params",
    "ray_kind",
    "threads",
    "variant",
];

/// Columns that do not depend on timing: one run and a merge of shards must agree.
const COUNTS: [&str; 7] = [
    "nodes_per_ray",
    "boxes_per_ray",
    "prims_per_ray",
    "mismatches",
    "rays",
    "prims",
    "sah_cost",
];

/// The spec, run as shards 1/3, 2/3 and 3/3, each in processes of its own.
struct Split {
    dir: PathBuf,
    spec: PathBuf,
    parts: Vec<PathBuf>,
}

/// Runs the three shards once for every test of this file, in a directory of the target
/// tree (cleared first) that later tests write beside.
fn split() -> &'static Split {
    static SPLIT: OnceLock<Split> = OnceLock::new();
    SPLIT.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("shard-tests");
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let spec = write(&dir, "split.toml", SPEC);
        let parts: Vec<PathBuf> = (1..=3).map(|k| dir.join(format!("parts/{k}"))).collect();
        let children: Vec<_> = parts
            .iter()
            .enumerate()
            .map(|(i, out)| {
                std::process::Command::new(env!("CARGO_BIN_EXE_raylab"))
                    .args(["run", spec.to_str().unwrap(), "--quick", "--shard"])
                    .arg(format!("{}/3", i + 1))
                    .arg("--out")
                    .arg(out)
                    .stdout(std::process::Stdio::null())
                    .stderr(std::process::Stdio::piped())
                    .spawn()
                    .unwrap()
            })
            .collect();
        for child in children {
            let o = child.wait_with_output().unwrap();
            assert!(o.status.success(), "{}", stderr(&o));
        }
        Split { dir, spec, parts }
    })
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&read(path)).unwrap()
}

fn arg(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn three_shards_merge_into_the_rows_of_one_run() {
    let split = split();
    for (k, part) in split.parts.iter().enumerate() {
        let run = json(&part.join("run.json"));
        assert_eq!(run["shard"]["index"], k + 1, "{run}");
        assert_eq!(run["shard"]["count"], 3, "{run}");
        assert_eq!(run["spec"]["suite"], "split");
        assert_eq!(run["spec"]["quick"], true);
        assert!(run["spec"]["fingerprint"].as_str().unwrap().len() == 16);
        assert!(!run["host"].as_str().unwrap().is_empty(), "{run}");
        assert!(run["commit"].is_string());
        assert_eq!(read(&part.join("spec.toml")), SPEC);
    }
    // The shared cell is measured by the shard that holds scaling's n=400 unit, which
    // writes the scenes experiment's copy of it too.
    let holds = |part: &Path, csv: &str| {
        csv_rows(&read(&part.join(csv)))
            .iter()
            .any(|r| r["scene"] == "builtin:soup?n=400&seed=1")
    };
    let owners: Vec<&PathBuf> = split
        .parts
        .iter()
        .filter(|p| holds(p, "scaling.csv"))
        .collect();
    assert_eq!(owners.len(), 1, "one shard measures the cell");
    for part in &split.parts {
        assert_eq!(holds(part, "scenes.csv"), part == owners[0]);
    }

    let merged = split.dir.join("merged");
    let parts: Vec<&str> = split.parts.iter().map(|p| arg(p)).collect();
    // Given in any order.
    let mut args = vec!["merge", parts[2], parts[0], parts[1], "--out", arg(&merged)];
    let o = raylab(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(common::stdout(&o).contains("REPORT.md"));
    let whole = split.dir.join("whole");
    args = vec!["run", arg(&split.spec), "--quick", "--out", arg(&whole)];
    let o = raylab(&args);
    assert!(o.status.success(), "{}", stderr(&o));

    for csv in CSVS {
        let (m, w) = (
            csv_rows(&read(&merged.join(csv))),
            csv_rows(&read(&whole.join(csv))),
        );
        assert!(!w.is_empty(), "{csv}");
        assert_eq!(m.len(), w.len(), "{csv}");
        for (a, b) in m.iter().zip(&w) {
            for col in KEY.iter().chain(&COUNTS) {
                assert_eq!(a[*col], b[*col], "{csv}, column {col}: {a:?} against {b:?}");
            }
            assert!(!a["host"].is_empty() && a["host"] == b["host"], "{a:?}");
        }
    }
    // The same files: plots of the same rows, the report, the spec, run.json.
    let names = |dir: &Path| {
        let mut n: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        n.sort();
        n
    };
    assert_eq!(names(&merged), names(&whole));
    assert!(names(&merged).iter().any(|n| n.ends_with(".png")));
    // The render error images, from the one part that rendered them.
    let images = Path::new("render-termination/spheres");
    let with_images: Vec<&PathBuf> = split
        .parts
        .iter()
        .filter(|p| p.join(images).is_dir())
        .collect();
    assert_eq!(with_images.len(), 1, "one shard renders the scene");
    assert_eq!(names(&merged.join(images)), names(&whole.join(images)));
    assert_eq!(
        names(&merged.join(images)),
        names(&with_images[0].join(images))
    );
    assert!(names(&merged.join(images)).contains(&"depth=1,cutoff=0.1.png".to_owned()));
    let run = json(&merged.join("run.json"));
    assert_eq!(run["parts"].as_array().unwrap().len(), 3, "{run}");
    assert_eq!(run["hosts"].as_array().unwrap().len(), 1, "{run}");
    assert!(run.get("shard").is_none(), "a merge is no shard: {run}");
    let report = read(&merged.join("REPORT.md"));
    assert!(
        report.contains(") in 3 shards,")
            && report.contains("Mismatches against naive over the whole run: **0**"),
        "{report}"
    );
}

#[test]
fn merge_refuses_other_specs_other_commits_missing_and_repeated_shards() {
    let split = split();
    let dir = split.dir.join("refusals");
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("merged");
    let [one, two, three] = [0, 1, 2].map(|i| arg(&split.parts[i]));
    let refused = |args: &[&str]| {
        let mut all = vec!["merge"];
        all.extend(args);
        all.extend(["--out", arg(&out)]);
        let e = bad_input(&raylab(&all));
        assert!(!out.exists(), "nothing written: {e}");
        e
    };

    let e = refused(&[one, three]);
    assert!(e.contains("shard 2 of 3 is missing"), "{e}");
    let e = refused(&[three]);
    assert!(e.contains("shards 1, 2 of 3 are missing"), "{e}");
    let e = refused(&[one, two, one, three]);
    assert!(
        e.contains(&format!("'{one}' and '{one}' are both shard 1/3")),
        "{e}"
    );

    // Another spec of the same suite, kernel-precision alone: its one piece is shard 1's,
    // so its shard 2 is quick to run (and empty).
    let from = SPEC
        .find("[[experiment]]\nkind = \"kernel-precision\"")
        .unwrap();
    let to = SPEC.find("[[experiment]]\nkind = \"ablation\"").unwrap();
    let other = write(
        &dir,
        "other.toml",
        &format!("suite = \"split\"\n{}", &SPEC[from..to]),
    );
    let other_two = dir.join("other-2");
    let o = raylab(&[
        "run",
        arg(&other),
        "--quick",
        "--shard",
        "2/3",
        "--out",
        arg(&other_two),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = refused(&[one, arg(&other_two), three]);
    assert!(
        e.contains(&format!(
            "'{one}' and '{}' are parts of different specs: spec fingerprint",
            other_two.display()
        )),
        "{e}"
    );

    // A part from another commit (its run.json says so).
    let moved = dir.join("two-elsewhere");
    std::fs::create_dir_all(&moved).unwrap();
    for entry in std::fs::read_dir(two).unwrap() {
        let entry = entry.unwrap();
        // The run's files only: the part is refused for its commit before any of its
        // error images would be read.
        if entry.path().is_file() {
            std::fs::copy(entry.path(), moved.join(entry.file_name())).unwrap();
        }
    }
    let mut run = json(&moved.join("run.json"));
    run["commit"] = "0123abc".into();
    std::fs::write(moved.join("run.json"), run.to_string()).unwrap();
    let e = refused(&[one, arg(&moved), three]);
    assert!(
        e.contains("were measured at different commits") && e.contains("'0123abc'"),
        "{e}"
    );

    let e = refused(&[arg(&dir)]);
    assert!(e.contains("run.json"), "{e}");
}

#[test]
fn shard_numbers_outside_1_to_n_are_bad_input() {
    for bad in ["0/3", "4/3", "3", "1/0", "x/3"] {
        let e = bad_input(&raylab(&["run", "--shard", bad, "--out", "unused"]));
        assert!(e.contains("--shard") && e.contains(bad), "{bad}: {e}");
    }
}
