//! The command line: the default run writes its files; bad input exits 2 with one line
//! and writes nothing.

use std::path::Path;

use crate::common;
use common::{bin, scratch};

/// Runs `trajred ARGS` in `dir`, asserts that it succeeded, and returns its standard
/// output.
fn succeeds_in(dir: &Path, args: &[&str]) -> String {
    let out = bin().current_dir(dir).args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn the_default_run_writes_every_output_and_is_deterministic() {
    let dir = scratch("cli-default");
    let out = dir.join("out");
    let table = succeeds_in(&dir, &["--out", "out"]);
    for name in [
        "free", "fig1a", "fig1b", "fig1c", "fig1d", "fig1e", "fig1f", "cross", "appear", "orbit",
    ] {
        assert!(
            table.lines().any(|l| l.starts_with(name)),
            "{name} row missing"
        );
        let csv = std::fs::read_to_string(out.join(format!("{name}.csv"))).unwrap();
        let header = csv.lines().next().unwrap();
        assert!(header.starts_with(
            "t,q1,q2,dq1,dq2,tau1,tau2,x,y,vx,vy,x_plan,y_plan,vx_plan,vy_plan,ax_cmd,ay_cmd,clearance,contact"
        ));
        assert_eq!(
            csv.lines().count(),
            1 + 601,
            "{name}: one row per sample j = 0..N"
        );
        // Beside each CSV: the time-series figure and the viewer page.
        let series = std::fs::read_to_string(out.join(format!("{name}_series.svg"))).unwrap();
        assert!(series.starts_with("<svg") && series.contains("time t (s)"));
        let page = std::fs::read_to_string(out.join(format!("{name}.html"))).unwrap();
        assert!(page.starts_with("<!DOCTYPE html>") && page.contains("id=\"trajred-data\""));
    }
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    for key in [
        "\"scenarios\"",
        "\"outcome\"",
        "\"final_error_m\"",
        "\"final_speed_mps\"",
        "\"min_clearance_m\"",
        "\"contact_steps\"",
        "\"csv\"",
        "\"dt_s\"",
        "\"duration_s\"",
        "\"gravity_mps2\"",
        "\"start_q_rad\"",
        "\"target_m\"",
        "\"robot\"",
        "\"base_m\"",
        "\"links\"",
        "\"length_m\"",
        "\"com_m\"",
        "\"mass_kg\"",
        "\"inertia_kgm2\"",
        "\"radius_m\"",
        "\"obstacles\"",
        "\"shape\"",
        "\"center_m\"",
    ] {
        assert!(summary.contains(key), "summary.json lacks {key}");
    }
    assert!(summary.contains("\"outcome\": \"blocked\""));
    let fig = std::fs::read_to_string(out.join("fig1.svg")).unwrap();
    assert!(fig.starts_with("<svg") && fig.matches("<clipPath").count() == 6);

    // Same input, same bytes.
    let again = dir.join("again");
    succeeds_in(&dir, &["--out", "again"]);
    for f in [
        "fig1c.csv",
        "fig1c_series.svg",
        "fig1c.html",
        "summary.json",
        "fig1.svg",
        "paths.svg",
    ] {
        assert_eq!(
            std::fs::read(out.join(f)).unwrap(),
            std::fs::read(again.join(f)).unwrap(),
            "{f} differs between runs"
        );
    }
}

#[test]
fn a_bad_scenario_file_exits_2_with_one_line_and_writes_nothing() {
    let dir = scratch("cli-bad");
    let cases = [
        ("unknown.toml", "[target]\noffset_m = [0.25, 0.0]\nbogus_key = 1\n", "target.bogus_key"),
        ("radius.toml", "[target]\noffset_m = [0.25, 0.0]\n[[obstacles]]\nshape = \"ball\"\ncenter_m = [0.0, 3.0]\nradius_m = -1\n", "obstacles[0].radius_m"),
        ("syntax.toml", "[target\n", "line 1"),
        ("step.toml", "dt_s = 0.0007\n[target]\noffset_m = [0.25, 0.0]\n", "duration_s"),
    ];
    for (file, text, key) in cases {
        std::fs::write(dir.join(file), text).unwrap();
        let out = bin()
            .current_dir(&dir)
            .args(["run", file, "--out", "out"])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{file}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(err.lines().count(), 1, "{file}: {err}");
        assert!(err.contains(file) && err.contains(key), "{file}: {err}");
        assert!(!dir.join("out").exists(), "{file}: output written");
    }
    // A good file followed by a bad one: still nothing written.
    std::fs::write(dir.join("good.toml"), "[target]\noffset_m = [0.25, 0.0]\n").unwrap();
    let out = bin()
        .current_dir(&dir)
        .args(["run", "good.toml", "unknown.toml", "--out", "out"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(!dir.join("out").exists());
}

#[test]
fn unknown_commands_and_options_exit_2() {
    for args in [
        &["frobnicate"][..],
        &["--bogus"],
        &["run"],
        &["run", "missing.toml"],
    ] {
        let out = bin().args(args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert_eq!(String::from_utf8(out.stderr).unwrap().lines().count(), 1);
    }
}

#[test]
fn a_user_scenario_runs_like_a_built_in_one() {
    let dir = scratch("cli-user");
    let text = "name = \"mine\"\n[target]\noffset_m = [0.0, -0.2]\n\
                [[obstacles]]\nshape = \"cuboid\"\npath_fraction = 0.5\nhalf_extents_m = [0.03, 0.02]\nangle_rad = 0.3\n";
    std::fs::write(dir.join("mine.toml"), text).unwrap();
    let table = succeeds_in(&dir, &["run", "mine.toml", "--out", "res"]);
    let row = table.lines().find(|l| l.starts_with("mine")).unwrap();
    assert!(row.contains("reached"), "{row}");
    assert!(dir.join("res/mine.csv").exists() && dir.join("res/summary.json").exists());
}

#[test]
fn stress_flags_override_a_scenario_file_and_bad_values_write_nothing() {
    let dir = scratch("cli-stress");
    std::fs::write(dir.join("plain.toml"), "[target]\noffset_m = [0.25, 0.0]\n").unwrap();
    succeeds_in(
        &dir,
        &[
            "run",
            "plain.toml",
            "--paper",
            "--mass-scale",
            "0.8",
            "--q-noise",
            "1e-4",
            "--hold",
            "0.5",
            "--out",
            "res",
        ],
    );
    // summary.json describes the run as it was made: the paper's gains, the scaled model,
    // the noise and the hold, none of which the file asks for.
    let summary = std::fs::read_to_string(dir.join("res/summary.json")).unwrap();
    for field in [
        "\"kp_per_s2\": 50",
        "\"pre_iterations_max\": 0",
        "\"mass_scale\": 0.8",
        "\"q_noise_rad\": 0.0001",
        "\"hold_s\": 0.5",
    ] {
        assert!(summary.contains(field), "{field} missing in {summary}");
    }
    let csv = std::fs::read_to_string(dir.join("res/plain.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 601 + 500, "rows of T and the hold");
    // A bad value names its flag, exits 2 and writes nothing, for files and built-ins.
    for args in [
        &["run", "plain.toml", "--hold", "0.0005"][..],
        &["run", "plain.toml", "--mass-scale", "-1"],
        &["--torque-noise", "nan"],
        &["--hold"],
    ] {
        let out = bin()
            .current_dir(&dir)
            .args(args)
            .args(["--out", "bad"])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        let flag = args.iter().find(|a| a.starts_with("--")).unwrap();
        assert!(err.contains(flag), "{args:?}: {err}");
        assert!(!dir.join("bad").exists(), "{args:?}: output written");
    }
}

/// clap's errors, mapped: every bad flag, value or argument of every command exits 2
/// with one line naming what was wrong; the help exits 0.
#[test]
fn bad_flags_of_every_command_exit_2_with_one_line() {
    let cases: [(&[&str], &str); 12] = [
        (&["--out"], "--out"),
        (&["--q-noise", "x"], "--q-noise"),
        (&["--paper", "run", "a.toml"], "run"),
        (&["list", "extra"], "extra"),
        (&["show"], "NAME"),
        (&["dynamics", "--state", "1,2,3"], "--state"),
        (&["dynamics", "--gravity", "-1"], "--gravity"),
        (&["dynamics", "--bogus"], "--bogus"),
        (&["bench", "--sizes", "a,b"], "--sizes"),
        (&["sweep", "--grid", "9y5"], "--grid"),
        (&["sweep", "--threads", "0"], "--threads"),
        (&["sweep", "--radius"], "--radius"),
    ];
    for (args, named) in cases {
        let out = bin().args(args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(named), "{args:?}: {err}");
        assert!(out.stdout.is_empty(), "{args:?}");
    }
    for args in [
        &["help"][..],
        &["--help"],
        &["sweep", "--help"],
        &["help", "run"],
    ] {
        let out = bin().args(args).output().unwrap();
        assert_eq!(out.status.code(), Some(0), "{args:?}");
        assert!(String::from_utf8(out.stdout)
            .unwrap()
            .contains("Usage: trajred"));
    }
}

#[test]
fn a_panic_is_one_line_and_exit_status_70_never_a_backtrace() {
    // TRAJRED_TEST_PANIC (test-only, undocumented) panics where a command notes the
    // scenario it runs: the run of files, the default run, a sweep, a fuzz scene shown.
    let dir = scratch("cli-panic");
    let mv34 = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/scenes/mv34.toml");
    for (args, name) in [
        (&["run", mv34][..], "mv34"),
        (&[], "free"),
        (
            &["sweep", "--grid", "2x2"],
            "free, a placement of the sweep",
        ),
        (&["fuzz", "--show", "3", "--seed", "5"], "fuzz-5-3"),
    ] {
        let out = bin()
            .current_dir(&dir)
            .args(args)
            .env("TRAJRED_TEST_PANIC", "1")
            .env("RUST_BACKTRACE", "1")
            .output()
            .unwrap();
        let stderr = String::from_utf8(out.stderr).unwrap();
        assert_eq!(out.status.code(), Some(70), "{args:?}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{args:?}: {stderr}");
        assert!(
            stderr.starts_with("trajred: internal error: src/cli/mod.rs:")
                && stderr.ends_with(&format!(": TRAJRED_TEST_PANIC is set (scenario {name})\n")),
            "{args:?}: {stderr}"
        );
        assert!(out.stdout.is_empty(), "{args:?}");
    }
    // Nothing was written, and without the variable the same commands succeed.
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
    let out = bin()
        .args(["fuzz", "--show", "3", "--seed", "5"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
}
