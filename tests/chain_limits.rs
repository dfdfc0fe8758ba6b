//! Torque, joint and speed limits and `stretch` for arms of more than two links
//! (issues 17 and 19): the chain engine's motors saturate at their limits and its end
//! stops hold; a start outside its stops is a bad input; on a seeded set of limited
//! 3–5-link scenes every run that is not blocked keeps its limits (no saturated sample,
//! no contact, ≥ 1 mm, the plan's predicted torque inside its limits); a torque-limit
//! block's least duration is a brute-force scan's first feasible horizon to 1 ms; a
//! stretched run reaches within its limits; a joint-limit block has no least duration.

use trajred::model::chain::Chain;
use trajred::report::fuzz::chain_limits::run_scene;
use trajred::run::{
    chain_feasible, chain_least_duration, planned_limits, prepare_chain, run_chain, BlockReason,
    Outcome, CHAIN_LIMIT_MARGIN,
};
use trajred::scenario::ChainRun;
use trajred::sim::engine::ChainEngine;

use crate::common;
use common::{bin, scratch};

fn three_link_text() -> &'static str {
    trajred::scenario::CHAIN_BUILT_IN[0].1
}

/// `three_link` with `lines` added to its first link's table (and `head` before it).
fn three_link_with(head: &str, lines: &str) -> ChainRun {
    let text = format!("{head}\n{}", with_first_link(lines));
    ChainRun::from_toml("three_link.toml", &text).unwrap()
}

/// `three_link`'s text with `lines` added to its first link's table.
fn with_first_link(lines: &str) -> String {
    three_link_text().replacen(
        "[[robot.links]]\n",
        &format!("[[robot.links]]\n{lines}\n"),
        1,
    )
}

#[test]
fn the_chain_engine_saturates_at_the_torque_limit() {
    let s = ChainRun::built_in("three_link").unwrap().unwrap();
    let (chain, q0) = (s.arm.chain, s.arm.start_q);
    let limited = |t: &[Option<f64>]| {
        ChainEngine::new(&chain, &q0, 1e-3, 9.81)
            .unwrap()
            .with_limits(t, &[None; 3])
            .unwrap()
    };
    let mut a = limited(&[Some(0.5), None, Some(0.01)]);
    let mut b = limited(&[None; 3]);
    let tau = Chain::joint_vector(&[-2.0, 0.1, 0.03]);
    let clamped = Chain::joint_vector(&[-0.5, 0.1, 0.01]);
    for _ in 0..20 {
        a.step(&tau);
        b.step(&clamped);
        assert_eq!(a.last_applied_torque(), clamped);
        assert_eq!(b.last_applied_torque(), clamped);
    }
    assert_eq!(a.state(), b.state(), "the saturated command is what acts");
}

#[test]
fn an_end_stop_holds_a_driven_joint() {
    let s = ChainRun::built_in("three_link").unwrap().unwrap();
    let (chain, q0) = (s.arm.chain, s.arm.start_q);
    let stops = [None, None, Some([-0.3, 0.3])];
    let engine = |stops: &[Option<[f64; 2]>]| {
        ChainEngine::new(&chain, &q0, 1e-3, 0.0)
            .unwrap()
            .with_limits(&[None; 3], stops)
            .unwrap()
    };
    let (mut held, mut free) = (engine(&stops), engine(&[None; 3]));
    let tau = Chain::joint_vector(&[0.0, 0.0, 0.2]);
    let (mut most_held, mut most_free) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
    for _ in 0..1000 {
        held.step(&tau);
        free.step(&tau);
        most_held = most_held.max(held.state().0[2]);
        most_free = most_free.max(free.state().0[2]);
    }
    assert!(most_free > 1.0, "the free joint turns on: {most_free} rad");
    assert!(most_held < 0.35, "the stop holds it: {most_held} rad");
    assert!(
        (held.state().0[2] - 0.3).abs() < 0.02,
        "{:?}",
        held.state().0
    );
}

