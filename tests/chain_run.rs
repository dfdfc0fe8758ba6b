//! `trajred run` for arms of more than two links (issue 19): the built-in `three_link`
//! reaches its target, the CSV's end effector (the engine's link poses) equals the
//! forward kinematics of its joint angles, the end effector tracks its plan with a
//! perfect model whatever the joint task, and the null-space torque does not disturb
//! the end effector (the same plan with and without the joint task).

use serde_json::Value;
use trajred::control::chain::{ChainController, JointTask};
use trajred::model::chain::Chain;
use trajred::run::{chain_controller, run_chain, run_chain_with, ChainEpisode, Outcome};
use trajred::scenario::{ChainRun, CHAIN_BUILT_IN};

use crate::common;
use common::{bin, scratch};

fn three_link() -> ChainRun {
    ChainRun::built_in("three_link").unwrap().unwrap()
}

/// `three_link` with joint task `task`.
fn with_task(task: JointTask) -> ChainRun {
    let mut s = three_link();
    s.joint_task.task = task;
    s
}

fn run(s: &ChainRun) -> ChainEpisode {
    run_chain(s).unwrap()
}

#[test]
fn three_link_reaches_its_target() {
    let e = run(&three_link());
    assert_eq!(e.outcome, Outcome::Reached, "{:.3e} m", e.final_error);
    assert_eq!(
        e.rows.len(),
        e.scenario.samples + e.scenario.hold_samples + 1
    );
    assert_eq!(e.singular_steps, 0);
    assert!(
        e.plan_min_singular_value > 0.1,
        "{}",
        e.plan_min_singular_value
    );
}

#[test]
fn the_engine_tip_is_the_forward_kinematics_of_the_joint_angles() {
    let e = run(&three_link());
    let chain = e.scenario.arm.chain;
    let worst = e
        .rows
        .iter()
        .map(|r| (chain.tip(&r.q) - r.x).norm())
        .fold(0.0, f64::max);
    assert!(worst <= 1e-6, "{worst:.3e} m");
}

#[test]
fn with_a_perfect_model_the_end_effector_tracks_its_plan_whatever_the_joint_task() {
    for task in [JointTask::Clearance, JointTask::Posture, JointTask::None] {
        let e = run(&with_task(task));
        println!("{}: {:.3e} m", task.name(), e.max_tracking_error);
        assert!(
            e.max_tracking_error <= 2e-5,
            "{}: {:.3e} m",
            task.name(),
            e.max_tracking_error
        );
        assert_eq!(e.outcome, Outcome::Reached, "{}", task.name());
    }
}

#[test]
fn the_null_space_torque_does_not_disturb_the_end_effector() {
    // A posture far from the start, so the joint task works hard along the motion.
    let mut s = with_task(JointTask::Posture);
    s.joint_task.posture[1] -= 0.4;
    s.joint_task.posture[2] += 0.8;
    let with: ChainController = chain_controller(&s).unwrap();
    let mut none = s.clone();
    none.joint_task.task = JointTask::None;
    none.joint_task.kd = 0.0;
    let without = chain_controller(&none).unwrap();
    assert_eq!(with.plan(), without.plan(), "the same ν");
    let (a, b) = (
        run_chain_with(&s, with).unwrap(),
        run_chain_with(&none, without).unwrap(),
    );
    let null_work = a.rows.iter().map(|r| r.tau_null.amax()).fold(0.0, f64::max);
    let internal = a
        .rows
        .iter()
        .zip(&b.rows)
        .map(|(r, o)| (r.q - o.q).amax())
        .fold(0.0, f64::max);
    let tip = a
        .rows
        .iter()
        .zip(&b.rows)
        .map(|(r, o)| (r.x - o.x).norm())
        .fold(0.0, f64::max);
    println!(
        "null torque {null_work:.3} N·m, joints apart {internal:.3} rad, tips apart {tip:.3e} m"
    );
    assert!(null_work > 0.1 && internal > 0.1, "the joint task acts");
    assert!(tip <= 2e-5, "{tip:.3e} m");
}

