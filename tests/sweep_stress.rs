//! Reduced sweeps (9 × 5 placements of a 5 cm and a 2 cm ball around the path of the
//! built-in `free` scenario) in every stress mode: no run may touch an obstacle, and
//! every run must reach the target, be blocked or stopped at rest with a reason, or be
//! rejected as bad input. Also: the sweep's files are the same bytes for one thread
//! and for two, and where the straight path clears the ball by the planner's margin the
//! run is bit for bit the run without the safety filter.

use rayon::prelude::*;
use trajred::geometry::clearance::ArmClearance;
use trajred::model::arm::ElbowBranch;
use trajred::report::output;
use trajred::report::sweep::{self, Counts, Overrides, SweepOutcome, SweepRun, SweepSettings};
use trajred::run::{self as episode, Outcome};
use trajred::scenario::Scenario;

use crate::common;
use common::built_in;

fn free() -> Scenario {
    built_in("free")
}

fn reduced(hold: f64) -> SweepSettings {
    SweepSettings {
        columns: 9,
        rows: 5,
        radii: vec![0.05, 0.02],
        hold,
        ..SweepSettings::default()
    }
}

fn sweep_in(
    mode: &str,
    overrides: &Overrides,
    settings: &SweepSettings,
) -> (Scenario, Vec<SweepRun>) {
    let base = sweep::base(&free(), settings, overrides).unwrap_or_else(|e| panic!("{mode}: {e}"));
    let runs = sweep::run(&base, settings, &|_| {});
    (base, runs)
}

/// The arm's clearance at its start pose with the placement's ball, in m.
fn start_clearance(base: &Scenario, settings: &SweepSettings, r: &SweepRun) -> f64 {
    let mut s = base.clone();
    s.obstacles
        .push(trajred::geometry::obstacle::Obstacle::Ball {
            center: r.placement.center,
            radius: r.placement.radius,
        });
    let _ = settings;
    ArmClearance::new(&s.robot, &s.obstacles)
        .unwrap()
        .min_distance(&s.start_q)
}

/// Asserts the acceptance of a sweep: no contact, and every run reached, blocked or
/// stopped at rest with a reason, or rejected as bad input; never `missed`.
fn assert_safe_and_decided(
    mode: &str,
    base: &Scenario,
    settings: &SweepSettings,
    runs: &[SweepRun],
) {
    let counts = Counts::of(runs);
    println!("{mode}: {counts}");
    assert_eq!(counts.touched, 0, "{mode}: {counts}");
    assert_eq!(counts.failed, 0, "{mode}: {counts}");
    let safety = base.controller.safety;
    for r in runs {
        let at = format!("{mode}, placement {}", r.placement.index);
        match r.outcome {
            SweepOutcome::Rejected => {
                assert!(r.reason.contains("start pose"), "{at}: {}", r.reason);
                continue;
            }
            SweepOutcome::Run(Outcome::Reached) => {
                assert!(r.final_error <= base.position_tolerance, "{at}");
            }
            SweepOutcome::Run(Outcome::Blocked | Outcome::Stopped) => {
                assert!(r.final_speed <= base.speed_tolerance, "{at}: not at rest");
                assert!(!r.reason.is_empty(), "{at}: no reason");
            }
            other => panic!("{at}: {} ({})", other.name(), r.reason),
        }
        // Never closer than the safety distance, less what noise and model error take,
        // unless the ball started closer than that.
        let floor = start_clearance(base, settings, r).min(safety.distance) - 5e-4;
        assert!(
            r.min_clearance >= floor,
            "{at}: {} < {floor}",
            r.min_clearance
        );
    }
}

#[test]
fn reduced_sweep_nominal() {
    let s = reduced(0.5);
    let (base, runs) = sweep_in("nominal", &Overrides::default(), &s);
    assert_safe_and_decided("nominal", &base, &s, &runs);
    let c = Counts::of(&runs);
    // Every kind of placement occurs: the grid reaches past both ends and both sides.
    // None ends stopped: the 2 cm balls the clear objective's learning alone found no
    // way past get a way round from the least-effort objective and the global route
    // (`tests/safety_filter.rs` keeps a stopped case).
    assert!(
        c.reached > 0 && c.blocked > 0 && c.rejected > 0 && c.stopped == 0,
        "{c}"
    );
}

#[test]
fn reduced_sweep_model_error() {
    for (m, i) in [(0.8, 0.8), (1.2, 1.2), (1.2, 0.8)] {
        let o = Overrides {
            mass_scale: Some(m),
            inertia_scale: Some(i),
            ..Overrides::default()
        };
        let s = reduced(0.5);
        let mode = format!("mass ×{m}, inertia ×{i}");
        let (base, runs) = sweep_in(&mode, &o, &s);
        assert_safe_and_decided(&mode, &base, &s, &runs);
    }
}

#[test]
fn reduced_sweep_sensor_noise() {
    let o = Overrides {
        q_noise: Some(1e-4),
        qd_noise: Some(1e-3),
        ..Overrides::default()
    };
    let s = reduced(0.5);
    let (base, runs) = sweep_in("noise", &o, &s);
    assert_safe_and_decided("noise", &base, &s, &runs);
}

