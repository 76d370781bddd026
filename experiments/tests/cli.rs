//! The `raylab` binary end to end: exit codes, one-line errors, output files.

use raylab_accel::AccelConfig;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs `raylab` with `args`.
fn raylab(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_raylab"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8(o.stdout.clone()).unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8(o.stderr.clone()).unwrap()
}

/// Asserts exit code 2 and exactly one `raylab: error:` line; returns that line.
fn bad_input(o: &Output) -> String {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert_eq!(err.lines().count(), 1, "one line: {err}");
    assert!(err.starts_with("raylab: error: "), "{err}");
    err
}

/// The rows of a CSV text, each a map from column name to cell (cells may hold commas).
fn csv_rows(text: &str) -> Vec<std::collections::HashMap<String, String>> {
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let header = reader.headers().unwrap().clone();
    reader
        .records()
        .map(|r| {
            let r = r.unwrap();
            header
                .iter()
                .map(String::from)
                .zip(r.iter().map(String::from))
                .collect()
        })
        .collect()
}

/// Writes `text` to `name` in `dir`.
fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// `raylab trace` on builtin:spheres with the naive structure.
fn trace(rays: &Path, query: &str, out: &Path) -> Output {
    raylab(&[
        "trace",
        "--scene",
        "builtin:spheres",
        "--rays",
        rays.to_str().unwrap(),
        "--accel",
        "naive",
        "--query",
        query,
        "--out",
        out.to_str().unwrap(),
    ])
}

/// From the camera of builtin:spheres at the centre of the big sphere (prim 3; no
/// triangles, so sphere ids start at 0), and straight up into the sky.
const EYE_RAYS: &str = "ox,oy,oz,dx,dy,dz\n0,2.2,7,0,-1.2,-8.5\n0,2.2,7,0,1,0\n";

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
    let kinds = ["primary", "shadow", "secondary", "random"];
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

#[test]
fn trace_closest_writes_one_row_per_ray() {
    let dir = tempfile::tempdir().unwrap();
    let rays = write(dir.path(), "rays.csv", EYE_RAYS);
    let out = dir.path().join("hits.csv");
    let o = trace(&rays, "closest", &out);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 3, "{text}");
    assert_eq!(lines[0], "ray,accel,hit,prim,t,u,v");
    let hit: Vec<&str> = lines[1].split(',').collect();
    assert_eq!(hit[..4], ["0", "naive", "1", "3"], "{text}");
    // The front of a unit sphere whose centre is at t = 1 along a direction of length
    // sqrt(1.2² + 8.5²): t = 1 - 1/|d|.
    let t: f32 = hit[4].parse().unwrap();
    assert!((t - (1.0 - 1.0 / 8.584288)).abs() < 1e-4, "{t}");
    assert_eq!(lines[2], "1,naive,0,,,,");
    let summary = stdout(&o);
    assert!(summary.contains("agree"), "{summary}");
}

#[test]
fn trace_any_and_several_structures_in_list_order() {
    let dir = tempfile::tempdir().unwrap();
    let rays = write(dir.path(), "rays.csv", EYE_RAYS);
    let out = dir.path().join("any.csv");
    let o = raylab(&[
        "trace",
        "--scene",
        "builtin:spheres",
        "--rays",
        rays.to_str().unwrap(),
        "--accel",
        "naive,all",
        "--query",
        "any",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "ray,accel,hit");
    assert_eq!(lines[1], "0,naive,1");
    assert_eq!(lines[2], "1,naive,0");
    let structures = 1 + AccelConfig::all().len();
    assert_eq!(lines.len(), 1 + 2 * structures, "{text}");
    let last = AccelConfig::all().last().unwrap().label();
    assert_eq!(lines[lines.len() - 1], format!("1,{last},0"), "{text}");
}

#[test]
fn trace_honours_tmin_and_tmax() {
    let dir = tempfile::tempdir().unwrap();
    // Stops short of the sphere; starts inside it (back face, still prim 3); a ray to
    // the sky ignores its interval.
    let rays = write(
        dir.path(),
        "seg.csv",
        "tmax,ox,oy,oz,dx,dy,dz,tmin\n0.5,0,2.2,7,0,-1.2,-8.5,0\ninf,0,2.2,7,0,-1.2,-8.5,0.95\n3,0,2.2,7,0,1,0,1\n",
    );
    let out = dir.path().join("hits.csv");
    let o = trace(&rays, "closest", &out);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 4, "{text}");
    assert_eq!(lines[1], "0,naive,0,,,,");
    let back: Vec<&str> = lines[2].split(',').collect();
    assert_eq!(back[..4], ["1", "naive", "1", "3"], "{text}");
    let t: f32 = back[4].parse().unwrap();
    assert!((t - (1.0 + 1.0 / 8.584288)).abs() < 1e-4, "{t}");
    assert_eq!(lines[3], "2,naive,0,,,,");

    let o = trace(&rays, "any", &out);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    assert_eq!(text, "ray,accel,hit\n0,naive,0\n1,naive,1\n2,naive,0\n");
}