#[test]
fn a_chain_start_outside_its_stops_exits_2() {
    let text = three_link_text().replace(
        "mass_kg = 0.17\ninertia_kgm2 = 0.00235\n",
        "mass_kg = 0.17\ninertia_kgm2 = 0.00235\njoint_limits_rad = [-0.5, 0.5]\n",
    );
    assert_ne!(text, three_link_text());
    let dir = scratch("chain_limits_start");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("outside.toml");
    std::fs::write(&file, &text).unwrap();
    let out = bin()
        .arg("run")
        .arg(&file)
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.lines().count() == 1 && err.contains("start.q_rad") && err.contains("joint 2"),
        "{err}"
    );
    assert!(!dir.join("out").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn limited_random_scenes_run_within_their_limits() {
    let mut limited = 0;
    for (links, index) in [(3, 0), (3, 1), (4, 0), (4, 2), (5, 0), (5, 1)] {
        let r = run_scene(links, 5, index, false);
        let name = format!("{links} links, scene {index}: {}", r.run.run.reason);
        assert!(r.run.run.started(), "{name}");
        if r.limits.iter().all(Option::is_none) {
            continue;
        }
        limited += 1;
        assert_eq!(r.run.run.contact_steps, 0, "{name}");
        if r.run.run.outcome == trajred::report::sweep::SweepOutcome::Run(Outcome::Blocked) {
            continue;
        }
        assert_eq!(r.saturated_steps, 0, "{name}");
        assert!(r.run.run.min_clearance >= 1e-3, "{name}");
        for (peak, limit) in r.plan_peaks.iter().zip(&r.limits) {
            if let Some(l) = limit {
                assert!(
                    *peak <= (1.0 - CHAIN_LIMIT_MARGIN) * l,
                    "{name}: {peak} > {l}"
                );
            }
        }
    }
    assert!(limited >= 4, "{limited} scenes limited");
}

/// The first horizon (in samples, from `s.samples` up) whose plan keeps the limits: a
/// scan by 10 ms, then by 1 ms below the first feasible one found.
fn scanned(s: &ChainRun, up_to: usize) -> Option<usize> {
    let feasible = |k: usize| chain_feasible(s, k).unwrap().is_some();
    let coarse = (s.samples..=up_to).step_by(10).find(|&k| feasible(k))?;
    let from = coarse.saturating_sub(9).max(s.samples);
    (from..=coarse).find(|&k| feasible(k))
}

#[test]
fn least_durations_are_a_brute_force_scans_first_feasible_horizon() {
    let gravity = "gravity_mps2 = 9.81".to_string();
    let scenes = [three_link_with("", "torque_limit_nm = 1.0"), {
        let text = three_link_text()
            .replace("gravity_mps2 = 0.0", &gravity)
            .replacen(
                "inertia_kgm2 = 0.0141\n",
                "inertia_kgm2 = 0.0141\ntorque_limit_nm = 4.5\n",
                1,
            );
        ChainRun::from_toml("gravity.toml", &text).unwrap()
    }];
    for s in &scenes {
        let ((_, c, _), used) = prepare_chain(s).unwrap();
        let f = planned_limits(s, &c);
        assert!(
            matches!(
                used.blocked,
                Some(BlockReason::TorqueLimit { in_plan: true, .. })
            ),
            "{:?} (peaks {:?})",
            used.blocked,
            f.peak_torque
        );
        let (least, _) = chain_least_duration(s).unwrap();
        let least_samples = least.samples;
        assert!(least_samples > s.samples, "{least:?}");
        let scan = scanned(s, least_samples + 40).expect("a feasible horizon");
        assert!(
            scan.abs_diff(least_samples) <= 1,
            "bisection {least_samples} vs scan {scan} samples"
        );
        assert_eq!(least.seconds, Some(least_samples as f64 * s.arm.dt));
    }
}

#[test]
fn a_stretched_run_reaches_within_its_limits_and_scales_its_via_points() {
    let start = ChainRun::built_in("three_link").unwrap().unwrap();
    let p = start.start_position();
    let via = format!(
        "[[via]]\ntime_s = 0.3\nposition_m = [{}, {}]\n",
        p.x + 0.125,
        p.y + 0.03
    );
    let text = format!(
        "stretch = true\n{}\n{via}",
        with_first_link("torque_limit_nm = 1.0")
    );
    let s = ChainRun::from_toml("stretch.toml", &text).unwrap();
    assert!(s.stretch);
    let e = run_chain(&s).unwrap();
    let stretched = e.limits.stretch.stretched_to.expect("stretched");
    assert_eq!(e.outcome, Outcome::Reached, "{:?}", e.limits);
    assert_eq!(e.limits.stretch.least_duration, Some(stretched));
    assert!(stretched > s.duration);
    assert_eq!(e.scenario.duration, stretched);
    assert!(
        e.limits.steps.iter().all(|l| l.saturated == 0),
        "{:?}",
        e.limits.steps
    );
    let ratio = e.scenario.samples as f64 / s.samples as f64;
    let want = (0.3 / s.arm.dt * ratio).round() * s.arm.dt;
    assert!(
        (e.scenario.vias[0].time - want).abs() < 1e-9,
        "{:?}",
        e.scenario.vias
    );
    assert!(e.vias.iter().all(|v| v.met), "{:?}", e.vias);
    // Without stretch the run is blocked, the least duration said.
    let mut plain = s.clone();
    plain.stretch = false;
    let b = run_chain(&plain).unwrap();
    assert_eq!(b.outcome, Outcome::Blocked);
    assert_eq!(b.limits.stretch.least_duration, Some(stretched));
    assert_eq!(b.limits.stretch.stretched_to, None);
}

#[test]
fn a_joint_limit_block_has_no_least_duration() {
    let q: Vec<f64> = (0..3)
        .map(|i| {
            ChainRun::built_in("three_link")
                .unwrap()
                .unwrap()
                .arm
                .start_q[i]
        })
        .collect();
    let mut text = three_link_text().to_string();
    let mut at = 0;
    for qi in &q {
        let table = "[[robot.links]]\n";
        at += text[at..].find(table).unwrap() + table.len();
        let line = format!("joint_limits_rad = [{}, {}]\n", qi - 0.03, qi + 0.03);
        text.insert_str(at, &line);
        at += line.len();
    }
    let s = ChainRun::from_toml("stops.toml", &text).unwrap();
    let e = run_chain(&s).unwrap();
    assert_eq!(e.outcome, Outcome::Blocked);
    assert!(
        matches!(e.limits.blocked, Some(BlockReason::JointLimit { .. })),
        "{:?}",
        e.limits.blocked
    );
    assert_eq!(e.limits.stretch.least_duration, None);
    assert_eq!(e.contact_steps, 0);
}

#[test]
fn without_limit_keys_an_n_link_run_adds_no_output() {
    let s = ChainRun::built_in("three_link").unwrap().unwrap();
    let e = run_chain(&s).unwrap();
    assert_eq!(
        (&e.limits.blocked, e.limits.plan_peak_torque.len()),
        (&None, 0)
    );
    let csv = trajred::report::output::chain::csv(&e);
    assert!(!csv.lines().next().unwrap().contains("applied"));
    let j = trajred::report::output::chain::episode(&e, "x.csv");
    assert!(j.get("saturated_steps").is_none() && j.get("least_duration_s").is_none());
    let limited = three_link_with("", "torque_limit_nm = 5.0");
    let e = run_chain(&limited).unwrap();
    assert_eq!(e.outcome, Outcome::Reached);
    let j = trajred::report::output::chain::episode(&e, "x.csv");
    assert_eq!(j["saturated_steps"], serde_json::json!([0, 0, 0]));
    assert_eq!(j["plan_peak_torque_nm"].as_array().map(Vec::len), Some(3));
    let head = trajred::report::output::chain::csv(&e);
    let head = head.lines().next().unwrap();
    assert!(
        head.ends_with("filter_dtau,tau1_applied,tau2_applied,tau3_applied"),
        "{head}"
    );
}

#[test]
fn the_filter_chooses_within_the_torque_limits() {
    use trajred::control::chain::JointTask;
    // `elbow`'s straight plan without a joint task runs into the ball: the filter acts.
    let mut s = ChainRun::built_in("elbow").unwrap().unwrap();
    s.joint_task.task = JointTask::None;
    let controller = trajred::run::chain_controller(&s).unwrap();
    let run = |s: &ChainRun| {
        let mut filter = trajred::run::chain_filter(s).unwrap();
        let (mut q, mut qd) = (s.arm.start_q, trajred::model::chain::JointVector::zeros());
        let mut out = Vec::new();
        for j in 0..=s.samples {
            let cmd = controller.step(j, &q, &qd).unwrap();
            let (tau, report) = filter.filter(&q, &qd, &cmd.torque);
            out.push((tau, report));
            let qdd = s.arm.chain.forward_dynamics(&q, &qd, &tau, s.arm.gravity);
            qd += s.arm.dt * qdd;
            q += s.arm.dt * qd;
        }
        out
    };
    let free = run(&s);
    let peak: Vec<f64> = (0..3)
        .map(|i| free.iter().map(|(t, _)| t[i].abs()).fold(0.0, f64::max))
        .collect();
    let filtered_peak: Vec<f64> = (0..3)
        .map(|i| {
            free.iter()
                .filter(|(_, r)| r.active)
                .map(|(t, _)| t[i].abs())
                .fold(0.0, f64::max)
        })
        .collect();
    // Limits below what the unlimited filter asked of each joint.
    s.arm.torque_limits = filtered_peak.iter().map(|p| Some(0.8 * p)).collect();
    let limited = run(&s);
    let (mut acted, mut within) = (0, 0);
    for (tau, r) in &limited {
        if r.active && !r.infeasible {
            acted += 1;
            for i in 0..3 {
                let l = s.arm.torque_limits[i].unwrap();
                assert!(
                    tau[i].abs() <= l * (1.0 + 1e-9),
                    "{tau:?} vs {l} ({peak:?})"
                );
            }
            within += 1;
        }
    }
    assert!(acted > 20 && within == acted, "{acted} filtered samples");
}

#[test]
fn the_planner_keeps_a_joint_inside_tight_stops_through_the_null_space() {
    // `three_link`'s least-norm plan turns joint 3 by about 0.2 rad; stops of ±20 mrad
    // are kept by the planner's stop term and the joint task's push back from them.
    let text = three_link_text();
    let third = text.rfind("[[robot.links]]\n").unwrap() + "[[robot.links]]\n".len();
    let mut text = text.to_string();
    text.insert_str(third, "joint_limits_rad = [-0.02, 0.02]\n");
    let s = ChainRun::from_toml("stops.toml", &text).unwrap();
    assert_eq!(s.joint_task.stops[2], Some([-0.02, 0.02]));
    let e = run_chain(&s).unwrap();
    assert_eq!(e.outcome, Outcome::Reached, "{:?}", e.limits.blocked);
    assert_eq!(e.planning.kind, trajred::run::ChainPlanKind::Planned);
    assert_eq!(e.limits.steps[2].joint_limit, 0);
    let (lo, hi) = e
        .rows
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), r| {
            (lo.min(r.q[2]), hi.max(r.q[2]))
        });
    assert!(lo > -0.02 && hi < 0.02, "q3 in [{lo}, {hi}] rad");
    let free = run_chain(&ChainRun::built_in("three_link").unwrap().unwrap()).unwrap();
    let most = free.rows.iter().map(|r| r.q[2].abs()).fold(0.0, f64::max);
    assert!(most > 0.1, "without stops joint 3 turns by {most} rad");
}

