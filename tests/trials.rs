//! Learning across trials (issue 21): with the controller's masses and inertias 20 %
//! off, the built-ins land on their targets within 0.01 mm after at most 5 trials with
//! no contact; the measured first-trial error ratio matches the prediction of the
//! measured closed-loop gain; random scenes with model error and sensor noise.

mod common;

use common::built_in;
use trajred::run::build_controller;
use trajred::run::trials::{closed_loop_gain, run_trials, spectral_radius, target_errors};
use trajred::scenario::Scenario;

/// The four sign combinations of ±20 % mass and inertia error.
const COMBINATIONS: [(f64, f64); 4] = [(0.8, 0.8), (0.8, 1.2), (1.2, 0.8), (1.2, 1.2)];

fn with_error(mut s: Scenario, (mass, inertia): (f64, f64)) -> Scenario {
    s.mass_scale = mass;
    s.inertia_scale = inertia;
    s
}

/// `Planner::correct_range(c)` moves the plan's targets by exactly `c`.
#[test]
fn correct_range_moves_the_planned_targets_by_c() {
    let s = built_in("fig1c");
    let (mut controller, _, _) = build_controller(&s).unwrap();
    let n = s.samples;
    let (x0, v0) = controller.planner().state(n);
    let c = [1e-3, -2e-3, 3e-3, 4e-3];
    assert!(controller.planner_mut().correct_range(&c));
    let (x1, v1) = controller.planner().state(n);
    let moved = [x1.x - x0.x, x1.y - x0.y, v1.x - v0.x, v1.y - v0.y];
    for (m, c) in moved.iter().zip(c) {
        assert!((m - c).abs() < 1e-12, "moved {moved:?}, wanted {c:?}");
    }
    assert!(!controller.planner_mut().correct_range(&[0.0; 3]));
}

/// Two built-ins × the four combinations: within 0.01 mm after 5 trials, no contact in
/// any trial. (All of them: the command on the docs' learning page.)
#[test]
fn built_ins_reach_within_a_hundredth_of_a_millimetre_in_five_trials() {
    for name in ["free", "fig1c"] {
        for combo in COMBINATIONS {
            let s = with_error(built_in(name), combo);
            let t = run_trials(&s, 5, 1.0).unwrap();
            let last = t.rows.last().unwrap();
            assert!(
                last.position_error <= 1e-5,
                "{name} {combo:?}: {:?}",
                t.rows.iter().map(|r| r.position_error).collect::<Vec<_>>()
            );
            assert!(
                t.rows.iter().all(|r| r.contact_steps == 0),
                "{name} {combo:?}"
            );
            assert!(t.rows.len() == 5);
        }
    }
}

/// Without learning (one trial) the errors are the model error's, as `run` gives them.
#[test]
fn one_trial_is_the_plain_run() {
    let s = with_error(built_in("free"), (0.8, 0.8));
    let t = run_trials(&s, 1, 1.0).unwrap();
    let e = trajred::run::run(&s).unwrap();
    assert_eq!(t.last.rows, e.rows);
    assert_eq!(target_errors(&t.last), target_errors(&e));
}

/// The measured error ratio per trial against the spectral radius `ρ(I − βJ)` of the
/// measured closed-loop gain `J`, on the first trials (before the noise floor), at a
/// gain where the linear term dominates the error (β = 0.5).
#[test]
fn error_ratio_matches_the_predicted_spectral_radius() {
    let beta = 0.5;
    for name in ["free", "fig1c"] {
        for combo in [(0.8, 0.8), (1.2, 1.2)] {
            let s = with_error(built_in(name), combo);
            let j = closed_loop_gain(&s).unwrap().unwrap();
            let rho = spectral_radius(&j, beta);
            let t = run_trials(&s, 3, beta).unwrap();
            let e: Vec<f64> = t.rows.iter().map(|r| r.error_norm).collect();
            let ratio = e[2] / e[1];
            println!(
                "{name} {combo:?}: rho {rho:.4} ratios {:.4} {ratio:.4}",
                e[1] / e[0]
            );
            assert!(rho < 1.0);
            assert!(
                (ratio / rho - 1.0).abs() <= 0.1,
                "{name} {combo:?}: ratio {ratio}, ρ {rho}"
            );
        }
    }
}

/// A seeded slice of random scenes (fuzz seed 1, scenes 0..30), each with one of the
/// four ±20 % combinations and 1e-4 rad of sensor noise: no contact in any trial, and
/// the runs that start (not blocked) within 1 mm after 5 trials. (The full campaign:
/// the docs' learning page.)
#[test]
fn random_scenes_learn_their_targets_with_model_error_and_noise() {
    let (mut started, mut within, mut contacts) = (0, 0, 0);
    for index in 0..30 {
        let scene = trajred::report::fuzz::scene(1, index);
        let Ok(mut s) = Scenario::from_toml("scene.toml", &scene.text) else {
            continue;
        };
        s = with_error(s, COMBINATIONS[index % 4]);
        s.stress.q_noise = 1e-4;
        let t = run_trials(&s, 5, 1.0).unwrap();
        contacts += t.rows.iter().filter(|r| r.contact_steps > 0).count();
        if t.last.blocked.is_some() {
            continue;
        }
        started += 1;
        let last = t.rows.last().unwrap();
        within += usize::from(last.position_error <= 1e-3);
        println!(
            "{index}: {:?}",
            t.rows.iter().map(|r| r.position_error).collect::<Vec<_>>()
        );
    }
    println!("started {started}, within 1 mm {within}, contacts {contacts}");
    assert_eq!(contacts, 0);
    assert!(
        within * 100 >= started * 99,
        "{within} of {started} within 1 mm"
    );
}

/// `trajred run FILE --trials 3` writes `NAME_trials.csv` (one row per trial),
/// `NAME_trials.svg` and a `trials` array in `summary.json`; without `--trials` none
/// of them.
#[test]
fn run_with_trials_writes_the_trial_outputs() {
    let dir = common::scratch("trials_cli");
    let file = dir.join("free.toml");
    std::fs::write(&file, common::built_in_text("free")).unwrap();
    let out = dir.join("learned");
    let status = common::bin()
        .args([
            "run",
            file.to_str().unwrap(),
            "--trials",
            "3",
            "--mass-scale",
            "0.8",
        ])
        .arg("--out")
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    let csv = std::fs::read_to_string(out.join("free_trials.csv")).unwrap();
    assert_eq!(csv.lines().count(), 4, "{csv}");
    assert!(std::fs::read_to_string(out.join("free_trials.svg"))
        .unwrap()
        .starts_with("<svg"));
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("\"trials\": ["), "{summary}");
    let once = dir.join("once");
    let status = common::bin()
        .args(["run", file.to_str().unwrap(), "--out"])
        .arg(&once)
        .status()
        .unwrap();
    assert!(status.success());
    assert!(!once.join("free_trials.csv").exists());
    let summary = std::fs::read_to_string(once.join("summary.json")).unwrap();
    assert!(!summary.contains("\"trials\""));
}
