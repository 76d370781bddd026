//! `raylab bench`: one results row per structure, its run.json, and its errors.

use crate::common;

use common::{bad_input, csv_rows, raylab, stderr, stdout, write};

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
    // The one results schema: the columns every experiment's CSV shares, among bench's own.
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
        "bytes_per_prim",
        "sah_cost",
        "mismatches",
        "verified",
        "seed",
        "commit",
        "machine",
        "host",
        "isa",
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
        assert!(!r["machine"].is_empty() && !r["host"].is_empty(), "{r:?}");
    }
    assert_eq!(
        rows[1]["params"],
        "builder=binned,bins=16,leaf=auto,min_leaf=auto,width=4,isa=auto,quantized=off"
    );
    // The BVH says which instruction set its queries ran with; naive and obvhs run
    // their baseline code and leave the column empty.
    let isas = ["avx512", "avx2", "sse2", "neon", "scalar"];
    assert!(isas.contains(&rows[1]["isa"].as_str()), "{:?}", rows[1]);
    assert_eq!(rows[0]["isa"], "", "naive chooses no instruction set");
    assert_eq!(rows[3]["isa"], "", "nor obvhs");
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
        json.contains("\"cpu\"")
            && json.contains("\"host\"")
            && json.contains("\"command\"")
            && json.contains("\"isa\""),
        "{json}"
    );
    assert!(out.contains("Mrays/s"), "{out}");
}

