//! `raylab trace`: hits of a rays file, its ray intervals, and the rays files it refuses
//! without leaving output behind.

use crate::common;

use common::{bad_input, raylab, stderr, stdout, write};
use raylab_accel::AccelConfig;
use std::path::Path;
use std::process::Output;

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
fn trace_closest_writes_one_row_per_ray() {
    let dir = tempfile::tempdir().unwrap();
    let rays = write(dir.path(), "rays.csv", EYE_RAYS);
    let out = dir.path().join("hits.csv");
    let o = trace(&rays, "closest", &out);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 3, "{text}");
    assert_eq!(lines[0], "ray,accel,params,hit,prim,instance,t,u,v");
    let hit: Vec<&str> = lines[1].split(',').collect();
    assert_eq!(hit[..6], ["0", "naive", "", "true", "3", ""], "{text}");
    // The front of a unit sphere whose centre is at t = 1 along a direction of length
    // sqrt(1.2² + 8.5²): t = 1 - 1/|d|.
    let t: f32 = hit[6].parse().unwrap();
    assert!((t - (1.0 - 1.0 / 8.584288)).abs() < 1e-4, "{t}");
    assert_eq!(lines[2], "1,naive,,false,,,,,");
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
    assert_eq!(lines[0], "ray,accel,params,hit");
    assert_eq!(lines[1], "0,naive,,true");
    assert_eq!(lines[2], "1,naive,,false");
    let structures = 1 + AccelConfig::all().len();
    assert_eq!(lines.len(), 1 + 2 * structures, "{text}");
    let last = AccelConfig::all().last().unwrap().clone();
    let params = last.params_string();
    let params = if params.contains(',') {
        format!("\"{params}\"")
    } else {
        params
    };
    assert_eq!(
        lines[lines.len() - 1],
        format!("1,{},{params},false", last.name()),
        "{text}"
    );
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
    assert_eq!(lines[1], "0,naive,,false,,,,,");
    let back: Vec<&str> = lines[2].split(',').collect();
    assert_eq!(back[..5], ["1", "naive", "", "true", "3"], "{text}");
    let t: f32 = back[6].parse().unwrap();
    assert!((t - (1.0 + 1.0 / 8.584288)).abs() < 1e-4, "{t}");
    assert_eq!(lines[3], "2,naive,,false,,,,,");

    let o = trace(&rays, "any", &out);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    assert_eq!(
        text,
        "ray,accel,params,hit\n0,naive,,false\n1,naive,,true\n2,naive,,false\n"
    );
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
        "ray,accel,params,hit,prim,instance,t,u,v\n"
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
    // A directory cannot be made under a file.
    let out = dir.path().join("rays.csv/hits.csv");
    let err = bad_input(&trace(&rays, "closest", &out));
    assert!(err.contains(out.to_str().unwrap()), "{err}");
    assert_eq!(std::fs::read_to_string(&rays).unwrap(), EYE_RAYS);
}

#[test]
fn missing_rays_file_names_it() {
    let dir = tempfile::tempdir().unwrap();
    let rays = dir.path().join("absent.csv");
    let err = bad_input(&trace(&rays, "closest", &dir.path().join("hits.csv")));
    assert!(err.contains("absent.csv"), "{err}");
}

#[test]
fn trace_creates_the_output_directory_refuses_to_overwrite_an_input_and_notes_planes() {
    let dir = tempfile::tempdir().unwrap();
    let rays = write(dir.path(), "rays.csv", EYE_RAYS);
    let out = dir.path().join("new/dir/hits.csv");
    let o = trace(&rays, "closest", &out);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(out.is_file());
    // builtin:spheres stands on a plane that render draws and trace does not.
    assert!(
        stderr(&o).contains("1 plane(s) are drawn by render but not traced here"),
        "{}",
        stderr(&o)
    );
    let e = bad_input(&trace(&rays, "closest", &rays));
    assert!(e.contains("is the --rays input"), "{e}");
    assert_eq!(std::fs::read_to_string(&rays).unwrap(), EYE_RAYS);
}

#[test]
fn trace_and_check_give_the_same_output_for_any_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let mut text = String::from("ox,oy,oz,dx,dy,dz\n");
    for i in 0..500 {
        // Down through the soup's unit cube, on a 25 × 20 lattice.
        let x = (i % 25) as f32 / 25.0 + 0.02;
        let y = (i / 25) as f32 / 20.0 + 0.02;
        text.push_str(&format!("{x},{y},9,0.001,0.002,-1\n"));
    }
    let rays = write(dir.path(), "rays.csv", &text);
    let outputs: Vec<String> = ["1", "2"]
        .iter()
        .map(|threads| {
            let out = dir.path().join(format!("hits-{threads}.csv"));
            let o = raylab(&[
                "trace",
                "--scene",
                "builtin:balls?level=2",
                "--rays",
                rays.to_str().unwrap(),
                "--accel",
                "naive,bvh",
                "--query",
                "closest",
                "--out",
                out.to_str().unwrap(),
                "--threads",
                threads,
            ]);
            assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
            std::fs::read_to_string(&out).unwrap()
        })
        .collect();
    assert_eq!(outputs[0], outputs[1]);
    assert!(
        outputs[0].lines().filter(|l| l.contains(",true,")).count() > 100,
        "rays hit"
    );
    let checks: Vec<String> = ["1", "2"]
        .iter()
        .map(|threads| {
            let o = raylab(&[
                "check",
                "--scene",
                "builtin:balls?level=2",
                "--accel",
                "naive,kd-sah",
                "--rays",
                "300",
                "--threads",
                threads,
            ]);
            assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
            stdout(&o)
        })
        .collect();
    assert_eq!(checks[0], checks[1]);
}

/// On an instanced scene a hit names the flattened scene's primitive and the instance
/// that holds it, and the two-level spelling answers as every structure does.
#[test]
fn trace_names_the_instance_of_a_hit() {
    let dir = tempfile::tempdir().unwrap();
    // builtin:ellipsoids?n=1 has two ground triangles, then the one ellipsoid (id 2),
    // standing above the origin.
    let rays = write(
        dir.path(),
        "rays.csv",
        "ox,oy,oz,dx,dy,dz\n0,10,0,0,-1,0\n4,10,0,0,-1,0\n",
    );
    let out = dir.path().join("hits.csv");
    let o = raylab(&[
        "trace",
        "--scene",
        "builtin:ellipsoids?n=1",
        "--rays",
        rays.to_str().unwrap(),
        "--accel",
        "naive,two-level:top=kd-sah,bottom=grid",
        "--query",
        "closest",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    let rows: Vec<Vec<&str>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 4, "{text}");
    for r in &rows {
        let (prim, instance) = (r[r.len() - 5], r[r.len() - 4]);
        match r[0] {
            "0" => assert_eq!((prim, instance), ("2", "0"), "{text}"),
            _ => assert!(prim == "0" || prim == "1" && instance.is_empty(), "{text}"),
        }
    }
    assert!(
        stdout(&o).contains("all structures agree on every ray"),
        "{}",
        stdout(&o)
    );
}
