//! What a user meets at the command line: a run with contact exits 1 and says why, an
//! unwritable `--out` is refused before anything runs, `show --full` gives a complete
//! template, `show nosuch` points to `list`, `--help` names every output file, and
//! validation errors carry the file's line.

use std::path::Path;
use std::process::Output;
use std::time::{Duration, Instant};

use crate::common;
use common::{bin, built_in, scratch};

/// Runs `trajred ARGS` in `dir`.
fn run_in(dir: &Path, args: &[&str]) -> Output {
    bin().current_dir(dir).args(args).output().unwrap()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A scene whose 2 cm ball appears at 0.1 s in the middle of link 1 at the start pose
/// of the built-in `free`: nothing can keep it off.
fn ball_on_link_1() -> String {
    let free = built_in("free");
    let elbow = free.robot.elbow(&free.start_q);
    let c = free.robot.base + 0.5 * (elbow - free.robot.base);
    format!(
        "name = \"onlink\"\n[target]\noffset_m = [0.25, 0.0]\n[[obstacles]]\nshape = \"ball\"\n\
         center_m = [{}, {}]\nradius_m = 0.02\nappear_s = 0.1\n",
        c.x, c.y
    )
}

#[test]
fn a_run_with_contact_exits_1_and_says_why_and_a_clean_run_exits_0() {
    let dir = scratch("contact");
    std::fs::write(dir.join("onlink.toml"), ball_on_link_1()).unwrap();
    let out = run_in(&dir, &["run", "onlink.toml", "--out", "out"]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let err = stderr(&out);
    let line = err
        .lines()
        .find(|l| l.starts_with("trajred: onlink: touched an obstacle: "))
        .unwrap_or_else(|| panic!("no contact line in {err}"));
    assert!(
        line.contains("contact step(s), smallest clearance -") && line.ends_with(" mm"),
        "{line}"
    );
    assert!(err.contains("1 run(s) touched an obstacle"), "{err}");
    // The files are written all the same: they show what happened.
    assert!(dir.join("out/onlink.csv").exists());

    std::fs::write(dir.join("free.toml"), common::built_in_text("free")).unwrap();
    let out = run_in(&dir, &["run", "free.toml", "--out", "clean"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(out.stderr.is_empty(), "{}", stderr(&out));
}

#[test]
fn an_unwritable_out_is_refused_before_anything_runs() {
    let dir = scratch("unwritable");
    std::fs::write(dir.join("file"), "a regular file").unwrap();
    std::fs::write(dir.join("free.toml"), common::built_in_text("free")).unwrap();
    let commands: [&[&str]; 6] = [
        &[],
        &["run", "free.toml"],
        &["sweep", "--grid", "3x3"],
        &["fuzz", "--count", "4"],
        &["compare", "--quick"],
        &["dynamics"],
    ];
    for out in ["/proc/trajred-out", "file/out"] {
        for args in commands {
            let mut all: Vec<&str> = args.to_vec();
            all.extend(["--out", out]);
            let start = Instant::now();
            let o = run_in(&dir, &all);
            let took = start.elapsed();
            let err = stderr(&o);
            assert_eq!(o.status.code(), Some(2), "{all:?}: {err}");
            assert_eq!(err.lines().count(), 1, "{all:?}: {err}");
            assert!(
                err.starts_with(&format!("trajred: error: --out {out}: ")),
                "{all:?}: {err}"
            );
            assert!(
                o.stdout.is_empty(),
                "{all:?}: nothing runs, nothing is printed"
            );
            assert!(took < Duration::from_secs(2), "{all:?}: took {took:?}");
        }
    }
    assert!(!dir.join("file").is_dir());
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    assert_eq!(left.len(), 2, "nothing written beside the inputs");
}

#[test]
fn show_of_an_unknown_name_points_to_list() {
    let o = run_in(&scratch("nosuch"), &["show", "nosuch"]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(
        stderr(&o),
        "trajred: error: no built-in scenario `nosuch`; `trajred list` names them\n"
    );
}

#[test]
fn the_help_names_every_file_that_the_default_run_writes() {
    let dir = scratch("help-files");
    let o = run_in(&dir, &["--out", "out"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // Without a terminal the run's progress bar stays hidden.
    assert!(o.stderr.is_empty(), "{}", stderr(&o));
    let help = String::from_utf8(run_in(&dir, &["--help"]).stdout).unwrap();
    let names: Vec<String> = common::built_in_names().map(String::from).collect();
    for f in std::fs::read_dir(dir.join("out")).unwrap() {
        let file = f.unwrap().file_name().into_string().unwrap();
        let generic = names
            .iter()
            .filter(|n| file.starts_with(&format!("{n}.")) || file.starts_with(&format!("{n}_")))
            .max_by_key(|n| n.len())
            .map_or(file.clone(), |n| file.replacen(n.as_str(), "NAME", 1));
        assert!(
            help.contains(&generic),
            "--help does not name {generic} ({file})"
        );
    }
}

#[test]
fn show_full_parses_back_to_the_same_scenario_and_names_every_key() {
    use trajred::scenario::schema::TABLES;
    use trajred::scenario::Scenario;
    let dir = scratch("show-full");
    for name in common::built_in_names() {
        let o = run_in(&dir, &["show", name, "--full"]);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        let text = String::from_utf8(o.stdout).unwrap();
        let full = Scenario::from_toml(&format!("{name}.toml"), &text)
            .unwrap_or_else(|e| panic!("{name}: the template does not parse: {e}\n{text}"));
        assert_eq!(
            full,
            built_in(name),
            "{name}: the template is another scenario"
        );
        for t in TABLES {
            if !t.path.is_empty() {
                let header = if t.many {
                    format!("[[{}]]", t.path)
                } else {
                    format!("[{}]", t.path)
                };
                assert!(text.contains(&header), "{name}: no {header}");
            }
            for k in t.keys {
                let written = text.lines().any(|l| {
                    let l = l.trim_start_matches("# ");
                    l.starts_with(&format!("{} = ", k.name))
                        || l.starts_with(&format!("{}  #", k.name))
                });
                assert!(written, "{name}: key {}.{} missing", t.path, k.name);
            }
        }
    }
}

#[test]
fn library_setting_errors_name_the_setting_and_the_cli_names_the_flag() {
    use trajred::report::fuzz::FuzzSettings;
    use trajred::report::sweep::{Setting, SweepSettings};
    let e = FuzzSettings {
        count: 0,
        seed: 0,
        ..FuzzSettings::default()
    }
    .check()
    .unwrap_err();
    assert_eq!(e.setting, Setting::Count);
    assert!(e.to_string().starts_with("count: 0 must be"), "{e}");
    let bad = SweepSettings {
        columns: 0,
        ..SweepSettings::default()
    };
    let e = bad.check().unwrap_err();
    assert_eq!(e.setting, Setting::Grid);
    assert!(!e.to_string().contains("--"), "{e}");
    // The command line keeps its words.
    let o = run_in(&scratch("flags"), &["fuzz", "--count", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).starts_with("trajred: error: --count: 0 must be from 1 to "));
}

/// A check after parsing (a negative radius) names the line and column of the value, as
/// the parser's own errors do; `[obstacles]` written for `[[obstacles]]` gets a hint.
#[test]
fn errors_after_parsing_carry_the_line_and_a_plain_table_gets_a_hint() {
    let dir = scratch("error-lines");
    let body = "name = \"x\"\nduration_s = 0.6\n[start]\nq_rad = [0.3, 1.2]\n\
                [target]\noffset_m = [0.1, 0.0]\n";
    let cases = [
        (
            "[[obstacles]]\nshape = \"ball\"\ncenter_m = [1.0, 1.0]\nradius_m = -0.05\n",
            "obstacles[0].radius_m: -0.05 must be > 0 (line 10, column 12)",
        ),
        (
            "[obstacles]\nshape = \"ball\"\ncenter_m = [1.0, 1.0]\nradius_m = 0.05\n",
            "did you mean `[[obstacles]]`?",
        ),
    ];
    for (k, (tail, want)) in cases.iter().enumerate() {
        let file = dir.join(format!("case{k}.toml"));
        std::fs::write(&file, format!("{body}{tail}")).unwrap();
        let o = bin()
            .arg("run")
            .arg(&file)
            .arg("--out")
            .arg(dir.join("out"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(want), "{err}");
    }
}

#[test]
fn a_standard_output_closed_early_ends_quietly_with_141_not_an_internal_error() {
    // `trajred schema | head -1` closes the pipe under trajred: the standard library's
    // print then panics with a broken pipe, which was reported as an internal error (70).
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let out = bin()
        .arg("schema")
        .stdout(writer)
        .stderr(std::process::Stdio::piped())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(141), "{}", stderr(&out));
    assert!(out.stderr.is_empty(), "{}", stderr(&out));
}
