//! `trajred compare --redundancy` (issue 19): the generator's scenes are well formed
//! (every ball across an intermediate joint's straight-plan path, off the end
//! effector's straight path, clear of the arm at its start and target poses); a seeded
//! slice runs all three modes, gives the same bytes on one and two threads, and its
//! (T) and (B) runs never touch; what (K) does is printed, not asserted.

use crate::common;
use common::{bin, scratch};
use trajred::control::chain::JointTask;
use trajred::geometry::chain::ChainClearance;
use trajred::geometry::clearance::point_segment_distance;
use trajred::geometry::obstacle::Obstacle;
use trajred::report::compare::redundancy::{self, TIP_PATH_CLEARANCE_M};
use trajred::report::fuzz::START_CLEARANCE_M;
use trajred::run::chain_controller;
use trajred::scenario::ChainRun;

/// The slice the runs are checked on: `--seed 3 --count 4` (3 links), picked as one
/// whose (T) and (B) runs kept clear when this file was written; on other seeds (T) and
/// (B) runs do touch (docs/chains.md says which and why), so this slice guards against a
/// change that makes them touch here.
const SLICE: [&str; 4] = ["--seed", "3", "--count", "4"];

/// Each ball of the scene `text` checked against the straight plan's predicted arm
/// without obstacles and with the damping alone: the deepest an intermediate joint
/// goes into the ball (m, < 0 inside), the ball's surface from the end effector's
/// straight path (m), and the arm's clearance at its start and its target pose (m).
fn ball_checks(text: &str) -> Vec<(f64, f64, f64)> {
    let s = ChainRun::from_toml("scene.toml", text).unwrap();
    let mut free = s.clone();
    free.obstacles.clear();
    free.joint_task.task = JointTask::None;
    let motion = chain_controller(&free)
        .unwrap()
        .predicted_motion(&s.arm.start_q);
    let n = s.arm.chain.n();
    let (start, target) = (s.start_position(), s.target);
    s.obstacles
        .iter()
        .map(|ball| {
            let Obstacle::Ball { center, radius } = *ball else {
                panic!("not a ball: {ball:?}")
            };
            let inside = motion
                .iter()
                .flat_map(|q| {
                    let pose = s.arm.chain.pose(q);
                    (1..n).map(move |k| (pose.points[k] - center).norm() - radius)
                })
                .fold(f64::INFINITY, f64::min);
            let off_tip = point_segment_distance(&center, &start, &target) - radius;
            let c = ChainClearance::new(&s.arm.chain, std::slice::from_ref(ball)).unwrap();
            let ends = c
                .min_distance(&s.arm.start_q)
                .min(c.min_distance(motion.last().unwrap()));
            (inside, off_tip, ends)
        })
        .collect()
}

#[test]
fn every_ball_lies_across_an_intermediate_joints_path_not_the_tips() {
    for (links, seed, scenes) in [(3, 0, 0..8), (3, 3, 0..4), (4, 1, 0..4), (5, 2, 0..3)] {
        for i in scenes {
            let scene = redundancy::scene(links, seed, i);
            let head = format!("# trajred compare --redundancy --links {links} --seed {seed}");
            assert!(scene.text.starts_with(&head), "{}", scene.text);
            let checks = ball_checks(&scene.text);
            assert!(
                (1..=2).contains(&checks.len()),
                "links {links} seed {seed} scene {i}: {} balls",
                checks.len()
            );
            for (b, (inside, off_tip, ends)) in checks.iter().enumerate() {
                let at = format!("links {links} seed {seed} scene {i} ball {b}");
                assert!(*inside < 0.0, "{at}: no joint goes in ({inside} m)");
                assert!(*off_tip >= TIP_PATH_CLEARANCE_M - 1e-9, "{at}: {off_tip} m");
                assert!(*ends >= START_CLEARANCE_M - 1e-9, "{at}: {ends} m");
            }
        }
    }
}

/// `trajred compare --redundancy` on the slice with `threads` workers: its exit status,
/// `compare.csv` and table (without the wall-time line).
fn slice_bytes(threads: &str) -> (Option<i32>, String, String) {
    let dir = scratch(&format!("slice-{threads}"));
    let out = bin()
        .args(["compare", "--redundancy"])
        .args(SLICE)
        .args(["--threads", threads, "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    let table: String = String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter(|l| !l.contains(" s wall"))
        .map(|l| format!("{l}\n"))
        .collect();
    let csv = std::fs::read_to_string(dir.join("compare.csv")).unwrap_or_default();
    (out.status.code(), csv, table)
}

#[test]
fn a_seeded_slice_runs_every_mode_the_same_on_any_threads_and_t_and_b_keep_clear() {
    let one = slice_bytes("1");
    assert_eq!(one, slice_bytes("2"), "1 and 2 threads differ");
    let (status, csv, table) = one;
    eprintln!("{table}{csv}");
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 12, "4 scenes x 3 modes");
    for (k, r) in rows.iter().enumerate() {
        let mode = ["trajectory", "kinematic", "both"][k % 3];
        assert_eq!(r[col("mode")], mode);
        assert_eq!(r[col("scene")], (k / 3).to_string());
        assert!(
            ["reached", "blocked", "missed"].contains(&r[col("outcome")]),
            "{r:?}"
        );
        let clearance: f64 = r[col("min_clearance_m")].parse().unwrap();
        if mode == "kinematic" {
            // The straight plan, the planner bypassed.
            assert_eq!(r[col("plan")], "least-norm");
            assert_eq!(r[col("plan_evaluations")], "0");
        } else {
            assert_eq!(r[col("contact_steps")], "0", "{r:?}");
            assert!(clearance > 0.0, "{r:?}");
        }
    }
    // (K)'s contacts, if any, are what the comparison measures: the status stays 0.
    assert_eq!(status, Some(0), "{table}");
    assert!(
        table.contains("| (K) kinematic redundancy only | 4 |"),
        "{table}"
    );
}

#[test]
fn show_prints_the_scene_and_the_flags_need_redundancy() {
    let out = bin()
        .args(["compare", "--redundancy", "--seed", "2", "--show", "1"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert_eq!(text, redundancy::scene(3, 2, 1).text);
    assert!(ChainRun::from_toml("shown.toml", &text).is_ok());
    for args in [
        &["compare", "--links", "3"][..],
        &["compare", "--seed", "1"],
        &["compare", "--redundancy", "--links", "2"],
        &["compare", "--redundancy", "--links", "7"],
        &["compare", "--redundancy", "--quick"],
        &["compare", "--redundancy", "--count", "0"],
    ] {
        let out = bin().args(args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
    }
}