#[test]
fn trace_with_no_rays_writes_just_the_header() {
    let dir = tempfile::tempdir().unwrap();
    let rays = write(dir.path(), "rays.csv", "ox,oy,oz,dx,dy,dz\n");
    let out = dir.path().join("hits.csv");
    let o = trace(&rays, "closest", &out);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(&out).unwrap(),
        "ray,accel,hit,prim,t,u,v\n"
    );
}

#[test]
fn malformed_rays_files_fail_without_writing_output() {
    let h = "ox,oy,oz,dx,dy,dz\n0,0,0,0,0,1\n";
    let cases = [
        (
            "missing",
            "ox,oy,dx,dy,dz\n0,0,1,0,0\n",
            ":1: missing column 'oz'",
        ),
        ("nan", &format!("{h}0,0,NaN,1,0,0\n"), ":3: column 'oz'"),
        (
            "number",
            &format!("{h}0,0,0,1,abc,0\n"),
            ":3: column 'dy': 'abc' is not a number",
        ),
        (
            "zero",
            &format!("{h}1,2,3,0,0,0\n"),
            ":3: direction is zero",
        ),
        (
            "unknown",
            "ox,oy,oz,dx,dy,dz,tmx\n0,0,0,1,0,0,1\n",
            ":1: unknown column 'tmx'",
        ),
        (
            "bad_tmax",
            "ox,oy,oz,dx,dy,dz,tmin,tmax\n0,0,0,1,0,0,2,1\n",
            ":2: column 'tmax'",
        ),
        (
            "short_row",
            &format!("{h}0,0,0,1,0\n"),
            ":3: expected 6 fields",
        ),
        ("empty", "", ": empty file"),
    ];
    for (name, text, want) in cases {
        let dir = tempfile::tempdir().unwrap();
        let file = format!("{name}.csv");
        let rays = write(dir.path(), &file, text);
        let out = dir.path().join("hits.csv");
        let err = bad_input(&trace(&rays, "closest", &out));
        assert!(err.contains(&format!("{file}{want}")), "{name}: {err}");
        assert!(!out.exists(), "{name}: no output left behind");
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(
            left.len(),
            1,
            "{name}: only the rays file remains: {left:?}"
        );
    }
}

