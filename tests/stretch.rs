//! The least duration of a plan that breaks a torque limit (bisection over `T`,
//! `trajred::run::least_duration`) against a brute-force scan over `T` in 1 ms steps,
//! and the run stretched to it (`stretch = true`).

use trajred::run::{
    breach, feasible, feasible_from, least_duration, least_duration_planned, plan_peak_torque,
    prepare, run, stretch_duration, BlockReason, Breach, Outcome, Prepared,
};
use trajred::scenario::Scenario;

/// A short via-free scene: 10 cm to the right in `t` s, gravity `g`, with `links` as
/// the `[[robot.links]]` tables' extra lines.
fn short(t: f64, g: f64, links: [&str; 2]) -> Scenario {
    let text = format!(
        "name = \"short\"\nduration_s = {t}\ndt_s = 0.001\ngravity_mps2 = {g}\n\
         [[robot.links]]\n{}\n[[robot.links]]\n{}\n\
         [start]\nq_rad = [0.7853981633974483, 1.5707963267948966]\n\
         [target]\noffset_m = [0.1, 0.0]\n",
        links[0], links[1]
    );
    Scenario::from_toml("short.toml", &text).expect("a valid scene")
}

/// The plan's per-joint peak |Γ| of `s` without limits, in N·m.
fn unlimited_peaks(s: &Scenario) -> [f64; 2] {
    let p = prepare(s).expect("prepared");
    plan_peak_torque(p.controller.planner(), p.controller.estimate(), s.gravity)
}

/// `s` with torque limits at `fraction` of its unlimited plan's peaks.
fn limited(t: f64, g: f64, fraction: f64) -> Scenario {
    let peaks = unlimited_peaks(&short(t, g, ["", ""]));
    let line = |i: usize| format!("torque_limit_nm = {}", fraction * peaks[i]);
    short(t, g, [&line(0), &line(1)])
}

/// The first horizon, in samples, of `from..=last` (1 ms steps) that is feasible
/// (`margin`: with half the plan's margin), each warm-started from `seed`'s plan or,
/// when that finds none, from the least-norm plan (as the bisection judges).
fn scan(s: &Scenario, from: usize, last: usize, margin: bool, seed: &Prepared) -> Option<usize> {
    let judged = |n: usize, seed: Option<&Prepared>| {
        feasible_from(s, n, margin, seed)
            .expect("prepared")
            .is_some()
    };
    (from..=last).find(|&n| judged(n, Some(seed)) || judged(n, None))
}

/// The bisection finds the first feasible horizon of a scan in 1 ms steps over the
/// 8 ms below it, each horizon warm-started from the least duration's plan as the
/// bisection's are (and `T` itself is infeasible, cold and warm), on two short scenes
/// with torque limits at 50 % and 30 % of their unlimited plan's peaks, and reports the
/// plans it built.
#[test]
fn the_bisection_finds_the_first_feasible_horizon_of_a_scan() {
    for (t, fraction) in [(0.3, 0.5), (0.2, 0.3)] {
        let s = limited(t, 0.0, fraction);
        let p = prepare(&s).expect("prepared");
        assert!(
            matches!(breach(&p), Some(Breach::Plan { .. })),
            "T = {t}: the plan at T breaks a limit"
        );
        assert!(!feasible(&s, s.samples).expect("prepared"));
        let (least, plan) = least_duration_planned(&s).expect("searched");
        let plan = plan.expect("a plan over the least duration");
        assert_eq!(least, least_duration(&s).expect("searched"));
        let n = least.samples;
        assert!(n > s.samples + 8, "T = {t}: {least:?}");
        // The bracket's tries, and up to two plans per bisected horizon (warm, cold).
        assert!(least.plans <= 4 + 2 * 20, "{least:?}");
        assert_eq!(
            scan(&s, n - 8, n, false, &plan),
            Some(n),
            "T = {t}: {least:?}"
        );
        let at_t = feasible_from(&s, s.samples, false, Some(&plan)).expect("prepared");
        assert!(
            at_t.is_none(),
            "T = {t}: T itself is infeasible warm-started too"
        );
        assert_eq!(least.seconds, Some(n as f64 / 1000.0));
        println!(
            "T = {t} s, limits at {fraction}: least {n} ms, {} plans",
            least.plans
        );
    }
}

/// With `stretch`, a run whose plan breaks its torque limits reaches over the shortest
/// horizon whose plan keeps half its margin (at or above the least duration, and the
/// first such horizon of a scan from there), without saturating a motor and without
/// contact.
#[test]
fn a_stretched_run_reaches_within_its_limits() {
    let mut s = limited(0.3, 0.0, 0.5);
    let (least, least_plan) = least_duration_planned(&s).expect("searched");
    let (to, plan) = stretch_duration(&s, &least, least_plan.as_ref()).expect("searched");
    let (n, plan) = (to.samples, plan.expect("a stretched plan"));
    assert!(n >= least.samples, "{least:?} {to:?}");
    if n > least.samples {
        assert_eq!(scan(&s, n - 1, n, true, &plan), Some(n), "{to:?}");
    }
    s.stretch = true;
    let e = run(&s).expect("ran");
    assert_eq!(e.stretch.stretched_to, to.seconds);
    assert_eq!(e.stretch.least_duration, least.seconds);
    // The searches' plans and the one that judges `T` again from the least's plan.
    assert_eq!(e.stretch.plans, least.plans + 1 + to.plans);
    assert_eq!(e.scenario.duration, to.seconds.unwrap());
    assert_eq!(e.outcome, Outcome::Reached, "{e:?}");
    assert_eq!(e.contact_steps, 0);
    assert!(
        e.limit_steps.iter().all(|l| l.saturated == 0),
        "{:?}",
        e.limit_steps
    );
}

/// Without `stretch` the same run keeps its horizon: no plan within the limits exists
/// over it, so it is `blocked` by `torque limit` before moving, and the block says the
/// least duration (searched for the block, not used).
#[test]
fn without_stretch_the_horizon_is_kept_and_the_block_says_the_least_duration() {
    let s = limited(0.3, 0.0, 0.5);
    let e = run(&s).expect("ran");
    assert_eq!(e.scenario.duration, 0.3);
    assert_eq!(e.stretch.stretched_to, None);
    let b = e.blocked.as_ref().expect("blocked");
    assert_eq!(b.reason.name(), "torque limit", "{b:?}");
    let least = e.stretch.least_duration.expect("a least duration");
    assert!(least > 0.3 && least <= 0.3 * 16.0, "{least}");
}

/// A torque limit below the holding torque at the target blocks for every horizon: no
/// least duration is searched, and it stays `null`.
#[test]
fn a_holding_torque_block_keeps_a_null_least_duration() {
    let mut s = short(0.3, 9.81, ["torque_limit_nm = 0.5", ""]);
    s.stretch = true;
    let p = prepare(&s).expect("prepared");
    assert_eq!(breach(&p), Some(Breach::Fixed));
    let e = run(&s).expect("ran");
    let b = e.blocked.expect("blocked");
    assert!(matches!(b.reason, BlockReason::TorqueLimit { .. }), "{b:?}");
    assert_eq!((e.stretch.least_duration, e.stretch.plans), (None, 0));
}
