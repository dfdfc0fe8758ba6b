//! `trajred fuzz`: random well-formed scenes. The generator writes scenes that the
//! parser accepts and that have the drawn properties (module doc of
//! `trajred::report::fuzz`); a reduced fuzz never panics, never touches an obstacle and
//! writes the same `fuzz.csv` bytes on one thread and on two; `--show` prints a file
//! that `trajred run` reproduces row for row; bad flags exit 2 with one line.
//!
//! And the promise of issue 9 on scenes nobody wrote: of 300 random scenes, at most
//! 1 % end `missed` or `stopped` (none did when this was written: 269 reached, 31
//! blocked), every other run is `reached` or `blocked` with a reason, and no run comes
//! within 1 mm of an obstacle.

use trajred::geometry::clearance::ArmClearance;
use trajred::report::fuzz::{self, FuzzRun, FuzzSettings, START_CLEARANCE_M};
use trajred::report::output;
use trajred::report::sweep::SweepOutcome;
use trajred::scenario::Scenario;

use crate::common;
use common::{bin, scratch};

/// The reduced fuzz of these tests: 24 scenes of seed 7, on a pool of `threads`.
fn reduced(threads: usize) -> Vec<FuzzRun> {
    let settings = FuzzSettings {
        count: 24,
        seed: 7,
        ..FuzzSettings::default()
    };
    fuzz::run_with_threads(&settings, Some(threads), &|_| {}).expect("thread pool")
}

#[test]
fn every_generated_scene_parses_and_has_the_drawn_properties() {
    let (mut via, mut gravity, mut shapes) = (0, 0, std::collections::BTreeMap::new());
    let count = 600;
    for i in 0..count {
        let scene = fuzz::scene(3, i);
        let again = fuzz::scene(3, i);
        assert_eq!(scene.text, again.text, "scene {i} is not deterministic");
        // Debug text, since a scene without a via point has a NaN via clearance.
        assert_eq!(format!("{:?}", scene.info), format!("{:?}", again.info));
        let s = Scenario::from_toml("fuzz.toml", &scene.text)
            .unwrap_or_else(|e| panic!("scene {i} rejected: {e}\n{}", scene.text));
        let info = &scene.info;
        assert!(
            (0.3..=1.5).contains(&s.duration),
            "scene {i}: T = {}",
            s.duration
        );
        assert_eq!(s.duration, info.duration);
        assert_eq!(s.dt, 1e-3);
        let d = (s.target - s.start_position()).norm();
        // Drawn in [0.05, 0.60] m, then written to 0.1 mm.
        assert!((0.0499..=0.6001).contains(&d), "scene {i}: distance {d}");
        assert!(
            s.start_q[1].sin().abs() >= 0.34,
            "scene {i}: start near the edge"
        );
        assert!((1..=3).contains(&s.obstacles.len()), "scene {i}");
        assert_eq!(s.obstacles.len(), info.shapes.len());
        assert_eq!(s.vias.len(), usize::from(info.via));
        let clear = ArmClearance::new(&s.robot, &s.obstacles)
            .expect("geometry")
            .min_distance(&s.start_q);
        assert!(
            clear >= START_CLEARANCE_M - 1e-9,
            "scene {i}: start clearance {clear}"
        );
        if let Some(v) = s.vias.first() {
            assert!(
                v.velocity.norm() > 0.0,
                "scene {i}: a via point without velocity"
            );
            let k = (v.time / s.dt).round() as usize;
            assert!(k >= 2 && s.samples - k >= 2, "scene {i}: via at sample {k}");
        }
        via += usize::from(info.via);
        gravity += usize::from(s.gravity > 0.0);
        for o in &s.obstacles {
            *shapes.entry(o.kind()).or_insert(0) += 1;
        }
    }
    println!("{count} scenes: {via} with a via point, {gravity} with gravity, shapes {shapes:?}");
    // Odds 1/3 and 1/2: within 5 standard deviations of 600 draws.
    assert!((150..=250).contains(&via), "{via} via points");
    assert!((240..=360).contains(&gravity), "{gravity} with gravity");
    assert_eq!(shapes.len(), 4, "{shapes:?}");
    assert!(shapes.values().all(|&n| n >= 150), "{shapes:?}");
}

#[test]
fn a_reduced_fuzz_never_touches_and_is_the_same_bytes_on_one_and_two_threads() {
    let one = reduced(1);
    let two = reduced(2);
    let settings = FuzzSettings {
        count: 24,
        seed: 7,
        ..FuzzSettings::default()
    };
    print!("{}", output::fuzz::table(&settings, &two));
    let csv = output::fuzz::csv(&one);
    assert_eq!(
        csv,
        output::fuzz::csv(&two),
        "fuzz.csv differs between thread counts"
    );
    assert_eq!(csv.lines().count(), 25);
    let counts = fuzz::counts(&one);
    assert_eq!(counts.done, 24);
    assert_eq!(counts.touched, 0, "{counts}");
    assert_eq!(counts.failed, 0, "{counts}");
    assert_eq!(
        counts.panicked,
        0,
        "{}",
        output::fuzz::table(&settings, &one)
    );
    assert_eq!(counts.rejected, 0, "{counts}");
    assert_eq!(counts.reached + counts.blocked, 24, "{counts}");
    for r in &one {
        assert!(
            r.min_clearance > 0.0,
            "scene {}: {}",
            r.scene.index,
            r.min_clearance
        );
        if let SweepOutcome::Run(o) = r.outcome {
            let decided = o.name() == "reached";
            assert_eq!(
                decided,
                r.reason.is_empty(),
                "scene {}: {}",
                r.scene.index,
                r.reason
            );
        }
    }
}

