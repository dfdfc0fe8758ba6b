//! The safety filter of n-link arms on joint torques
//! ([`trajred::control::safety::ChainSafetyFilter`], [chains](../docs/chains.md)): the
//! straight-line plan of `elbow` without a joint task runs link 2/3 into the ball, and
//! with the filter it does not (0 contacts, whole-arm clearance from `q` ≥ the safety
//! distance less a stated tolerance); seeded random 3- to 6-link scenes with balls
//! across the links' straight-plan path, gravity on and off and ±20 % model error have
//! no contact with the filter; a clear scene's torques pass through bit for bit; the
//! CLI's `--no-filter` turns it off for n-link runs.

use trajred::control::chain::JointTask;
use trajred::control::safety::ChainSafetyFilter;
use trajred::model::chain::{Chain, JointVector};
use trajred::run::{chain_controller, chain_filter, run_chain_with, ChainEpisode};
use trajred::scenario::{ChainRun, CHAIN_BUILT_IN};

use crate::common;
use common::{bin, clearance_from_q, scratch};

/// How far below the safety distance the clearance recomputed from the rows' `q` may go,
/// in m: the barrier holds the controller's *model* of the clearance's acceleration, and
/// the true arm (model error, the held torque over the sample, the engine's contact
/// margin) may differ from it by a fraction of a millimetre.
const TOLERANCE: f64 = 0.5e-3;

/// The straight-line (least-norm) plan of `s`, run by the library with the planner
/// bypassed, with the filter on or off.
fn straight(s: &ChainRun, filter: bool) -> ChainEpisode {
    let mut s = s.clone();
    s.controller.safety.enabled = filter;
    run_chain_with(&s, chain_controller(&s).unwrap()).unwrap()
}

fn elbow_without_joint_task() -> ChainRun {
    let mut s = ChainRun::built_in("elbow").unwrap().unwrap();
    s.joint_task.task = JointTask::None;
    s
}

#[test]
fn the_filter_keeps_elbows_straight_plan_off_the_ball() {
    let s = elbow_without_joint_task();
    let d_s = s.controller.safety.distance;
    let off = straight(&s, false);
    let on = straight(&s, true);
    let (from_q_off, from_q_on) = (clearance_from_q(&off), clearance_from_q(&on));
    println!(
        "without the filter: {} contact steps, {:.2} mm; with it: {} contact steps, {:.3} mm \
         (from q), {} filter steps, {} infeasible, {}, error {:.3} mm",
        off.contact_steps,
        1e3 * from_q_off,
        on.contact_steps,
        1e3 * from_q_on,
        on.filter_steps,
        on.filter_infeasible_steps,
        on.outcome.name(),
        1e3 * on.final_error
    );
    assert!(
        off.contact_steps > 0 && from_q_off < 0.0,
        "the test can fail"
    );
    assert_eq!((off.filter_steps, off.filter_infeasible_steps), (0, 0));
    assert_eq!(on.contact_steps, 0);
    assert!(from_q_on >= d_s - TOLERANCE, "{from_q_on} m");
    assert!(on.filter_steps > 0);
    // The CSV says where it acted.
    assert_eq!(
        on.rows.iter().filter(|r| r.filter_active).count(),
        on.filter_steps
    );
}

/// A ball across the path of a link of the straight plan's predicted arm: centred on a
/// point of link `i` (a random one) at a random sample of the middle of the motion, so
/// the plan runs that link into it, but clear by 2 cm of the arm at the start and at the
/// predicted end. `None` when 50 draws found none.
fn ball_across(rng: &mut common::Rng, s: &ChainRun) -> Option<String> {
    let c = chain_controller(s).ok()?;
    let path = c.predicted_motion(&s.arm.start_q);
    let chain = s.arm.chain;
    let (start, end) = (s.arm.start_q, *path.last()?);
    for _ in 0..50 {
        let j = (path.len() as f64 * rng.uniform(0.3, 0.7)) as usize;
        let i = rng.below(chain.n());
        let (a, b) = chain.link_segment(i, &path[j]);
        let p = a + rng.uniform(0.3, 1.0) * (b - a);
        let r = rng.uniform(0.02, 0.05);
        let text = format!(
            "\n[[obstacles]]\nshape = \"ball\"\ncenter_m = [{}, {}]\nradius_m = {r}\n",
            p.x, p.y
        );
        let ball = trajred::geometry::obstacle::Obstacle::Ball {
            center: p,
            radius: r,
        };
        let g = trajred::geometry::chain::ChainClearance::new(&chain, &[ball]).ok()?;
        if g.min_distance(&start) >= 0.02 && g.min_distance(&end) >= 0.02 {
            return Some(text);
        }
    }
    None
}

