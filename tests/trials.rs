//! Learning across trials (issue 21): with the controller's masses and inertias 20 %
//! off, the built-ins land on their targets within 0.01 mm after at most 5 trials with
//! no contact; the measured first-trial error ratio matches the prediction of the
//! measured closed-loop gain; random scenes with model error and sensor noise.

use crate::common;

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

/// The three scenes that missed 1 mm after 5 trials when each trial's correction moved
/// the plan the clearance was learned on (kept as `tests/scenes/fuzz-S-I.toml`, from
/// `trajred fuzz --show I --seed S`; the campaign's model error of scene `I`,
/// combination `I mod 4`, and 1e-4 rad of sensor noise): the corrected targets made the
/// effort plan's end pose break its margin, so its learning ran out of budget or landed
/// on a spike of 10³ m/s² at the last sample (seed 1 scene 56 diverged to 1.6 m/s at
/// `T`). Now each reaches within 1 mm in at most 5 trials, with no contact in any.
#[test]
fn former_campaign_misses_reach_within_a_millimetre() {
    for (seed, index) in [(1, 56), (2, 30), (2, 74)] {
        let path = format!(
            "{}/tests/scenes/fuzz-{seed}-{index}.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        let text = std::fs::read_to_string(&path).unwrap();
        let mut s = with_error(
            Scenario::from_toml("scene.toml", &text).unwrap(),
            COMBINATIONS[index % 4],
        );
        s.stress.q_noise = 1e-4;
        let t = run_trials(&s, 5, 1.0).unwrap();
        let errors: Vec<f64> = t.rows.iter().map(|r| r.position_error).collect();
        println!("fuzz-{seed}-{index}: {errors:?}");
        assert!(t.last.blocked.is_none(), "fuzz-{seed}-{index}");
        assert!(
            t.rows.iter().any(|r| r.position_error <= 1e-3),
            "fuzz-{seed}-{index}: {errors:?}"
        );
        assert!(
            *errors.last().unwrap() <= 1e-3,
            "fuzz-{seed}-{index}: {errors:?}"
        );
        assert!(
            t.rows
                .iter()
                .all(|r| r.contact_steps == 0 && r.min_clearance >= 1e-3),
            "fuzz-{seed}-{index}"
        );
    }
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

/// The four combinations in turn, as the campaigns give them to run `i`.
#[test]
fn model_error_cycles_the_four_sign_combinations() {
    use trajred::run::trials::model_error;
    for (i, want) in COMBINATIONS.iter().enumerate() {
        let (m, j) = model_error(0.2, i + 4);
        assert!(
            (m - want.0).abs() < 1e-15 && (j - want.1).abs() < 1e-15,
            "{i}"
        );
    }
}

/// A scene judged after a hold: the hold holds the goal learned across trials, not
/// the corrected plan's end, so the last trial is reached with the error at `T` and at
/// the end of the hold both within 0.01 mm.
#[test]
fn a_hold_after_learning_stays_on_the_target() {
    let mut s = with_error(built_in("free"), (0.8, 0.8));
    s.set_hold("free", 0.5).unwrap();
    let t = run_trials(&s, 3, 1.0).unwrap();
    let last = t.rows.last().unwrap();
    assert!(last.position_error <= 1e-5, "{:?}", t.rows);
    assert!(
        t.last.final_error <= 1e-5,
        "after the hold: {}",
        t.last.final_error
    );
    assert_eq!(t.last.outcome, trajred::run::Outcome::Reached);
}

/// `sweep` with trials: every placement that runs learns across 3 trials, its last
/// trial within 0.01 mm where the first was not; sweep.csv gains the trial columns,
/// and without trials it has the plain header.
#[test]
fn sweep_placements_learn_across_trials() {
    use trajred::report::output;
    use trajred::report::sweep::{self as sweeping, Overrides, SweepSettings};
    let mut settings = SweepSettings {
        columns: 3,
        rows: 1,
        ..SweepSettings::default()
    };
    settings.learning.trials = Some(3);
    let overrides = Overrides {
        mass_scale: Some(0.8),
        ..Overrides::default()
    };
    let base = sweeping::base(&built_in("free"), &settings, &overrides).unwrap();
    let runs = sweeping::run(&base, &settings, &|_| {});
    let mut learned = 0;
    for r in runs.iter().filter(|r| r.trials.len() == 3) {
        learned += 1;
        assert!(r.trials[0].position_error > 1e-4, "{:?}", r.trials);
        assert!(r.trials[2].position_error <= 1e-5, "{:?}", r.trials);
        assert!(
            r.final_error <= 1e-5,
            "judged after the hold: {}",
            r.final_error
        );
    }
    assert!(learned >= 2, "{runs:?}");
    let csv = output::sweep::csv(&runs);
    assert!(csv
        .lines()
        .next()
        .unwrap()
        .ends_with(",reason,trials,first_error_m"));
    let table = output::trials::campaign_table(
        &runs.iter().map(|r| r.trials.as_slice()).collect::<Vec<_>>(),
    );
    assert_eq!(table.lines().count(), 2 + 3, "{table}");
    settings.learning.trials = None;
    let once = sweeping::run(&base, &settings, &|_| {});
    assert!(once.iter().all(|r| r.trials.is_empty()));
    assert_eq!(
        output::sweep::csv(&once).lines().next().unwrap(),
        output::sweep::HEADER
    );
    assert!(output::trials::campaign_table(&[&[]]).is_empty());
}

/// `fuzz` with trials, ±20 % model error and 1e-4 rad noise: the scenes that run learn
/// (the started ones within 1 mm after 5 trials, no contact); fuzz.csv gains the trial
/// columns. The default fuzz has no trials.
#[test]
fn fuzz_scenes_learn_across_trials_with_model_error() {
    use trajred::report::fuzz::{self, FuzzSettings};
    use trajred::run::{TrialCampaign, TrialSettings};
    let settings = FuzzSettings {
        count: 6,
        seed: 1,
        trials: TrialCampaign {
            learning: TrialSettings {
                trials: Some(5),
                gain: None,
            },
            model_error: 0.2,
            q_noise: Some(1e-4),
        },
        ..FuzzSettings::default()
    };
    settings.check().unwrap();
    let runs = fuzz::run(&settings, &|_| {});
    let learned: Vec<_> = runs.iter().filter(|r| r.trials.len() == 5).collect();
    assert!(learned.len() >= 4, "{runs:?}");
    for r in &learned {
        assert!(r.trials[0].position_error > 1e-3 || r.scene.index % 4 != 0);
        assert!(r.trials[4].position_error <= 1e-3, "{:?}", r.trials);
        assert!(r.trials.iter().all(|t| t.contact_steps == 0));
    }
    let csv = trajred::report::output::fuzz::csv(&runs);
    assert!(csv
        .lines()
        .next()
        .unwrap()
        .ends_with(",trials,first_error_m"));
    assert!(fuzz::run_scene(1, 0).trials.is_empty());
    let bad = FuzzSettings {
        trials: TrialCampaign {
            model_error: 1.5,
            ..TrialCampaign::default()
        },
        ..FuzzSettings::default()
    };
    assert_eq!(
        bad.check().unwrap_err().setting,
        trajred::report::sweep::Setting::ModelError
    );
}

/// `sweep --gains`: per gain the trials, the predicted ratio ρ(I − βJ) of the measured
/// `J` and the measured ratio agreeing within 10 % at β = 0.5; the boundary on β near
/// 2; β = 1 converging faster than β = 0.5. Bad gains and trial counts are refused.
#[test]
fn a_gain_sweep_maps_convergence_against_the_theory() {
    use trajred::report::sweep::gains;
    let s = with_error(built_in("free"), (0.8, 0.8));
    let map = gains::run(&s, &[0.5, 1.0], 3).unwrap();
    let boundary = map.boundary();
    assert!((1.8..2.2).contains(&boundary), "boundary {boundary}");
    let (half, one) = (&map.runs[0], &map.runs[1]);
    assert_eq!(half.rows.len(), 3);
    assert!(
        (half.measured() / half.predicted - 1.0).abs() <= 0.1,
        "{half:?}"
    );
    assert!(one.rows[2].position_error < half.rows[2].position_error);
    let table = trajred::report::output::trials::gains_table(&map);
    assert!(table.contains("converge for β < "), "{table}");
    let csv = trajred::report::output::trials::gains_csv(&map);
    assert_eq!(csv.lines().count(), 1 + 2 * 3);
    assert!(gains::check(&[0.0], 3).is_err());
    assert!(gains::check(&[1.0, 5.0], 3).is_err());
    assert!(gains::check(&[1.0], 1).is_err());
    assert!(gains::check(&[1.0], 3).is_ok());
}

/// The command line: `sweep --gains` writes gains.csv; `--gains` with `--grid` is a
/// usage error (exit 2).
#[test]
fn sweep_gains_on_the_command_line() {
    let dir = common::scratch("trials_gains");
    let out = dir.join("gains");
    let o = common::bin()
        .args([
            "sweep",
            "--gains",
            "0.5,1",
            "--trials",
            "2",
            "--mass-scale",
            "0.8",
        ])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("gains.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 2 * 2, "{csv}");
    assert!(String::from_utf8_lossy(&o.stdout).contains("converge for β <"));
    let o = common::bin()
        .args(["sweep", "--gains", "1", "--grid", "3x3", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let o = common::bin()
        .args(["sweep", "--gains", "0", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--gains: 0 must be"));
}