/// `trajred run` of `files` (name, text) written into a scratch folder `name`: the exit
/// status, standard output and error, and the output folder.
fn cli_run(
    name: &str,
    files: &[(&str, &str)],
) -> (Option<i32>, String, String, std::path::PathBuf) {
    let dir = scratch(name);
    let mut cmd = bin();
    cmd.arg("run");
    for (f, text) in files {
        let path = dir.join(f);
        std::fs::write(&path, text).unwrap();
        cmd.arg(path);
    }
    let out_dir = dir.join("out");
    let out = cmd.arg("--out").arg(&out_dir).output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
        out_dir,
    )
}

fn three_link_text() -> &'static str {
    CHAIN_BUILT_IN
        .iter()
        .find(|(n, _)| *n == "three_link")
        .unwrap()
        .1
}

#[test]
fn trajred_run_writes_n_columns_and_per_link_arrays() {
    let (code, stdout, stderr, out) = cli_run("cli", &[("three_link.toml", three_link_text())]);
    assert_eq!(code, Some(0), "{stderr}");
    assert!(
        stdout.contains("three_link") && stdout.contains("reached"),
        "{stdout}"
    );
    let csv = std::fs::read_to_string(out.join("three_link.csv")).unwrap();
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    for c in ["q1", "q2", "q3", "dq3", "tau3", "taun3", "x", "y"] {
        assert!(head.contains(&c), "{c}");
    }
    assert!(!head.contains(&"q4"));
    // x, y (the engine's link poses) against the forward kinematics of q1..q3.
    let chain = three_link().arm.chain;
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
    let (iq, ix, iy) = (col("q1"), col("x"), col("y"));
    let mut worst: f64 = 0.0;
    for line in lines {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let tip = chain.tip(&Chain::joint_vector(&v[iq..iq + 3]));
        worst = worst.max((tip.x - v[ix]).hypot(tip.y - v[iy]));
    }
    assert!(worst <= 1e-6, "{worst:.3e} m");
    // The time series: one torque curve per joint, in the file and on the page.
    let series = std::fs::read_to_string(out.join("three_link_series.svg")).unwrap();
    for legend in ["— τ1", "— τ2", "— τ3", "— arm–obstacle", "— ν_y"] {
        assert_eq!(series.matches(legend).count(), 1, "{legend}");
    }
    assert!(!series.contains("— τ4"));
    let page = std::fs::read_to_string(out.join("three_link.html")).unwrap();
    assert!(page.contains(&series), "the page embeds the figure");
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let s = &summary["scenarios"][0];
    assert_eq!(s["outcome"], "reached");
    assert_eq!(s["links"], 3);
    for key in [
        "start_q_rad",
        "final_q_rad",
        "peak_torque_nm",
        "peak_null_torque_nm",
        "posture_q_rad",
    ] {
        assert_eq!(s[key].as_array().map(Vec::len), Some(3), "{key}");
    }
    assert_eq!(s["robot"]["links"].as_array().map(Vec::len), Some(3));
}