#[test]
fn bad_input_leaves_an_existing_output_untouched() {
    let dir = tempfile::tempdir().unwrap();
    let out = write(dir.path(), "hits.csv", "precious\n");
    let rays = write(dir.path(), "rays.csv", "ox,oy,oz,dx,dy,dz\n0,0,0,1,x,0\n");
    let err = bad_input(&trace(&rays, "closest", &out));
    assert!(err.contains("rays.csv:2: column 'dy'"), "{err}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "precious\n");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);

    let good = write(dir.path(), "good.csv", EYE_RAYS);
    let o = raylab(&[
        "trace",
        "--scene",
        "builtin:spheres",
        "--rays",
        good.to_str().unwrap(),
        "--accel",
        "bogus",
        "--query",
        "any",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(bad_input(&o).contains("'bogus'"));
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "precious\n");
}

#[test]
fn unwritable_output_names_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let rays = write(dir.path(), "rays.csv", EYE_RAYS);
    let out = dir.path().join("no_such_dir/hits.csv");
    let err = bad_input(&trace(&rays, "closest", &out));
    assert!(err.contains(out.to_str().unwrap()), "{err}");
    assert!(!dir.path().join("no_such_dir").exists());
}

#[test]
fn missing_rays_file_names_it() {
    let dir = tempfile::tempdir().unwrap();
    let rays = dir.path().join("absent.csv");
    let err = bad_input(&trace(&rays, "closest", &dir.path().join("hits.csv")));
    assert!(err.contains("absent.csv"), "{err}");
}

#[test]
fn scenes_lists_generators_and_parameters() {
    let o = raylab(&["scenes"]);
    assert_eq!(o.status.code(), Some(0));
    let out = stdout(&o);
    assert!(out.contains("builtin:soup"), "{out}");
    assert!(out.contains("builtin:spheres"), "{out}");
    let n = out
        .lines()
        .find(|l| l.split_whitespace().next() == Some("n"))
        .unwrap_or_else(|| panic!("soup's n parameter: {out}"));
    assert!(
        n.contains("10000") && n.contains("number of triangles"),
        "{n}"
    );
}

/// A tiny suite touching every experiment kind, small enough for the test profile.
const TINY_SPEC: &str = r#"
suite = "tiny"
[[experiment]]
kind = "scaling"
scenes = ["builtin:soup?n={n}&seed={seed}"]
sizes = [100, 400]
ray_kinds = ["random"]
rays = 200
repeats = 2
[[experiment]]
kind = "scenes"
scenes = ["builtin:spheres"]
rays = 200
repeats = 2
[[experiment]]
kind = "sah-vs-measured"
scenes = ["builtin:soup?n=200"]
ray_kinds = ["random"]
rays = 100
repeats = 1
[[experiment]]
kind = "time-vs-error"
scenes = ["builtin:spheres"]
structures = ["naive"]
rays = 200
repeats = 1
[[experiment]]
kind = "render-error"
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
    for f in [
        "scaling.csv",
        "scenes.csv",
        "sah-vs-measured.csv",
        "time-vs-error.csv",
        "render-error.csv",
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
    let json = std::fs::read_to_string(out.join("run.json")).unwrap();
    assert!(
        json.contains("\"cpu\"") && json.contains("\"ended_unix\""),
        "{json}"
    );

    let png = out.join("scaling-random-build.png");
    std::fs::remove_file(&png).unwrap();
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

/// `raylab render` of builtin:spheres at 32×24 with naive into `dir/img.png`; `extra`
/// adds arguments, and an option it names replaces the default one.
fn render_spheres(dir: &Path, extra: &[&str]) -> Output {
    let out = dir.join("img.png");
    let defaults = [
        ("--scene", "builtin:spheres"),
        ("--accel", "naive"),
        ("--width", "32"),
        ("--height", "24"),
        ("--out", out.to_str().unwrap()),
    ];
    let mut args = vec!["render"];
    for (key, value) in defaults {
        if !extra.contains(&key) {
            args.extend([key, value]);
        }
    }
    args.extend_from_slice(extra);
    raylab(&args)
}

const PNG_MAGIC: &[u8] = b"\x89PNG\r\n\x1a\n";

#[test]
fn render_writes_the_picture_the_heat_map_and_a_summary() {
    let dir = tempfile::tempdir().unwrap();
    let heat = dir.path().join("maps/heat.png");
    let o = render_spheres(
        dir.path(),
        &[
            "--heatmap",
            "prims",
            "--heatmap-out",
            heat.to_str().unwrap(),
            "--threads",
            "2",
        ],
    );
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(0), "{out}{}", stderr(&o));
    assert!(stderr(&o).is_empty(), "no progress bar off a terminal");
    let img = std::fs::read(dir.path().join("img.png")).unwrap();
    assert!(img.starts_with(PNG_MAGIC));
    assert!(std::fs::read(&heat).unwrap().starts_with(PNG_MAGIC));
    for want in [
        "with naive at 32x24, 2 threads",
        "rays: primary 768, shadow ",
        "skipped: zero coefficient ",
        "terminated: max depth ",
        "Mrays/s",
        "heat map of primitives tested per pixel: min 5, max ",
        "heat.png",
    ] {
        assert!(out.contains(want), "{want:?} in {out}");
    }

    // The same render again gives the same bytes: the output is deterministic.
    let again = tempfile::tempdir().unwrap();
    let o = render_spheres(again.path(), &["--threads", "1", "--fresnel", "off"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(std::fs::read(again.path().join("img.png")).unwrap(), img);
}

#[test]
fn render_options_change_the_counts() {
    let dir = tempfile::tempdir().unwrap();
    let count = |extra: &[&str]| {
        let o = render_spheres(dir.path(), extra);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let out = stdout(&o);
        let rays = out.lines().find(|l| l.starts_with("rays: ")).unwrap();
        rays.split("total ")
            .nth(1)
            .unwrap()
            .split(' ')
            .next()
            .unwrap()
            .parse::<u64>()
            .unwrap()
    };
    let plain = count(&[]);
    assert!(count(&["--max-depth", "0"]) < plain);
    assert!(count(&["--min-strength", "0.5"]) < plain);
    assert!(count(&["--skips", "off"]) > plain);
    assert!(count(&["--fresnel", "on", "--offset", "fixed:0.001"]) > 768);
}

#[test]
fn render_bad_input_is_one_line_exit_2_and_leaves_no_file() {
    let cases: &[(&[&str], &str)] = &[
        (&["--accel", "octtree"], "'octtree'"),
        (&["--accel", "naive,naive"], "one structure"),
        (&["--width", "0"], "0x24"),
        (&["--max-depth", "1000"], "max depth 1000"),
        (&["--min-strength", "2"], "min strength 2"),
        (&["--threads", "100000"], "100000 threads"),
        (&["--offset", "sideways"], "'sideways'"),
        (&["--offset", "fixed:-1"], "epsilon"),
        (&["--heatmap", "nodes"], "--heatmap-out"),
        (&["--heatmap-out", "h.png"], "--heatmap nodes|prims"),
        (&["--scene", "builtin:nope"], "'nope'"),
        (&["--skips-off", "early-exit,nope"], "unknown rule 'nope'"),
        (&["--skips", "off", "--skips-off", "unfiltered"], "--skips"),
    ];
    for (extra, want) in cases {
        let dir = tempfile::tempdir().unwrap();
        let precious = write(dir.path(), "img.png", "precious");
        let o = render_spheres(dir.path(), extra);
        let err = bad_input(&o);
        assert!(err.contains(want), "{extra:?}: {err}");
        assert_eq!(
            std::fs::read_to_string(&precious).unwrap(),
            "precious",
            "{extra:?}"
        );
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            1,
            "{extra:?}: no temporary or heat file left"
        );
    }
}

#[test]
fn render_to_a_directory_fails_before_rendering() {
    let dir = tempfile::tempdir().unwrap();
    let o = raylab(&[
        "render",
        "--scene",
        "builtin:spheres",
        "--accel",
        "naive",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(bad_input(&o).contains("is a directory"));
}
#[test]
fn bench_writes_a_row_per_structure_and_run_json() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("bench/soup.csv");
    let o = raylab(&[
        "bench",
        "--scene",
        "builtin:soup?n=300&seed=2",
        "--accel",
        "naive,bvh,bvh:builder=sweep,obvhs-cwbvh,obvhs-bvh2",
        "--kind",
        "random",
        "--rays",
        "200",
        "--repeats",
        "2",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(0), "{out}{}", stderr(&o));
    let text = std::fs::read_to_string(&csv).unwrap();
    // The one results schema: DESIGN.md's columns among its own.
    let header = text.lines().next().unwrap();
    for column in [
        "experiment",
        "scene",
        "prims",
        "accel",
        "params",
        "ray_kind",
        "rays",
        "threads",
        "build_ms",
        "trace_ms_median",
        "trace_ms_min",
        "trace_ms_max",
        "mrays_per_s",
        "nodes_per_ray",
        "prims_per_ray",
        "mem_bytes",
        "sah_cost",
        "mismatches",
        "verified",
        "seed",
        "commit",
        "machine",
    ] {
        assert!(header.split(',').any(|c| c == column), "{column}: {header}");
    }
    let rows = csv_rows(&text);
    assert_eq!(rows.len(), 5, "{text}");
    let accels: Vec<&str> = rows.iter().map(|r| r["accel"].as_str()).collect();
    assert_eq!(accels, ["naive", "bvh", "bvh", "obvhs-cwbvh", "obvhs-bvh2"]);
    for r in &rows {
        assert_eq!(r["experiment"], "bench", "{r:?}");
        assert_eq!(r["scene"], "builtin:soup?n=300&seed=2", "{r:?}");
        assert_eq!(r["prims"], "300", "{r:?}");
        assert_eq!(
            [&r["ray_kind"], &r["rays"], &r["threads"]],
            ["random", "200", "1"],
            "{r:?}"
        );
        assert_eq!(r["mismatches"], "0", "no mismatches: {r:?}");
        assert_eq!(r["verified"], "200", "every ray verified: {r:?}");
        assert_eq!(r["sample"], "", "every ray timed: {r:?}");
        assert!(r["trace_ms_min"].parse::<f64>().unwrap() > 0.0, "{r:?}");
        assert!(!r["machine"].is_empty(), "{r:?}");
    }
    assert_eq!(rows[1]["params"], "builder=binned,bins=16,leaf=4,width=4");
    assert!(
        rows[1]["nodes_per_ray"].parse::<f64>().unwrap() > 0.0,
        "bvh counts nodes"
    );
    assert!(rows[1]["measured_cost"].parse::<f64>().unwrap() > 0.0);
    assert_eq!(
        rows[4]["nodes_per_ray"], "",
        "obvhs-bvh2 cannot count nodes: empty, not 0"
    );
    assert_eq!(rows[4]["measured_cost"], "", "nor its measured cost");
    assert_eq!(rows[0]["sah_cost"], "", "naive has no SAH cost");
    // And `raylab plot` redraws it.
    let o = raylab(&["plot", csv.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let json = std::fs::read_to_string(dir.path().join("bench/soup.run.json")).unwrap();
    assert!(
        json.contains("\"cpu\"") && json.contains("\"command\""),
        "{json}"
    );
    assert!(out.contains("Mrays/s"), "{out}");
}

#[test]
fn bench_bad_arguments_exit_2() {
    for (args, want) in [
        (vec!["--kind", "diffuse"], "'diffuse'"),
        (vec!["--rays", "0"], "--rays"),
        (vec!["--threads", "0"], "--threads"),
    ] {
        let mut all = vec!["bench", "--scene", "builtin:spheres", "--accel", "bvh"];
        all.extend(args);
        let err = bad_input(&raylab(&all));
        assert!(err.contains(want), "{err}");
    }
}

#[test]
fn gen_writes_obj_and_mtl_that_load_back() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sub/teapot.obj");
    let o = raylab(&[
        "gen",
        "teapot",
        "--param",
        "n=200",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stdout(&o).starts_with("wrote "), "{}", stdout(&o));
    let obj = std::fs::read_to_string(&out).unwrap();
    assert!(obj.contains("mtllib teapot.mtl"), "{obj}");
    assert!(dir.path().join("sub/teapot.mtl").is_file());
    // The written file is a scene like any other.
    let o = raylab(&[
        "check",
        "--scene",
        out.to_str().unwrap(),
        "--accel",
        "naive",
        "--rays",
        "50",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("raylab: scene ") && err.contains("240 triangles"),
        "{err}"
    );
    assert!(
        err.contains("no lights given"),
        "the default light is noted: {err}"
    );

    // Spheres are tessellated, and the notes say so.
    let out = dir.path().join("balls.obj");
    let o = raylab(&[
        "gen",
        "builtin:balls?level=1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("10 spheres written as icospheres"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn gen_refuses_bad_names_parameters_and_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.obj");
    let out = out.to_str().unwrap();
    let err = bad_input(&raylab(&["gen", "nope", "--out", out]));
    assert!(err.contains("unknown built-in scene 'nope'"), "{err}");
    let err = bad_input(&raylab(&["gen", "teapot", "--param", "m=3", "--out", out]));
    assert!(err.contains("unknown parameter 'm'"), "{err}");
    let err = bad_input(&raylab(&["gen", "teapot", "--out", "x.stl"]));
    assert!(err.contains("must end in .obj"), "{err}");
    assert!(!dir.path().join("x.obj").exists());
}

#[test]
fn scene_files_load_and_bad_ones_are_one_line_errors() {
    let dir = tempfile::tempdir().unwrap();
    let obj = write(
        dir.path(),
        "t.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\n",
    );
    let err = bad_input(&raylab(&[
        "check",
        "--scene",
        obj.to_str().unwrap(),
        "--accel",
        "naive",
    ]));
    assert!(
        err.contains("t.obj': line 5: vertex index 9 out of range"),
        "{err}"
    );
    let toml = write(
        dir.path(),
        "s.toml",
        "[[mesh]]\nsource = \"builtin:icosphere?level=1\"\n[[mesh]]\nsource = \"builtin:cube?s=2\"\ntranslate = [3, 0, 0]\n",
    );
    let o = raylab(&[
        "check",
        "--scene",
        toml.to_str().unwrap(),
        "--accel",
        "all",
        "--rays",
        "100",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stderr(&o).contains("128 prims"), "{}", stderr(&o));
    let err = bad_input(&raylab(&[
        "check",
        "--scene",
        "real:nothing",
        "--accel",
        "naive",
    ]));
    assert!(err.contains("unknown real mesh"), "{err}");
}

#[test]
fn usage_errors_of_every_command_are_one_line_exit_2() {
    let cases: &[(&[&str], &str)] = &[
        (&["check"], "--scene"),
        (
            &[
                "check",
                "--scene",
                "builtin:spheres",
                "--accel",
                "naive",
                "--rays",
                "abc",
            ],
            "'abc'",
        ),
        (&["bench"], "--scene"),
        (&["bench", "--scene"], "--scene"),
        (&["trace"], "--rays"),
        (&["render"], "--scene"),
        (
            &["render", "--scene", "builtin:spheres", "--width", "x"],
            "'x'",
        ),
        (&["scenes", "extra"], "'extra'"),
        (&["gen"], "--out"),
        (&["run", "--bogus"], "'--bogus'"),
        (&["plot"], "<CSV>"),
        (&["stress", "--bogus"], "'--bogus'"),
        (&["stress", "--quick", "--quick"], "'--quick'"),
        (&["stress", "--csv"], "--csv"),
        (&["nosuch"], "'nosuch'"),
    ];
    for (args, want) in cases {
        let err = bad_input(&raylab(args));
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(!err.contains("Usage"), "{args:?}: {err}");
    }
    let version = raylab(&["--version"]);
    assert_eq!(version.status.code(), Some(0));
    assert!(stdout(&version).starts_with("raylab "));
}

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

/// `--accel embree` (cargo feature `embree`): checked by primitive ids, said so on
/// stderr, benched with its counters empty.
#[cfg(feature = "embree")]
#[test]
fn embree_is_checked_by_primitive_ids_and_benched_without_counts() {
    let o = raylab(&[
        "check",
        "--scene",
        "builtin:soup?n=2000&seed=3",
        "--accel",
        "embree,bvh",
        "--rays",
        "500",
    ]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(0), "{out}{}", stderr(&o));
    assert!(out.contains("embree:quality=medium,threads=1"), "{out}");
    assert!(out.ends_with("mismatches: 0\n"), "{out}");
    assert!(stderr(&o).contains("embree: answers with its own kernels"));
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("b.csv");
    let o = raylab(&[
        "bench",
        "--scene",
        "builtin:soup?n=2000&seed=3",
        "--accel",
        "embree:quality=high",
        "--rays",
        "300",
        "--repeats",
        "1",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows = csv_rows(&text);
    assert_eq!(rows.len(), 1, "{text}");
    assert_eq!(rows[0]["accel"], "embree");
    assert_eq!(rows[0]["params"], "quality=high,threads=1");
    assert_eq!(rows[0]["nodes_per_ray"], "", "no node counts: empty, not 0");
    assert_eq!(rows[0]["mismatches"], "0", "{text}");
}