#[test]
fn a_speed_limit_blocks_with_a_least_duration_and_stretch_keeps_it() {
    // `three_link`'s plan turns joint 1 at up to 0.19 rad/s over 0.6 s.
    let mut s = three_link_with("", "velocity_limit_radps = 0.15");
    let e = run_chain(&s).unwrap();
    assert_eq!(e.outcome, Outcome::Blocked);
    assert!(
        matches!(
            e.limits.blocked,
            Some(BlockReason::SpeedLimit { joint: 0, .. })
        ),
        "{:?}",
        e.limits.blocked
    );
    let least = e.limits.stretch.least_duration.expect("a least duration");
    assert!(least > s.duration && least < 2.0 * s.duration, "{least} s");
    s.stretch = true;
    let e = run_chain(&s).unwrap();
    assert_eq!(e.outcome, Outcome::Reached);
    assert_eq!(e.limits.stretch.stretched_to, Some(least));
    let fastest = e.rows.iter().map(|r| r.qd[0].abs()).fold(0.0, f64::max);
    assert!(fastest <= 0.15, "{fastest} rad/s");
    assert_eq!(e.limits.steps[0].speed_limit, 0);
}

/// Scene 25 of `fuzz --links 3 --limits --seed 1`, stretched, reaches without a
/// saturated sample: its least duration's plan ends near a singular pose, where the
/// run's torque on joint 1 ran to 29.9 N·m against a predicted 22.6 (limit 23.7) and it
/// missed, before a stretched plan was checked in a rollout on the controller's own
/// model (`trajred::run::chain_saturates`) and the horizon grown until it keeps the
/// limits there.
#[test]
fn a_stretched_run_whose_prediction_falls_short_is_checked_in_a_rollout() {
    let r = run_scene(3, 1, 25, true);
    let name = format!("scene 25: {}", r.run.run.reason);
    assert_eq!(
        r.run.run.outcome,
        trajred::report::sweep::SweepOutcome::Run(Outcome::Reached),
        "{name}"
    );
    assert_eq!(r.saturated_steps, 0, "{name}");
    assert_eq!(r.run.run.contact_steps, 0, "{name}");
}