#[test]
fn what_n_link_runs_do_not_do_yet_is_refused_in_one_line() {
    let moving = format!(
        "{}\n[[obstacles]]\nshape = \"ball\"\ncenter_m = [2.0, 0.5]\nradius_m = 0.05\nmotion = \"constant_velocity\"\nvelocity_mps = [0.1, 0.0]\n",
        three_link_text()
    );
    // Via points are read for n links (tests/chain_via.rs); one out of the workspace
    // is a bad input naming its key.
    let far = format!(
        "{}\n[[via]]\ntime_s = 0.3\nposition_m = [4.0, 0.0]\n",
        three_link_text()
    );
    let (code, _, stderr, out) = cli_run("far", &[("three_link.toml", &far)]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.lines().count() == 1
            && stderr.contains("via[0].position_m")
            && stderr.contains("outside the arm's workspace"),
        "{stderr}"
    );
    assert!(!out.exists(), "nothing written");
    // Moving obstacles are read for n links (tests/chain_moving.rs); a re-plan every
    // sample is refused, naming its key.
    let replan = moving.replacen("[controller]\n", "[controller]\nonline = \"replan\"\n", 1);
    let (code, _, stderr, out) = cli_run("moving", &[("three_link.toml", &replan)]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.lines().count() == 1 && stderr.contains("controller.online"),
        "{stderr}"
    );
    assert!(!out.exists(), "nothing written");
    // A two-link file beside an n-link one, and a joint task on a two-link arm.
    let two = common::built_in_text("free");
    let (code, _, stderr, _) = cli_run(
        "mixed",
        &[("three_link.toml", three_link_text()), ("free.toml", two)],
    );
    assert_eq!(code, Some(2), "{stderr}");
    let posture = format!("{two}\n[controller]\njoint_task = \"posture\"\n");
    let (code, _, stderr, _) = cli_run("two", &[("free.toml", &posture)]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.contains("controller.joint_task") && stderr.contains("no internal motion"),
        "{stderr}"
    );
}

#[test]
fn trajred_list_and_show_know_three_link() {
    let out = bin().arg("list").output().unwrap();
    let list = String::from_utf8_lossy(&out.stdout);
    assert!(
        list.lines()
            .any(|l| l.starts_with("three_link") && l.ends_with("(3 links)")),
        "{list}"
    );
    let out = bin().args(["show", "three_link"]).output().unwrap();
    assert_eq!(String::from_utf8_lossy(&out.stdout), three_link_text());
    let out = bin()
        .args(["show", "three_link", "--full"])
        .output()
        .unwrap();
    let full = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        ChainRun::from_toml("three_link.toml", &full).unwrap(),
        three_link()
    );
}

/// A random scene of an `n`-link arm (seeded): links 0.3–0.8 m, a start away from
/// singularities, an absolute target 10–40 cm from the start tip inside the workspace,
/// gravity on or off, a random joint task.
pub(crate) fn random_scene(rng: &mut common::Rng, n: usize, gravity: bool) -> String {
    let mut text = format!(
        "name = \"random{n}\"\nduration_s = 0.6\ngravity_mps2 = {}\n",
        if gravity { 9.81 } else { 0.0 }
    );
    let mut links = Vec::new();
    for _ in 0..n {
        let length = rng.uniform(0.3, 0.8);
        let mass = rng.uniform(0.2, 1.5);
        let com = rng.uniform(0.3, 0.6) * length;
        let inertia = mass * length * length * rng.uniform(0.05, 0.12);
        text.push_str(&format!(
            "[[robot.links]]\nlength_m = {length}\ncom_m = {com}\nmass_kg = {mass}\ninertia_kgm2 = {inertia}\n"
        ));
        links.push(trajred::model::arm::Link {
            length,
            com,
            mass,
            inertia,
            radius: 0.015,
        });
    }
    let chain = Chain::new(nalgebra::Point2::origin(), &links).unwrap();
    loop {
        let q: Vec<f64> = (0..n)
            .map(|i| {
                if i == 0 {
                    rng.uniform(-1.5, 1.5)
                } else {
                    rng.uniform(0.3, 1.2) * rng.signed().signum()
                }
            })
            .collect();
        let q = Chain::joint_vector(&q);
        if chain.smallest_singular_value(&q) < 0.1 {
            continue;
        }
        let tip = chain.tip(&q);
        let (d, a) = (
            rng.uniform(0.1, 0.4),
            rng.uniform(0.0, std::f64::consts::TAU),
        );
        let target = tip + d * nalgebra::Vector2::new(a.cos(), a.sin());
        if target.coords.norm() > 0.85 * chain.reach() || target.coords.norm() < 0.2 {
            continue;
        }
        let qs: Vec<String> = q.iter().take(n).map(|x| x.to_string()).collect();
        let task = *rng.pick(&["clearance", "posture", "none"]);
        text.push_str(&format!(
            "[start]\nq_rad = [{}]\n[target]\nposition_m = [{}, {}]\n[controller]\njoint_task = \"{task}\"\n",
            qs.join(", "),
            target.x,
            target.y
        ));
        return text;
    }
}