/// One row of the random-scene table.
struct SceneResult {
    links: usize,
    gravity: f64,
    scales: (f64, f64),
    task: &'static str,
    off: ChainEpisode,
    on: ChainEpisode,
}

/// The seeded random scenes: `count` per link count 3..=6.
fn random_scenes(seed: u64, count: usize) -> Vec<SceneResult> {
    let mut rng = common::Rng::new(seed);
    let scales = [(1.0, 1.0), (0.8, 0.8), (0.8, 1.2), (1.2, 0.8), (1.2, 1.2)];
    let tasks = [JointTask::None, JointTask::Posture, JointTask::Clearance];
    let mut out = Vec::new();
    for n in 3..=6 {
        for k in 0..count {
            let text = crate::chain_run::random_scene(&mut rng, n, k % 2 == 1);
            let mut s = ChainRun::from_toml("random.toml", &text).unwrap();
            s.joint_task.task = tasks[k % tasks.len()];
            let Some(ball) = ball_across(&mut rng, &s) else {
                continue;
            };
            let full = format!("{text}{ball}");
            let mut s =
                ChainRun::from_toml("random.toml", &full).unwrap_or_else(|e| panic!("{e}\n{full}"));
            s.joint_task.task = tasks[k % tasks.len()];
            (s.mass_scale, s.inertia_scale) = scales[(n + k) % scales.len()];
            out.push(SceneResult {
                links: n,
                gravity: s.arm.gravity,
                scales: (s.mass_scale, s.inertia_scale),
                task: s.joint_task.task.name(),
                off: straight(&s, false),
                on: straight(&s, true),
            });
        }
    }
    out
}

#[test]
fn random_n_link_scenes_with_balls_across_the_straight_path_have_no_contact_with_the_filter() {
    let results = random_scenes(1919, 6);
    println!(
        "{:>5} {:>5} {:>9} {:<9} {:>9} {:>9} {:>11} {:>11} {:>7} {:>10} {:<8}",
        "links",
        "g",
        "M, I",
        "task",
        "contact",
        "contact",
        "clear mm",
        "clear mm",
        "filter",
        "infeasible",
        "outcome"
    );
    println!(
        "{:>5} {:>5} {:>9} {:<9} {:>9} {:>9} {:>11} {:>11} {:>7} {:>10} {:<8}",
        "", "", "", "", "off", "on", "off", "on", "steps", "steps", "on"
    );
    let mut touched_without = 0;
    for r in &results {
        let (c_off, c_on) = (clearance_from_q(&r.off), clearance_from_q(&r.on));
        touched_without += usize::from(r.off.contact_steps > 0);
        println!(
            "{:>5} {:>5.2} {:>9} {:<9} {:>9} {:>9} {:>11.3} {:>11.3} {:>7} {:>10} {:<8}",
            r.links,
            r.gravity,
            format!("{}, {}", r.scales.0, r.scales.1),
            r.task,
            r.off.contact_steps,
            r.on.contact_steps,
            1e3 * c_off,
            1e3 * c_on,
            r.on.filter_steps,
            r.on.filter_infeasible_steps,
            r.on.outcome.name()
        );
    }
    let least = results
        .iter()
        .map(|r| clearance_from_q(&r.on))
        .fold(f64::INFINITY, f64::min);
    println!(
        "{} scenes; without the filter {touched_without} touch; with it 0 contacts, least \
         clearance {:.3} mm",
        results.len(),
        1e3 * least
    );
    assert!(results.len() >= 20, "{} scenes", results.len());
    assert!(
        touched_without >= results.len() / 2,
        "the scenes test the filter"
    );
    for (k, r) in results.iter().enumerate() {
        assert_eq!(r.on.contact_steps, 0, "scene {k} ({} links)", r.links);
        let d_s = r.on.scenario.controller.safety.distance;
        assert!(clearance_from_q(&r.on) >= d_s - TOLERANCE, "scene {k}");
    }
}

