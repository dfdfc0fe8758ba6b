//! `trajred fuzz --limits` (issue 17): each scene is the static fuzz's with torque
//! limits drawn between 30 % and 80 % of the way from the holding torque to the
//! unlimited plan's peak (`trajred::report::fuzz::limits`); `--show` prints them; a
//! small seeded slice runs: a scene planned within its limits runs without a
//! saturated sample, contact or approach under 1 mm, and a plan that breaks its limits
//! is blocked with a least duration above `T`.

use trajred::report::fuzz::limits::{self, LimitBlock, FRACTIONS};
use trajred::report::fuzz::{self as fuzz};
use trajred::scenario::Scenario;

use crate::common;
use common::bin;

/// The limited scene is the static one with limits, the same text each time, and
/// each limit lies between 30 % and 80 % of the way from the holding torque to the peak.
#[test]
fn limited_scenes_are_the_static_ones_with_their_limits() {
    for i in 0..6 {
        let l = limits::scene(1, i);
        assert_eq!(l.scene.text, limits::scene(1, i).scene.text, "scene {i}");
        // (Debug: an info without a via point holds NaN.)
        let info = |x: &fuzz::SceneInfo| format!("{x:?}");
        assert_eq!(
            info(&l.scene.info),
            info(&fuzz::scene(1, i).info),
            "scene {i}"
        );
        let s = Scenario::from_toml("l.toml", &l.scene.text).expect("parses");
        for j in 0..2 {
            let limit = l.limits[j].expect("a limit");
            assert_eq!(s.torque_limits[j], Some(limit), "scene {i} joint {j}");
            assert!((FRACTIONS[0]..FRACTIONS[1]).contains(&l.fractions[j]));
            assert!(limit > 0.0, "scene {i} joint {j}");
            if s.gravity == 0.0 {
                let want = l.fractions[j] * l.peaks[j];
                assert!((limit - want).abs() <= 1e-6, "scene {i} joint {j}");
            }
        }
    }
}

/// `--show` prints the limited file, limits included, and the name says `--limits`.
#[test]
fn show_prints_the_limits() {
    let out = bin()
        .args(["fuzz", "--limits", "--show", "4", "--seed", "1"])
        .output()
        .expect("ran");
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).expect("utf-8");
    assert_eq!(text, limits::scene(1, 4).scene.text);
    assert_eq!(text.matches("torque_limit_nm = ").count(), 2, "{text}");
    assert!(text.contains("name = \"fuzz-limits-1-4\""), "{text}");
}

/// Seed 1: scene 5 is planned within its limits and reaches without a saturated
/// sample, contact or approach under 1 mm; scene 4's plan breaks them over its `T`,
/// and the block says a least duration above `T`.
#[test]
fn a_seeded_slice_keeps_its_limits() {
    let r = limits::run_scene(1, 5, true);
    assert_eq!(r.block, None, "{r:?}");
    assert_eq!(r.saturated_steps, 0, "{r:?}");
    assert_eq!(r.run.contact_steps, 0, "{r:?}");
    assert!(r.run.min_clearance >= 1e-3, "{r:?}");
    for j in 0..2 {
        assert!(r.plan_peaks[j] <= r.limits[j].expect("a limit"), "{r:?}");
    }
    let b = limits::run_scene(1, 4, true);
    assert_eq!(b.block, Some(LimitBlock::TorquePlan), "{b:?}");
    let least = b.least_duration.expect("a least duration");
    assert!(least > b.run.scene.duration, "{b:?}");
}