#[test]
fn random_three_to_six_link_scenes_reach_and_track_with_and_without_gravity() {
    let mut rng = common::Rng::new(19);
    for n in 3..=6 {
        for k in 0..6 {
            let text = random_scene(&mut rng, n, k % 2 == 1);
            let s =
                ChainRun::from_toml("random.toml", &text).unwrap_or_else(|e| panic!("{e}\n{text}"));
            let e = run(&s);
            let chain = s.arm.chain;
            let fk = e
                .rows
                .iter()
                .map(|r| (chain.tip(&r.q) - r.x).norm())
                .fold(0.0, f64::max);
            println!(
                "n = {n} scene {k} ({}, g {}): {} error {:.2e} m tracking {:.2e} m fk {:.1e} m sv {:.3} m",
                s.joint_task.task.name(), s.arm.gravity, e.outcome.name(), e.final_error,
                e.max_tracking_error, fk, e.min_singular_value
            );
            assert_eq!(e.outcome, Outcome::Reached, "n = {n} scene {k}\n{text}");
            assert!(fk <= 1e-6, "n = {n} scene {k}: {fk:.3e} m");
            assert!(
                e.max_tracking_error <= 2e-5,
                "n = {n} scene {k}: {:.3e} m\n{text}",
                e.max_tracking_error
            );
        }
    }
}

fn elbow() -> ChainRun {
    ChainRun::built_in("elbow").unwrap().unwrap()
}

#[test]
fn the_clearance_joint_task_keeps_the_elbow_off_a_ball_the_straight_plan_would_hit() {
    let s = elbow();
    let e = run(&s);
    assert_eq!(e.outcome, Outcome::Reached, "{:.3e} m", e.final_error);
    assert_eq!(e.contact_steps, 0);
    // The whole-arm clearance recomputed from the joint angles alone.
    let lowest = common::clearance_from_q(&e);
    println!(
        "clearance: min {:.2} mm (predicted {:.2} mm), tracking {:.3e} m",
        1e3 * lowest,
        1e3 * e.plan_min_clearance,
        e.max_tracking_error
    );
    assert!(
        lowest >= 1e-3 && e.plan_min_clearance >= s.margin,
        "{lowest} m"
    );
    assert!(
        e.max_tracking_error <= 2e-5,
        "{:.3e} m",
        e.max_tracking_error
    );
    // Without the joint task (and without the safety filter, which would stop it:
    // `chain_filter.rs`) the same (least-norm) plan drives the arm through the ball ...
    let mut none = s.clone();
    none.joint_task.task = JointTask::None;
    none.controller.safety.enabled = false;
    let hit = run_chain_with(&none, chain_controller(&none).unwrap()).unwrap();
    println!(
        "none: {} contact steps, min {:.2} mm",
        hit.contact_steps,
        1e3 * hit.min_clearance
    );
    assert!(hit.contact_steps > 0 && hit.min_clearance < 0.0);
    // ... along the same end-effector path: Γ_N moved the links, not the tip.
    let tip = e
        .rows
        .iter()
        .zip(&hit.rows)
        .map(|(a, b)| (a.x - b.x).norm())
        .fold(0.0, f64::max);
    println!("tips apart {tip:.3e} m");
    assert!(tip <= 2e-5, "{tip:.3e} m");
    // And `trajred run` plans that scene around the ball (the n-link planner, on the
    // predicted arm of the `none` task) instead of refusing it.
    let text = CHAIN_BUILT_IN
        .iter()
        .find(|(n, _)| *n == "elbow")
        .unwrap()
        .1;
    let planned = format!("{text}\n[controller]\njoint_task = \"none\"\n");
    let (code, stdout, stderr, _) = cli_run("elbow-none", &[("elbow.toml", &planned)]);
    assert_eq!(code, Some(0), "{stderr}");
    assert!(stdout.contains("reached"), "{stdout}");
    let (code, stdout, stderr, _) = cli_run("elbow", &[("elbow.toml", text)]);
    assert_eq!(code, Some(0), "{stderr}");
    assert!(stdout.contains("reached"), "{stdout}");
}

