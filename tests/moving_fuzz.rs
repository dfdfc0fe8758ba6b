//! `trajred fuzz --moving` (issue 18): the generator writes scenes the parser accepts,
//! with every shape, motion kind and prediction, appear/vanish, speeds up to 0.6 m/s;
//! `--show` prints the file the fuzz ran; a reduced moving fuzz gives the same bytes
//! on one thread and on two; the class and contact rules are those of the module doc
//! of `trajred::report::fuzz::moving`.

use std::collections::BTreeSet;
use trajred::geometry::motion::Motion;
use trajred::report::fuzz::moving::{self, Class};
use trajred::report::fuzz::FuzzSettings;
use trajred::report::output;
use trajred::scenario::Scenario;

use crate::common;
use common::{bin, scratch};

#[test]
fn every_moving_scene_parses_and_covers_every_kind() {
    let (mut shapes, mut motions, mut predictions) =
        (BTreeSet::new(), BTreeSet::new(), BTreeSet::new());
    let (mut appear, mut vanish, mut passable) = (0, 0, 0);
    let count = 300;
    for i in 0..count {
        let scene = moving::scene(5, i);
        assert_eq!(scene.text, moving::scene(5, i).text, "scene {i}");
        let s = Scenario::from_toml("m.toml", &scene.text)
            .unwrap_or_else(|e| panic!("scene {i} rejected: {e}\n{}", scene.text));
        assert!((1..=3).contains(&s.obstacles.len()), "scene {i}");
        shapes.extend(scene.info.shapes.iter().copied());
        predictions.insert(s.obstacle_prediction.name());
        for m in &s.motions {
            motions.insert(m.motion.name());
            appear += usize::from(m.appear > 0.0);
            vanish += usize::from(m.vanish.is_finite());
            let fastest = (0..=2000)
                .map(|j| m.motion.velocity(j as f64 * 1e-3).norm())
                .fold(0.0, f64::max);
            let slack = match m.motion {
                Motion::Waypoints { .. } => 0.01,
                _ => 1e-3,
            };
            assert!(fastest <= 0.6 + slack, "scene {i}: {fastest} m/s");
        }
        passable += usize::from(moving::class(&s) == Class::Passable);
    }
    assert_eq!(shapes.len(), 4, "{shapes:?}");
    assert_eq!(motions.len(), 4, "{motions:?}");
    assert_eq!(predictions.len(), 3, "{predictions:?}");
    assert!(
        appear > 50 && vanish > 50,
        "appear {appear}, vanish {vanish}"
    );
    // Both classes are drawn.
    assert!(
        passable > 20 && passable < count - 20,
        "passable {passable}"
    );
}

#[test]
fn a_reduced_moving_fuzz_is_the_same_bytes_on_one_and_two_threads() {
    let settings = FuzzSettings {
        count: 6,
        seed: 7,
        ..FuzzSettings::default()
    };
    let run = |n| moving::run_with_threads(&settings, Some(n), &|_| {}).expect("pool");
    let (one, two) = (run(1), run(2));
    assert_eq!(
        output::fuzz_moving::csv(&one),
        output::fuzz_moving::csv(&two)
    );
    let table = output::fuzz_moving::table(&settings, &one);
    print!("{table}");
    assert_eq!(
        output::fuzz_moving::table(&settings, &two),
        table,
        "the table has no wall time"
    );
    assert!(one.iter().all(|r| r.class.is_some()), "every scene ran");
}

#[test]
fn show_prints_the_moving_scene_and_run_reproduces_it() {
    let out = bin()
        .args(["fuzz", "--moving", "--show", "2", "--seed", "7"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(text, moving::scene(7, 2).text);
    assert!(text.contains("name = \"fuzz-moving-7-2\""), "{text}");
    let dir = scratch("moving-fuzz-show");
    let file = dir.join("scene.toml");
    std::fs::write(&file, &text).unwrap();
    let run = bin()
        .args(["run", file.to_str().unwrap(), "--out"])
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert!(
        matches!(run.status.code(), Some(0) | Some(1)),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
}

#[test]
fn a_ball_that_sweeps_the_target_pose_makes_a_threat_and_one_far_away_a_passable_scene() {
    let scene = |center: &str, velocity: &str| {
        let text = format!(
            "name = \"c\"\nduration_s = 0.6\ndt_s = 0.001\ngravity_mps2 = 0.0\n\
             [start]\nq_rad = [0.7853981633974483, 1.5707963267948966]\n\
             [target]\noffset_m = [0.25, 0.0]\n\
             [[obstacles]]\nshape = \"ball\"\nradius_m = 0.03\nmotion = \"constant_velocity\"\n\
             center_m = {center}\nvelocity_mps = {velocity}\n"
        );
        common::parse("c.toml", &text)
    };
    // A ball far above the arm's reach, moving away, never comes near.
    let far = scene("[0.0, 9.0]", "[0.0, 0.1]");
    assert_eq!(moving::class(&far), Class::Passable);
    // One that runs through the target at T/2.
    let target = far.target;
    let on = scene(
        &format!("[{}, {}]", target.x, target.y + 0.15),
        "[0.0, -0.5]",
    );
    assert_eq!(moving::class(&on), Class::Threat);
}

/// The learning flags are for static scenes: with `--moving` they are refused (exit 2,
/// one line naming them), not silently ignored, and nothing is run or written.
#[test]
fn moving_refuses_the_learning_flags() {
    for flag in [
        ["--trials", "3"],
        ["--model-error", "0.2"],
        ["--q-noise", "1e-4"],
    ] {
        let dir = scratch("moving_refuses_learning_flags");
        let out = bin()
            .args(["fuzz", "--moving", "--count", "2", "--out"])
            .arg(&dir)
            .args(flag)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{flag:?}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains("--moving runs each scene once"), "{err}");
        assert!(!dir.join("fuzz.csv").exists(), "{flag:?}");
    }
}

/// The passable rule judges the via point's pose like the start and target poses (over
/// the via's time ± 0.1 s): the scenes of the 3 × 300 campaign whose via point an
/// obstacle took (`blocked`, `via point in obstacle`, or missed there with the filter
/// holding the arm off it) are threats, not passable scenes that fail.
#[test]
fn a_via_point_in_an_obstacle_makes_a_threat() {
    let class = |seed, index| {
        let scene = moving::scene(seed, index);
        moving::class(&Scenario::from_toml("m.toml", &scene.text).unwrap())
    };
    for (seed, index) in [
        (1, 71),
        (1, 110),
        (1, 186),
        (1, 245),
        (1, 283),
        (2, 80),
        (2, 127),
        (2, 261),
        (2, 269),
        (2, 271),
    ] {
        assert_eq!(
            class(seed, index),
            Class::Threat,
            "seed {seed}, scene {index}"
        );
    }
    for (seed, index) in [(1, 69), (1, 172), (2, 260), (3, 22), (3, 70)] {
        println!("seed {seed}, scene {index}: {:?}", class(seed, index));
    }
}
