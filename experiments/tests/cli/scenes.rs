//! `raylab scenes` and `raylab gen`, and scene files given where a scene is named.

use crate::common;

use common::{bad_input, raylab, stderr, stdout, write};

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