#[test]
fn a_clear_scene_gives_the_same_torques_bit_for_bit_with_and_without_the_filter() {
    // `elbow` with its clearance joint task passes the ball 18 mm away.
    let s = ChainRun::built_in("elbow").unwrap().unwrap();
    let (on, off) = (straight(&s, true), straight(&s, false));
    assert_eq!(on.filter_steps, 0);
    assert_eq!(on.rows.len(), off.rows.len());
    for (a, b) in on.rows.iter().zip(&off.rows) {
        assert!(a
            .tau
            .iter()
            .zip(b.tau.iter())
            .all(|(x, y)| x.to_bits() == y.to_bits()));
        assert_eq!(a.q, b.q);
    }
    // And the filter did look: every pair had its sampled-data half-space.
    let mut filter: ChainSafetyFilter = chain_filter(&s).unwrap();
    let r = &on.rows[100];
    let (tau, report) = filter.filter(&r.q, &r.qd, &r.tau);
    assert_eq!(report.constraints, s.arm.chain.n());
    assert!(
        !report.active
            && tau
                .iter()
                .zip(r.tau.iter())
                .all(|(x, y)| x.to_bits() == y.to_bits())
    );
    // Without obstacles there is nothing to look at.
    let mut free = chain_filter(&ChainRun::built_in("three_link").unwrap().unwrap()).unwrap();
    let t = Chain::joint_vector(&[1.0, -2.0, 3.0]);
    assert_eq!(
        free.filter(&JointVector::zeros(), &JointVector::zeros(), &t)
            .0,
        t
    );
}

#[test]
fn no_filter_turns_it_off_for_n_link_runs() {
    let text = CHAIN_BUILT_IN
        .iter()
        .find(|(n, _)| *n == "elbow")
        .unwrap()
        .1;
    let dir = scratch("chain-no-filter");
    let file = dir.join("elbow.toml");
    std::fs::write(&file, text).unwrap();
    let out = bin()
        .arg("run")
        .arg(&file)
        .arg("--no-filter")
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    let summary = std::fs::read_to_string(dir.join("out/summary.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&summary).unwrap();
    let e = &v["scenarios"][0];
    assert_eq!(e["safety_filter"], false);
    assert_eq!(e["filter_interventions"], 0);
    assert_eq!(e["filter_infeasible_steps"], 0);
    let csv = std::fs::read_to_string(dir.join("out/elbow.csv")).unwrap();
    assert!(csv
        .lines()
        .next()
        .unwrap()
        .ends_with(",contact,filter_active,filter_dtau"));
}

#[test]
fn with_no_torque_meeting_every_half_space_the_least_worst_is_taken_and_counted() {
    // `elbow` at its start, its links swung towards the ball at 3 rad/s along the
    // closest pair's gradient, with a joint-acceleration bound of 1 rad/s²: no bounded
    // command can stop the arm in time. The filter relaxes every (C4) by the least
    // common amount the bound allows, and takes the least change among those.
    let mut s = ChainRun::built_in("elbow").unwrap().unwrap();
    s.controller.safety.joint_accel_max = 1.0;
    let q = s.arm.start_q;
    let g = trajred::geometry::chain::ChainClearance::new(&s.estimate(), &s.obstacles).unwrap();
    let mut closest = None;
    g.for_each_pair_within(&q, 1e3, |p| {
        if closest.is_none_or(|(d, _)| p.distance < d) {
            closest = Some((p.distance, g.gradient(p, &q)));
        }
    });
    let (_, grad) = closest.unwrap();
    let qd = -3.0 * grad / grad.norm();
    let mut filter = chain_filter(&s).unwrap();
    let gravity = s.arm.gravity;
    let model = s.estimate();
    // Full speed ahead: the torque of zero joint acceleration.
    let tau = model.inverse_dynamics(&q, &qd, &JointVector::zeros(), gravity);
    let (out, report) = filter.filter(&q, &qd, &tau);
    assert!(report.active && report.infeasible, "{report:?}");
    let qdd = model.forward_dynamics(&q, &qd, &out, gravity);
    println!("least-worst q̈ = {:?} rad/s²", &qdd.as_slice()[..3]);
    assert!(qdd.iter().all(|x| x.abs() <= 1.0 + 1e-9), "the bound holds");
    // Least-worst: no corner of the bound's box (where a linear worst case is least)
    // leaves a smaller worst violation of the sampled-data half-spaces (C4), which come
    // first in the list, one per pair.
    let sampled: Vec<_> = filter
        .constraints()
        .take(s.arm.chain.n())
        .copied()
        .collect();
    let worst = |x: &JointVector| sampled.iter().map(|c| -c.slack(x)).fold(0.0, f64::max);
    for corner in 0..8 {
        let sign = |k: usize| if corner >> k & 1 == 1 { 1.0 } else { -1.0 };
        let c = Chain::joint_vector(&[sign(0), sign(1), sign(2)]);
        assert!(worst(&qdd) <= worst(&c) * (1.0 + 1e-6), "corner {corner}");
    }
    // And the pair that is worst off opens as fast as the bound lets it.
    let tightest = sampled
        .iter()
        .max_by(|a, b| (-a.slack(&qdd)).total_cmp(&-b.slack(&qdd)))
        .unwrap();
    assert!(tightest.a.dot(&qdd) >= tightest.a.abs().sum() * (1.0 - 1e-3));
}
