//! `raylab render`: the picture, the heat map, the summary, and the options' effects.

use crate::common;

use common::{bad_input, raylab, stderr, stdout, write};
use std::path::Path;
use std::process::Output;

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
    // The scene summary, and no progress bar off a terminal.
    let err = stderr(&o);
    assert!(
        err.lines()
            .all(|l| l.starts_with("raylab: scene ") || l.starts_with("raylab: note: ")),
        "{err}"
    );
    assert!(err.contains("raylab: scene builtin:spheres"), "{err}");
    let img = std::fs::read(dir.path().join("img.png")).unwrap();
    assert!(img.starts_with(PNG_MAGIC));
    // The heat map is the picture's size; its colour bar is a file of its own beside it.
    let map = image::open(&heat).unwrap();
    assert_eq!((map.width(), map.height()), (32, 24));
    let scale = dir.path().join("maps/heat-scale.png");
    let bar = image::open(&scale).unwrap().to_rgb8();
    assert!(bar.width() > 32 && bar.height() > 0);
    let dark = |p: &image::Rgb<u8>| p.0.iter().all(|&c| c < 100);
    assert!(bar.pixels().any(dark), "text and the dark end of the scale");
    for want in [
        "with naive at 32x24, 2 threads",
        "rays: primary 768, shadow ",
        "skipped: zero coefficient ",
        "terminated: max depth ",
        "Mrays/s",
        "heat map of primitives tested per pixel: min 5, max ",
        "heat.png",
        "heat-scale.png",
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
        (&["--threads", "100000"], "limit of 1024"),
        (&["--offset", "sideways"], "'sideways'"),
        (&["--offset", "fixed:-1"], "epsilon"),
        (&["--heatmap", "nodes"], "--heatmap-out"),
        (&["--heatmap-out", "h.png"], "--heatmap nodes|prims"),
        (&["--scene", "builtin:nope"], "'nope'"),
        (&["--skips-off", "early-exit,nope"], "unknown rule 'nope'"),
        (&["--skips", "off", "--skips-off", "unfiltered"], "--skips"),
        (
            &["--out", "picture.jpg"],
            "unknown image extension '.jpg' (valid: .png, .exr, .pfm)",
        ),
        (
            &["--heatmap", "prims", "--heatmap-out", "heat.exr"],
            "written as .png",
        ),
        (
            &[
                "--heatmap",
                "prims",
                "--heatmap-out",
                "heat.png",
                "--out",
                "heat-scale.png",
            ],
            "the heat map's colour bar",
        ),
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
    let looks_like_a_picture = dir.path().join("out.png");
    std::fs::create_dir(&looks_like_a_picture).unwrap();
    let o = raylab(&[
        "render",
        "--scene",
        "builtin:spheres",
        "--accel",
        "naive",
        "--out",
        looks_like_a_picture.to_str().unwrap(),
    ]);
    assert!(bad_input(&o).contains("is a directory"));
}

#[test]
fn render_writes_linear_exr_by_extension() {
    let dir = tempfile::tempdir().unwrap();
    let exr = dir.path().join("img.exr");
    let o = render_spheres(dir.path(), &["--out", exr.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let bytes = std::fs::read(&exr).unwrap();
    // OpenEXR's magic number, 20000630 little-endian.
    assert_eq!(&bytes[..4], &[0x76, 0x2f, 0x31, 0x01]);
}

/// `.pfm`: the header, the size asked for, and the same linear radiance as the EXR, the
/// first pixel of the file being the bottom-left one of the picture.
#[test]
fn render_writes_a_portable_float_map_by_extension() {
    let dir = tempfile::tempdir().unwrap();
    let (pfm, exr) = (dir.path().join("img.pfm"), dir.path().join("img.exr"));
    for out in [&pfm, &exr] {
        let o = render_spheres(dir.path(), &["--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    }
    let bytes = std::fs::read(&pfm).unwrap();
    let header = b"PF\n32 24\n-1.0\n";
    assert_eq!(&bytes[..header.len()], header);
    assert_eq!(bytes.len(), header.len() + 32 * 24 * 3 * 4);
    let float = |i: usize| {
        let at = header.len() + 4 * i;
        f32::from_le_bytes(bytes[at..at + 4].try_into().unwrap())
    };
    let linear = image::open(&exr).unwrap().to_rgb32f();
    let (bottom_left, top_right) = (linear.get_pixel(0, 23).0, linear.get_pixel(31, 0).0);
    assert_eq!([float(0), float(1), float(2)], bottom_left);
    let last = 32 * 24 * 3 - 3;
    assert_eq!([float(last), float(last + 1), float(last + 2)], top_right);
}
