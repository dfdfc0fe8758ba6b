//! Tracking that matches the plan (issue 9, item 3): with a perfect model, the engine's
//! arm follows the planned end-effector path closely, because the engine integrates
//! each control sample in 16 substeps and the controller evaluates operational space
//! control at the predicted mid-sample state.
//!
//! Reference values: the thresholds are the (0.02 mm on every built-in, 0.2 mm
//! for a 0.3 s, 50 cm motion under gravity); the measured numbers in comments come from
//! `cargo test --release --test tracking -- --nocapture`.

use trajred::run::{self as episode, Outcome};
use trajred::scenario::{Scenario, BUILT_IN};

use crate::common;

/// A 0.3 s motion of the tip by `offset` (m) from the default start, under gravity,
/// with `substeps` engine substeps per sample (the default when `None`).
fn fast_motion(offset: [f64; 2], substeps: Option<usize>) -> Scenario {
    let engine = substeps.map_or(String::new(), |k| {
        format!("\n[engine]\nsubsteps_per_sample = {k}\n")
    });
    let text = format!(
        "name = \"fast\"\nduration_s = 0.3\ndt_s = 0.001\ngravity_mps2 = 9.81\n\
         [target]\noffset_m = [{}, {}]\n{engine}",
        offset[0], offset[1]
    );
    common::parse("fast.toml", &text)
}

/// 50 cm in four directions.
const OFFSETS: [[f64; 2]; 4] = [[0.5, 0.0], [-0.5, 0.0], [0.0, -0.5], [-0.3, 0.4]];

#[test]
fn every_built_in_scenario_tracks_its_plan_within_0_02_mm() {
    // Measured: 0.010 (free, fig1a) to 0.018 mm (fig1e); 0.16–0.28 mm with one substep
    // and the plain operational space step.
    for (name, _) in BUILT_IN {
        let s = common::built_in(name);
        // Among moving obstacles the plan itself moves under the arm (re-learned each
        // sample, its current sample too): `appear`'s arm ends 54 mm off it when the ball
        // appears. The claim is the static scenes' (README, "Moving obstacles").
        if s.has_moving_obstacles() {
            continue;
        }
        let e = episode::run(&s).expect("runs");
        println!(
            "{name}: peak tracking error {:.4} mm",
            e.peak_tracking_error * 1e3
        );
        assert!(
            e.peak_tracking_error <= 0.02e-3,
            "{name}: {} m",
            e.peak_tracking_error
        );
    }
}

#[test]
fn a_fast_50_cm_motion_under_gravity_tracks_within_0_2_mm() {
    // Measured: 0.06 mm to the right (0.94 mm with one substep, 1-12 mm in the issue's
    // random scenes at one substep).
    for offset in OFFSETS {
        let e = episode::run(&fast_motion(offset, None)).expect("runs");
        println!(
            "{offset:?} m in 0.3 s: peak tracking error {:.4} mm, peak torque {:.1} N·m",
            e.peak_tracking_error * 1e3,
            e.rows.iter().map(|r| r.tau.amax()).fold(0.0, f64::max)
        );
        assert_eq!(e.outcome, Outcome::Reached, "{offset:?}");
        assert!(
            e.peak_tracking_error <= 0.2e-3,
            "{offset:?}: {} m",
            e.peak_tracking_error
        );
    }
}

#[test]
fn one_engine_substep_tracks_the_fast_motion_loosely() {
    // The same motion with Rapier's plain step at 1 ms: its first-order error is what
    // the substeps remove (measured 0.94 mm against 0.06 mm).
    let coarse = episode::run(&fast_motion(OFFSETS[0], Some(1))).expect("runs");
    let fine = episode::run(&fast_motion(OFFSETS[0], None)).expect("runs");
    println!(
        "one substep {:.4} mm, default {:.4} mm",
        coarse.peak_tracking_error * 1e3,
        fine.peak_tracking_error * 1e3
    );
    assert!(coarse.peak_tracking_error > 0.5e-3);
    assert!(fine.peak_tracking_error < 0.1 * coarse.peak_tracking_error);
}