#[test]
fn the_clearance_task_is_a_spring_of_rate_k_n_on_each_close_pairs_distance() {
    // One link–obstacle pair within the activation distance: the pull `a` moves the
    // pair's distance at exactly `gᵀa = k_N (d_a − d)` (up to the fade of a nearly
    // immovable pair), and through the null space at no more than that: the stiffness
    // the damping `d_N` was chosen for, whatever the arm's size.
    use trajred::geometry::chain::ChainClearance;
    use trajred::geometry::obstacle::Obstacle;
    use trajred::model::arm::Link;
    let mut rng = common::Rng::new(23);
    let (mut checked, mut tries) = (0, 0);
    while checked < 60 {
        tries += 1;
        assert!(tries < 10_000, "only {checked} single-pair poses found");
        let n = 3 + (tries % 4);
        let links: Vec<Link> = (0..n)
            .map(|_| {
                let length = rng.uniform(0.3, 0.8);
                let mass = rng.uniform(0.2, 1.5);
                Link {
                    length,
                    com: rng.uniform(0.3, 0.6) * length,
                    mass,
                    inertia: rng.uniform(0.05, 0.12) * mass * length * length,
                    radius: 0.015,
                }
            })
            .collect();
        let chain = Chain::new(nalgebra::Point2::origin(), &links).unwrap();
        let q: Vec<f64> = (0..n).map(|_| rng.uniform(-1.5, 1.5)).collect();
        let q = Chain::joint_vector(&q);
        // A ball 1–9 cm off a random point of a random link.
        let link = rng.below(n);
        let (a, b) = chain.link_segment(link, &q);
        let along = a + rng.uniform(0.2, 0.9) * (b - a);
        let side = nalgebra::Vector2::new(a.y - b.y, b.x - a.x).normalize();
        let radius = 0.03;
        let gap = rng.uniform(0.01, 0.09);
        let center = along + (0.015 + gap + radius) * side;
        let obstacles = [Obstacle::Ball { center, radius }];
        let cl = ChainClearance::new(&chain, &obstacles).unwrap();
        let s = ChainRun::built_in("elbow").unwrap().unwrap();
        let task = s.joint_task;
        let mut pairs = Vec::new();
        cl.for_each_pair_within(&q, task.activation, |p| pairs.push(*p));
        let Some(os) = chain.operational_space(&q, &nalgebra::SVector::zeros(), 0.0) else {
            continue;
        };
        if pairs.len() != 1 || chain.smallest_singular_value(&q) < 0.05 {
            continue;
        }
        let g = cl.gradient(&pairs[0], &q);
        let fade = g.norm_squared() / (g.norm_squared() + 0.05 * 0.05);
        let spring = task.kp * (task.activation - pairs[0].distance);
        let pull = task.clearance_pull(&chain, &cl, &q);
        let along_d = g.dot(&pull);
        assert!(
            (along_d - spring * fade).abs() <= 1e-9 * spring,
            "gᵀa {along_d} vs k_N (d_a − d) {spring} (fade {fade})"
        );
        let projected = g.dot(&(os.projector * pull));
        assert!(
            projected >= -1e-9 * spring && projected <= spring * (1.0 + 1e-9),
            "gᵀNa {projected} outside [0, {spring}]"
        );
        checked += 1;
    }
}
