//! Usage errors of every command: one line, exit code 2.

use crate::common;

use common::{bad_input, raylab, stdout};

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
fn counts_mean_the_same_in_every_command_and_clap_tips_survive() {
    for cmd in [
        &["check", "--scene", "builtin:spheres", "--accel", "naive"][..],
        &["bench", "--scene", "builtin:spheres", "--accel", "naive"][..],
    ] {
        for (value, why) in [("0", "must be positive"), ("-5", "must be positive")] {
            let mut args = cmd.to_vec();
            args.extend(["--rays", value]);
            let e = bad_input(&raylab(&args));
            assert!(e.contains("--rays") && e.contains(why), "{e}");
        }
    }
    // --threads 0 is every core for bench as for render.
    let o = raylab(&[
        "bench",
        "--scene",
        "builtin:spheres",
        "--accel",
        "bvh",
        "--rays",
        "100",
        "--repeats",
        "1",
        "--threads",
        "0",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let e = bad_input(&raylab(&["run", "--quik"]));
    assert!(
        e.contains("tip: a similar argument exists: '--quick'"),
        "{e}"
    );
}