#[test]
fn reduced_sweep_torque_disturbance() {
    let o = Overrides {
        torque_noise: Some(0.01),
        ..Overrides::default()
    };
    let s = reduced(0.5);
    let (base, runs) = sweep_in("torque", &o, &s);
    assert_safe_and_decided("torque", &base, &s, &runs);
}

#[test]
fn reduced_sweep_paper_schedule_and_gains() {
    let o = Overrides {
        paper: true,
        ..Overrides::default()
    };
    // K = 50 on both gains leaves a slow mode (poles at 1.02 and 49 1/s): the runs are
    // judged after the sweep's hold for that schedule, five time constants, in which an
    // arm the filter held back gets new motions (`trajred::run`).
    let s = reduced(sweep::PAPER_HOLD_S);
    let (base, runs) = sweep_in("paper", &o, &s);
    assert_safe_and_decided("paper", &base, &s, &runs);
    let c = Counts::of(&runs);
    // The filter had to hold some arm back: the plan of 600 online iterations still
    // crosses the ball in places when the arm gets there.
    assert!(
        runs.iter().any(|r| r.filter_interventions > 0),
        "paper: {c}"
    );
}

#[test]
fn sweep_files_are_the_same_bytes_for_one_thread_and_two() {
    let o = Overrides {
        q_noise: Some(1e-4),
        qd_noise: Some(1e-3),
        ..Overrides::default()
    };
    let s = SweepSettings {
        columns: 5,
        rows: 3,
        radii: vec![0.05],
        seed: 42,
        ..SweepSettings::default()
    };
    let base = sweep::base(&free(), &s, &o).unwrap();
    let files = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let runs = pool.install(|| sweep::run(&base, &s, &|_| {}));
        (
            output::sweep::csv(&runs),
            output::sweep::svg(&base, &s, &runs, "t"),
        )
    };
    let one = files(1);
    assert_eq!(one, files(2));
    assert_eq!(one, files(2), "a second run must give the same bytes");
    // And the seed matters: another seed gives other noise.
    let other = SweepSettings {
        seed: 43,
        ..s.clone()
    };
    let runs = sweep::run(&base, &other, &|_| {});
    assert_ne!(one.0, output::sweep::csv(&runs));
}

/// True when the arm, moved along the straight start–target line (1 mm steps, the
/// start's elbow branch), clears every obstacle of `s` by the planner's margin.
fn straight_path_clear(s: &Scenario) -> bool {
    let clearance = ArmClearance::new(&s.robot, &s.obstacles).unwrap();
    let start = s.start_position();
    let chord = s.target - start;
    let steps = (chord.norm() / 1e-3).ceil() as usize;
    let branch = ElbowBranch::of(&s.start_q);
    (0..=steps).all(|k| {
        let x = start + chord * (k as f64 / steps as f64);
        s.robot
            .inverse_kinematics(&x, branch, s.start_q[0])
            .is_some_and(|q| clearance.min_distance(&q) >= s.margin)
    })
}

#[test]
fn where_the_straight_path_is_clear_the_filter_changes_nothing() {
    for (mode, o) in [
        ("nominal", Overrides::default()),
        (
            "noise",
            Overrides {
                q_noise: Some(1e-4),
                qd_noise: Some(1e-3),
                ..Overrides::default()
            },
        ),
    ] {
        let s = reduced(0.5);
        let base = sweep::base(&free(), &s, &o).unwrap();
        let clear: Vec<Scenario> = sweep::placements(&base, &s)
            .iter()
            .filter_map(|p| sweep::scenario_for(&base, &s, p).ok())
            .filter(straight_path_clear)
            .collect();
        assert!(
            clear.len() >= 20,
            "{mode}: only {} clear placements",
            clear.len()
        );
        clear.par_iter().for_each(|sc| {
            let on = episode::run(sc).unwrap();
            let mut off = sc.clone();
            off.controller.safety.enabled = false;
            let off = episode::run(&off).unwrap();
            assert_eq!(on.filter_interventions, 0, "{mode}: {}", sc.name);
            assert!(
                on.rows == off.rows,
                "{mode}: {} differs from the unfiltered run",
                sc.name
            );
        });
    }
}

#[test]
fn the_sweep_command_writes_the_same_files_for_any_thread_count() {
    let dir = common::scratch("threads");
    let run = |threads: &str| {
        let out = dir.join(threads);
        let o = common::bin()
            .args([
                "sweep", "--grid", "4x2", "--radius", "0.05", "--radius", "0.02",
            ])
            .args(["--q-noise", "1e-4", "--threads", threads, "--out"])
            .arg(&out)
            .output()
            .expect("run trajred");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
        assert!(stdout.contains("16 runs"), "{stdout}");
        let read = |name: &str| std::fs::read(out.join(name)).expect(name);
        let timing = String::from_utf8(read("sweep_timing.csv")).unwrap();
        assert_eq!(timing.lines().count(), 17);
        (read("sweep.csv"), read("sweep.svg"))
    };
    let one = run("1");
    assert_eq!(one, run("2"));
    let csv = String::from_utf8(one.0).unwrap();
    assert_eq!(csv.lines().next(), Some(output::sweep::HEADER));
    assert_eq!(csv.lines().count(), 17);
    let _ = std::fs::remove_dir_all(&dir);
}
