//! Two scenes of `trajred fuzz --limits --seed 1` on which the IPOPT oracle
//! (`python/oracles/limited_fuzz.py`, docs/limits.md) found plans within the exact
//! torque limits that trajred's planner once gave up on, kept as files
//! (`tests/scenes/fuzz-limits-1-8.toml`, `-9.toml`, each with IPOPT's numbers in its
//! header):
//!
//! - scene 8 (gravity; the holding torque 99 % of joint 1's limit): IPOPT is feasible at
//!   the scene's own `T` = 0.705 s, so the run must not be blocked, and it must run
//!   within its limits (it said `least duration 0.775 s` while its plan aimed at the
//!   full margin inside the limits);
//! - scene 9 (no gravity): IPOPT's shortest feasible horizon is 1.217 s, so
//!   `least_duration_s` must be within 2 ms of it (it said 1.220 s while each horizon
//!   of the bisection was learned from the least-norm plan);
//! - scene 4 (no gravity): IPOPT's shortest feasible horizon is 0.564 s (infeasible at
//!   0.562 s), so `least_duration_s` must lie in 0.563–0.566 s (it said 0.567 s before
//!   the search walked down from the bisection's end), and stretched to it the run must
//!   reach with no saturated step (its motors saturated on 14 and 40 steps before each
//!   plan with a torque limit was checked in a rollout, `trajred::run::saturates`).
//!
//! And a seeded random slice beside them: scene 11 of the same seed, stretched, reaches
//! within its limits (its second motor saturated on 17 steps before the rollout check).

use trajred::report::fuzz::limits;
use trajred::run::{run, Episode, Outcome};
use trajred::scenario::Scenario;

/// IPOPT's shortest feasible horizon of scene 9, in s (its file's header).
const IPOPT_LEAST_9: f64 = 1.217;

/// IPOPT's shortest feasible horizon of scene 4, and the horizon it finds infeasible,
/// in s (its file's header).
const IPOPT_LEAST_4: (f64, f64) = (0.564, 0.562);

/// Issue 17's tolerance on the least duration, in s.
const TOLERANCE: f64 = 0.002;

/// The scene file `tests/scenes/NAME`.
fn scene(name: &str) -> Scenario {
    let path = format!("{}/tests/scenes/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).expect("the scene file");
    Scenario::from_toml(name, &text).expect("a valid scene")
}

/// Scene 8 is not blocked: it reaches over its own horizon without a saturated
/// sample or contact, its plan's peaks within the limits.
#[test]
fn scene_8_runs_over_the_horizon_ipopt_finds_feasible() {
    let s = scene("fuzz-limits-1-8.toml");
    let e = run(&s).expect("ran");
    assert!(e.blocked.is_none(), "{:?}", e.blocked);
    assert_eq!(e.outcome, Outcome::Reached, "{:?}", e.outcome);
    assert_eq!(e.scenario.duration, 0.705);
    assert_eq!(e.contact_steps, 0);
    assert!(
        e.limit_steps.iter().all(|l| l.saturated == 0),
        "{:?}",
        e.limit_steps
    );
}

/// Scene 9 is blocked by its torque limit over `T` (as IPOPT: least peak ratio 1.1038),
/// with a least duration within 2 ms of IPOPT's shortest feasible horizon.
#[test]
fn scene_9_least_duration_is_ipopts_within_2_ms() {
    let s = scene("fuzz-limits-1-9.toml");
    let e = run(&s).expect("ran");
    let b = e.blocked.as_ref().expect("blocked");
    assert_eq!(b.reason.name(), "torque limit", "{b:?}");
    let least = e.stretch.least_duration.expect("a least duration");
    assert!(
        (least - IPOPT_LEAST_9).abs() <= TOLERANCE + 1e-9,
        "least duration {least} s against IPOPT's {IPOPT_LEAST_9} s"
    );
}

/// `e` reached over its stretched horizon without a contact or a saturated step.
fn reached_within_limits(e: &Episode) {
    assert_eq!(e.outcome, Outcome::Reached, "{:?}", e.outcome);
    let to = e.stretch.stretched_to.expect("stretched");
    assert_eq!(e.scenario.duration, to);
    assert!(to >= e.stretch.least_duration.expect("a least duration"));
    assert_eq!(e.contact_steps, 0);
    assert!(
        e.limit_steps.iter().all(|l| l.saturated == 0),
        "{:?}",
        e.limit_steps
    );
}

/// Scene 4, stretched: its least duration within 2 ms of IPOPT's shortest feasible
/// horizon and above the one IPOPT finds infeasible, and the run reaches within its
/// limits.
#[test]
fn scene_4_least_duration_is_ipopts_and_its_stretched_run_keeps_the_limits() {
    let mut s = scene("fuzz-limits-1-4.toml");
    s.stretch = true;
    let e = run(&s).expect("ran");
    let least = e.stretch.least_duration.expect("a least duration");
    let (ipopt, infeasible) = IPOPT_LEAST_4;
    assert!(
        (least - ipopt).abs() <= TOLERANCE + 1e-9 && least > infeasible,
        "least duration {least} s against IPOPT's {ipopt} s"
    );
    reached_within_limits(&e);
}

/// Scene 11 of `fuzz --limits --seed 1` from the generator, stretched, reaches within
/// its limits.
#[test]
fn a_seeded_stretched_scene_keeps_its_limits() {
    let text = limits::scene(1, 11).scene.text;
    let mut s = Scenario::from_toml("fuzz-limits-1-11.toml", &text).expect("a valid scene");
    s.stretch = true;
    reached_within_limits(&run(&s).expect("ran"));
}