#[test]
fn random_scenes_reach_or_are_blocked_with_a_reason_and_keep_a_millimetre_clear() {
    let settings = FuzzSettings {
        count: 300,
        seed: 7,
        ..FuzzSettings::default()
    };
    let runs = fuzz::run_with_threads(&settings, None, &|_| {}).expect("thread pool");
    print!("{}", output::fuzz::table(&settings, &runs));
    let c = fuzz::counts(&runs);
    assert_eq!((c.touched, c.failed, c.rejected), (0, 0, 0), "{c}");
    assert_eq!(c.panicked, 0, "{}", output::fuzz::table(&settings, &runs));
    // At most 1 % of the started runs missed or stopped (issue 9's acceptance).
    assert!(100 * (c.missed + c.stopped) <= c.done, "{c}");
    for r in &runs {
        assert!(
            r.min_clearance >= 1e-3,
            "scene {}: {} m",
            r.scene.index,
            r.min_clearance
        );
        if r.outcome == SweepOutcome::Run(trajred::run::Outcome::Blocked) {
            assert!(!r.reason.is_empty(), "scene {}: no reason", r.scene.index);
        }
    }
}

/// The `fuzz.csv` row of scene `i` as fields (the reason is the last, quoted one).
fn row(csv: &str, i: usize) -> Vec<String> {
    let line = csv
        .lines()
        .find(|l| l.starts_with(&format!("{i},")))
        .expect("row");
    let (head, reason) = line.split_once(",\"").expect("quoted reason");
    let mut fields: Vec<String> = head.split(',').map(String::from).collect();
    fields.push(reason.trim_end_matches('"').to_string());
    fields
}

#[test]
fn show_prints_a_file_that_run_reproduces_row_for_row() {
    let dir = scratch("show");
    let o = bin()
        .args([
            "fuzz",
            "--count",
            "6",
            "--seed",
            "11",
            "--threads",
            "2",
            "--out",
        ])
        .arg(&dir)
        .output()
        .expect("trajred fuzz");
    let stdout = String::from_utf8_lossy(&o.stdout);
    print!("{stdout}");
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        stdout.contains("closest approach over all runs"),
        "{stdout}"
    );
    let csv = std::fs::read_to_string(dir.join("fuzz.csv")).expect("fuzz.csv");
    let header: Vec<&str> = output::fuzz::HEADER.split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).expect(name);
    // A scene that ended other than reached, when there is one: the harder check.
    let i = (0..6)
        .find(|&i| row(&csv, i)[col("outcome")] != "reached")
        .unwrap_or(0);
    let shown = bin()
        .args(["fuzz", "--show", &i.to_string(), "--seed", "11"])
        .output()
        .expect("trajred fuzz --show");
    assert_eq!(shown.status.code(), Some(0));
    let text = String::from_utf8(shown.stdout).expect("UTF-8");
    assert_eq!(text, fuzz::scene(11, i).text);
    let file = dir.join("scene.toml");
    std::fs::write(&file, &text).expect("write scene");
    let run = bin()
        .arg("run")
        .arg(&file)
        .arg("--out")
        .arg(dir.join("run"))
        .output()
        .expect("trajred run");
    assert_eq!(
        run.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let summary = std::fs::read_to_string(dir.join("run/summary.json")).expect("summary.json");
    let fields = row(&csv, i);
    for (json_key, column) in [
        ("outcome", "outcome"),
        ("final_error_m", "final_error_m"),
        ("min_clearance_m", "min_clearance_m"),
        ("peak_torque_nm", "peak_torque_nm"),
    ] {
        let value = &fields[col(column)];
        let quoted = if column == "outcome" {
            format!("\"{value}\"")
        } else {
            value.clone()
        };
        let line = format!("\"{json_key}\": {quoted},");
        assert!(
            summary.contains(&line),
            "scene {i}: `{line}` not in summary.json"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_fuzz_flags_exit_2_with_one_line_and_write_nothing() {
    let dir = scratch("bad");
    for args in [
        vec!["--count", "0"],
        vec!["--count", "many"],
        vec!["--seed", "-1"],
        vec!["--seed", "9007199254740993"],
        vec!["--threads", "0"],
        vec!["--show"],
        vec!["--bogus"],
    ] {
        let o = bin()
            .arg("fuzz")
            .args(&args)
            .arg("--out")
            .arg(&dir)
            .output()
            .expect("trajred fuzz");
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{args:?}: {stderr}");
        assert!(o.stdout.is_empty(), "{args:?}");
    }
    assert_eq!(std::fs::read_dir(&dir).expect("scratch").count(), 0);
    let _ = std::fs::remove_dir_all(&dir);
}