#[test]
fn bench_times_the_rays_of_a_file() {
    let dir = tempfile::tempdir().unwrap();
    // Two rays at the spheres scene's big sphere and one to the sky.
    let rays = write(
        dir.path(),
        "rays.csv",
        "ox,oy,oz,dx,dy,dz\n0,2.2,7,0,-1.2,-8.5\n0,2.2,7,0,-1.3,-8.5\n0,2.2,7,0,1,0\n",
    );
    let csv = dir.path().join("b.csv");
    let o = raylab(&[
        "bench",
        "--scene",
        "builtin:spheres",
        "--accel",
        "naive,bvh",
        "--rays-file",
        rays.to_str().unwrap(),
        "--repeats",
        "2",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let rows = csv_rows(&std::fs::read_to_string(&csv).unwrap());
    assert_eq!(rows.len(), 2);
    for r in &rows {
        assert_eq!((r["ray_kind"].as_str(), r["rays"].as_str()), ("file", "3"));
        assert_eq!(r["mismatches"], "0");
    }
    assert!(stdout(&o).contains("file"), "{}", stdout(&o));
    // A bad file is one line naming it; --rays with a file is refused.
    let bad = write(dir.path(), "bad.csv", "ox,oy,oz,dx,dy,dz\n0,0,0,0,0,zero\n");
    let e = bad_input(&raylab(&[
        "bench",
        "--scene",
        "builtin:spheres",
        "--accel",
        "bvh",
        "--rays-file",
        bad.to_str().unwrap(),
    ]));
    assert!(e.contains("bad.csv") && e.contains('2'), "{e}");
    bad_input(&raylab(&[
        "bench",
        "--scene",
        "builtin:spheres",
        "--accel",
        "bvh",
        "--rays-file",
        rays.to_str().unwrap(),
        "--rays",
        "10",
    ]));
}

/// `--rel-to` names the structure every paired ratio is against: its own ratio is 1,
/// and every row says so in `rel_to`; without it the default `bvh` is the reference.
#[test]
fn bench_takes_its_ratios_against_rel_to() {
    let run = |extra: &[&str]| {
        let mut args = vec![
            "--scene",
            "builtin:soup?n=300&seed=2",
            "--accel",
            "bvh,bvh:width=2,grid",
            "--rays",
            "200",
            "--repeats",
            "2",
        ];
        args.extend_from_slice(extra);
        csv_rows(&bench_csv(&args))
    };
    let bvh = "bvh:builder=binned,bins=16,leaf=auto,min_leaf=auto,width=4,isa=auto,quantized=off";
    let binary = "bvh:builder=binned,bins=16,leaf=auto,min_leaf=auto,width=2,isa=auto,\
                  quantized=off,bounds=aabb";
    for (extra, reference, index) in [
        (&[][..], bvh, 0),
        (&["--rel-to", "bvh:width=2"][..], binary, 1),
    ] {
        let rows = run(extra);
        for r in &rows {
            assert_eq!(r["rel_to"], reference, "{extra:?}: {r:?}");
        }
        let rel = |i: usize| rows[i]["rel_median"].parse::<f64>().unwrap();
        assert_eq!(rel(index), 1.0, "{extra:?}: {:?}", rows[index]);
        assert_ne!(
            rel(2),
            1.0,
            "the grid is not its own reference: {:?}",
            rows[2]
        );
    }
}

#[test]
fn bench_bad_arguments_exit_2() {
    for (args, want) in [
        (
            vec!["--kind", "diffuse"],
            "invalid value 'diffuse' for '--kind <KIND>': unknown ray kind 'diffuse' (valid: ",
        ),
        (vec!["--repeats", "1001"], "limit of 1000"),
        (vec!["--rays", "0"], "--rays"),
        (vec!["--rays", "-5"], "must be positive"),
        (vec!["--repeats", "0"], "--repeats"),
        (vec!["--threads", "-1"], "or 0 for every core"),
        (vec!["--threads", "100000"], "limit of 1024"),
        (
            vec!["--rel-to", "grid"],
            "--rel-to: grid:lambda=2,mailbox=on,levels=1 is not one of the structures",
        ),
        (vec!["--rel-to", "bvh:width=3"], "--rel-to"),
    ] {
        let mut all = vec!["bench", "--scene", "builtin:spheres", "--accel", "bvh"];
        all.extend(args);
        let err = bad_input(&raylab(&all));
        assert!(err.contains(want), "{err}");
    }
}

/// The CSV of a `bench` with `args` that must succeed.
fn bench_csv(args: &[&str]) -> String {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("b.csv");
    let mut all = vec!["bench"];
    all.extend_from_slice(args);
    all.extend(["--csv", csv.to_str().unwrap()]);
    let o = raylab(&all);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    std::fs::read_to_string(&csv).unwrap()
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
    let text = bench_csv(&[
        "--scene",
        "builtin:soup?n=2000&seed=3",
        "--accel",
        "embree:quality=high",
        "--rays",
        "300",
        "--repeats",
        "1",
    ]);
    let rows = csv_rows(&text);
    assert_eq!(rows.len(), 1, "{text}");
    assert_eq!(rows[0]["accel"], "embree");
    assert_eq!(rows[0]["params"], "quality=high,threads=1,robust=off");
    assert_eq!(rows[0]["nodes_per_ray"], "", "no node counts: empty, not 0");
    assert_eq!(rows[0]["mismatches"], "0", "{text}");
}

/// Embree's kernels are not raylab's: on the gears, where teeth meet edge to edge, a few
/// rays in a thousand hit a different primitive or miss (Debian's Embree 3.13). `check`
/// and `bench` report those mismatches and succeed; only structures with raylab's
/// kernels must agree with naive. Should a later Embree agree here, this test needs a
/// scene where it does not.
#[cfg(feature = "embree")]
#[test]
fn embree_mismatches_are_reported_and_fail_neither_check_nor_bench() {
    let o = raylab(&[
        "check",
        "--scene",
        "builtin:gears",
        "--accel",
        "embree,bvh",
        "--rays",
        "1000",
    ]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(0), "{out}{}", stderr(&o));
    let last = out.lines().last().unwrap();
    assert!(
        last.starts_with("mismatches: ")
            && last.ends_with(
                "all from structures with kernels of their own (reported, not required to be zero)"
            ),
        "{out}"
    );
    let text = bench_csv(&[
        "--scene",
        "builtin:gears",
        "--accel",
        "embree,bvh",
        "--kind",
        "random",
        "--rays",
        "1000",
        "--repeats",
        "1",
    ]);
    let rows = csv_rows(&text);
    let mismatches = |accel: &str| -> u64 {
        let row = rows.iter().find(|r| r["accel"] == accel).unwrap();
        row["mismatches"].parse().unwrap()
    };
    assert!(mismatches("embree") > 0, "{text}");
    assert_eq!(mismatches("bvh"), 0, "{text}");
}

#[cfg(unix)]
#[test]
fn ctrl_c_leaves_no_temporary_file_and_the_previous_output_as_it_was() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("b.csv");
    std::fs::write(&csv, "before").unwrap();
    // Naive over a large soup: minutes of work, so the interrupt lands mid-run.
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_raylab"))
        .args([
            "bench",
            "--scene",
            "builtin:soup?n=200000",
            "--accel",
            "naive",
            "--rays",
            "1000000",
            "--csv",
            csv.to_str().unwrap(),
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // The output's temporary file appears once its arguments are checked.
    let temporaries = || {
        std::fs::read_dir(dir.path())
            .unwrap()
            .filter(|e| {
                e.as_ref()
                    .unwrap()
                    .file_name()
                    .to_string_lossy()
                    .starts_with(".raylab")
            })
            .count()
    };
    while temporaries() == 0 {
        assert!(child.try_wait().unwrap().is_none(), "bench ended early");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let killed = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130));
    assert_eq!(temporaries(), 0, "no temporary file left");
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), "before");
}

#[test]
fn results_name_the_binarys_own_commit_wherever_it_runs() {
    let dir = tempfile::tempdir().unwrap();
    // Run outside any git checkout: the commit must still be the binary's own.
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_raylab"))
        .current_dir(dir.path())
        .args([
            "bench",
            "--scene",
            "builtin:spheres",
            "--accel",
            "naive",
            "--rays",
            "50",
            "--repeats",
            "1",
            "--csv",
            "b.csv",
        ])
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let rows = csv_rows(&std::fs::read_to_string(dir.path().join("b.csv")).unwrap());
    match option_env!("VERGEN_GIT_SHA") {
        Some(sha) => assert!(rows[0]["commit"].starts_with(sha), "{rows:?}"),
        None => assert_eq!(rows[0]["commit"], ""),
    }
}
