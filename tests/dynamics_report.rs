//! The acceptance of `trajred dynamics`, asserted on the same library functions
//! (`trajred::report::dynamics`) that make the report, and on the command itself.
//!
//! Reference values: the closed-form two-link model of `src/arm.rs` (eq. 1), checked
//! here against finite differences of its own Lagrangian; RK4 of that model; the
//! scheme of one Rapier step as written out in `trajred::report::dynamics` (read from Rapier's
//! `multibody.rs`). Measured numbers quoted in comments come from
//! `cargo run --release -- dynamics` on the development machine.
//!
//! Run with `cargo test --release --test dynamics_report -- --nocapture` to see them.

use nalgebra::{Matrix2, Vector2};
use trajred::model::arm::Robot;
use trajred::report::dynamics::{self, DynamicsSettings, Profile, State};
use trajred::report::output;
use trajred::run::Outcome;
use trajred::sim::engine::{Engine, DEFAULT_SUBSTEPS};

use crate::common;
use common::built_ins;

#[test]
fn analytic_terms_follow_from_the_lagrangian() {
    // Reference: b_i = Σ_jk (∂M_ij/∂q_k − ½ ∂M_jk/∂q_i) q̇_j q̇_k and g = ∂V/∂q, by central
    // differences (step 1e-5) of Robot::mass_matrix and of the potential energy
    // Robot::energy(q, 0, g); independent of the closed forms of b and g in arm.rs.
    let robot = Robot::default();
    let settings = DynamicsSettings {
        states: 50,
        ..DynamicsSettings::default()
    };
    let eps = 1e-5;
    let (mut worst_b, mut worst_g): (f64, f64) = (0.0, 0.0);
    for s in dynamics::states(&settings) {
        let dm: Vec<Matrix2<f64>> = (0..2)
            .map(|k| {
                let mut d = Vector2::zeros();
                d[k] = eps;
                (robot.mass_matrix(&(s.q + d)) - robot.mass_matrix(&(s.q - d))) / (2.0 * eps)
            })
            .collect();
        let mut b = Vector2::zeros();
        for i in 0..2 {
            for j in 0..2 {
                for k in 0..2 {
                    b[i] += (dm[k][(i, j)] - 0.5 * dm[i][(j, k)]) * s.qd[j] * s.qd[k];
                }
            }
        }
        let g = 9.81;
        let v = |q: Vector2<f64>| robot.energy(&q, &Vector2::zeros(), g);
        let grad = Vector2::new(
            (v(s.q + Vector2::new(eps, 0.0)) - v(s.q - Vector2::new(eps, 0.0))) / (2.0 * eps),
            (v(s.q + Vector2::new(0.0, eps)) - v(s.q - Vector2::new(0.0, eps))) / (2.0 * eps),
        );
        let b_ref = robot.bias(&s.q, &s.qd);
        let g_ref = robot.gravity(&s.q, g);
        worst_b = worst_b.max((b - b_ref).norm() / b_ref.norm());
        worst_g = worst_g.max((grad - g_ref).norm() / g_ref.norm());
    }
    println!("Lagrangian check: b {worst_b:.2e}, g {worst_g:.2e}");
    assert!(
        worst_b < 1e-6 && worst_g < 1e-6,
        "b {worst_b:e}, g {worst_g:e}"
    );
}

#[test]
fn model_terms_agree_to_1e_9() {
    // Measured: M 5.4e-16, b 4.5e-12, g 2.1e-15, C_R 3.2e-9, one-step b 8.0e-2 (1 ms).
    let robot = Robot::default();
    let settings = DynamicsSettings::default();
    let m = dynamics::model_terms(&robot, &settings).expect("model terms");
    println!("{m:#?}");
    assert_eq!(m.states, 200);
    assert!(m.mass_matrix.max_relative <= 1e-9, "{:?}", m.mass_matrix);
    assert!(m.bias.max_relative <= 1e-9, "{:?}", m.bias);
    assert!(
        m.gravity_torque.max_relative <= 1e-9,
        "{:?}",
        m.gravity_torque
    );
    // The step is affine in the torque (no guard switching between probes), and the
    // matrix it solves with is M + h·C_R with C_R as written out in the module; this is
    // limited by forming (N − M)/h, so only to 1e-6.
    assert!(m.affinity_residual <= 1e-12, "{}", m.affinity_residual);
    assert!(
        m.coriolis_matrix.max_relative <= 1e-6,
        "{:?}",
        m.coriolis_matrix
    );
    // Reading b naively from one step is off by the scheme's h·C_R·q̈, first order in h:
    // this is what the identification removes.
    let half = dynamics::model_terms(
        &robot,
        &DynamicsSettings {
            dt: 0.5e-3,
            ..settings.clone()
        },
    )
    .expect("model terms at 0.5 ms");
    let (full, halved) = (
        m.bias_single_step.max_relative,
        half.bias_single_step.max_relative,
    );
    println!("one-step b error: {full:.3e} at 1 ms, {halved:.3e} at 0.5 ms");
    assert!(full > 1e-3, "{full}");
    assert!((1.8..=2.2).contains(&(full / halved)), "{full} / {halved}");
    assert!(half.bias.max_relative <= 1e-9, "{:?}", half.bias);
}

#[test]
fn accelerations_from_rest_are_exact_and_in_motion_follow_the_scheme() {
    // Measured (1 ms, g = 9.81): from rest 3.1e-15; in motion 2.76e-2 against the
    // textbook, 1.1e-13 against (M + h·C_R)⁻¹(Γ − b − g).
    let robot = Robot::default();
    let settings = DynamicsSettings::default();
    let a = dynamics::accelerations(&robot, &settings).expect("accelerations");
    println!("{a:#?}");
    assert!(a.from_rest.max_relative <= 1e-9, "{:?}", a.from_rest);
    assert!(
        a.in_motion_residual.max_relative <= 1e-9,
        "{:?}",
        a.in_motion_residual
    );
    // The discrepancy is real, of the size the scheme predicts, and first order in h.
    assert!(a.in_motion.max_relative > 1e-3, "{:?}", a.in_motion);
    assert!((a.in_motion.max_relative - a.in_motion_expected).abs() <= 1e-9);
    let half = dynamics::accelerations(
        &robot,
        &DynamicsSettings {
            dt: 0.5e-3,
            ..settings
        },
    )
    .expect("accelerations at 0.5 ms");
    let ratio = a.in_motion.max_relative / half.in_motion.max_relative;
    assert!((1.8..=2.2).contains(&ratio), "ratio {ratio}");
}

#[test]
fn a_control_sample_is_k_scheme_substeps_and_k_times_closer_to_exact() {
    // Reference: dynamics::substepped_scheme_step (k written-out scheme steps of h/k)
    // and the exact mean acceleration over the sample (RK4, 64 steps, torque held).
    // Measured (1 ms, 16 substeps, 200 states): against the scheme 1e-13; against the
    // exact mean 1.6e-3 with 16 substeps, 2.6e-2 with one.
    let robot = Robot::default();
    let settings = DynamicsSettings::default();
    assert_eq!(settings.substeps, DEFAULT_SUBSTEPS);
    let a = dynamics::accelerations(&robot, &settings).expect("accelerations");
    println!(
        "sample: residual {:.2e}, error {:.3e} ({} substeps), {:.3e} (1 substep)",
        a.sample_residual.max_relative,
        a.sample_error.max_relative,
        a.substeps,
        a.sample_error_one_substep.max_relative
    );
    assert_eq!(a.substeps, DEFAULT_SUBSTEPS);
    assert!(
        a.sample_residual.max_relative <= 1e-9,
        "{:?}",
        a.sample_residual
    );
    let gain = a.sample_error_one_substep.max_relative / a.sample_error.max_relative;
    let k = DEFAULT_SUBSTEPS as f64;
    assert!((0.8 * k..=1.2 * k).contains(&gain), "gain {gain}");
    let bad = DynamicsSettings {
        substeps: 0,
        ..settings
    };
    let err = dynamics::accelerations(&robot, &bad).unwrap_err();
    assert!(err.to_string().starts_with("substeps:"), "{err}");
}

#[test]
fn scheme_step_reproduces_the_engine_trajectory() {
    // Reference: dynamics::scheme_step, the written-out Rapier step. Over 1 s of the
    // torque profile and of the swing, the engine and the replica agree to round-off.
    let robot = Robot::default();
    let settings = DynamicsSettings::default();
    let dt = 1e-3;
    for profile in Profile::ALL {
        let g = profile.gravity(&settings);
        let q0 = settings.start_q;
        for substeps in [1, DEFAULT_SUBSTEPS] {
            let mut engine = Engine::new(&robot, &[], q0, dt, g)
                .and_then(|e| e.with_substeps(substeps))
                .expect("engine");
            let (mut q, mut qd) = (q0, Vector2::zeros());
            for k in 0..1000 {
                let tau = profile.torque(k as f64 * dt);
                engine.step(&tau);
                let s = State { q, qd, tau };
                (q, qd) = if substeps == 1 {
                    dynamics::scheme_step(&robot, &q, &qd, &tau, g, dt)
                } else {
                    dynamics::substepped_scheme_step(&robot, &s, g, dt, substeps)
                };
            }
            let diff = (engine.q() - q).norm() + (engine.qd() - qd).norm();
            println!(
                "{}, {substeps} substeps: engine against the written-out scheme after 1 s: {diff:.2e}",
                profile.name()
            );
            assert!(diff <= 1e-9, "{}: {diff:e}", profile.name());
        }
    }
}

#[test]
fn trajectories_converge_at_first_order() {
    // Measured: torque profile 3.5e-4 → 2.2e-5 rad, order 0.996; swing 2.1e-2 → 1.4e-3
    // rad, order 0.998; RK4 reference errors ≤ 1.3e-13 rad.
    let robot = Robot::default();
    let settings = DynamicsSettings::default();
    for profile in Profile::ALL {
        let c = dynamics::convergence(&robot, profile, &settings).expect("convergence");
        println!("{c:?}");
        assert_eq!(c.dts, vec![2e-3, 1e-3, 0.5e-3, 0.25e-3, 0.125e-3]);
        assert!(
            (0.9..=1.1).contains(&c.order),
            "{}: order {}",
            profile.name(),
            c.order
        );
        for o in &c.pairwise_orders {
            assert!(
                (0.9..=1.1).contains(o),
                "{}: {:?}",
                profile.name(),
                c.pairwise_orders
            );
        }
        let finest = c.errors.iter().copied().fold(f64::INFINITY, f64::min);
        let reference = c.reference_errors.iter().copied().fold(0.0, f64::max);
        assert!(
            reference <= 1e-6 * finest,
            "reference {reference:e}, finest {finest:e}"
        );
        assert!(c.moved > 0.1, "the arm moves: {}", c.moved);
        // k substeps per sample divide the first-order error by k.
        assert_eq!(c.substeps, DEFAULT_SUBSTEPS);
        let k = c.substeps as f64;
        for (one, many) in c.errors_one_substep.iter().zip(&c.errors) {
            let gain = one / many;
            assert!((0.8 * k..=1.2 * k).contains(&gain), "gain {gain}");
        }
    }
}

#[test]
fn free_motion_energy_has_a_first_order_gain_and_no_upward_drift() {
    // Run with the default 16 substeps per sample; the numbers quoted below are those
    // of one substep (`trajred dynamics` with `[engine] substeps_per_sample = 1`), and
    // 16 substeps divide them by 16. The ratios asserted hold for both.
    // The issue asks that the free-motion energy never rise above its start by more than
    // 1e-9 relative. Rapier's scheme does not meet that at any step of the ladder, and
    // no honest way of measuring it does (see the module docs of trajred::report::dynamics):
    // measured at the engine's state the energy peaks 1.19e-3 above E0 at 1 ms (0.36 s
    // in), and with the half-step-consistent midpoint measure 1.02e-3; both halve with
    // dt. This is the O(h) energy error of semi-implicit Euler with a q-dependent M, not
    // of Rapier's particular C_R: written out with the exact ∂b/∂q̇ instead, the scheme
    // rises as much (1.2e-3 at 1 ms); with no implicit term at all the energy grows
    // steadily (+1.6 % after 10 s). What does hold, and is asserted: the gain is first order in dt,
    // the energy never exceeds E0 after the first second, and it ends below E0 (the
    // implicit Coriolis term dissipates, −2.3 % after 10 s at 1 ms).
    let robot = Robot::default();
    let settings = DynamicsSettings::default();
    let e = dynamics::energy_drift(&robot, &settings).expect("energy");
    println!("{e:#?}");
    assert_eq!(e.rows.len(), 5);
    for row in &e.rows {
        assert!(row.peak_gain > 0.0, "the known early gain is gone: {row:?}");
        // O(δ) with the substep δ = dt/k: 1.49e-4 at 2 ms with 16 substeps.
        let substep = row.dt / e.substeps as f64;
        assert!(
            row.peak_gain <= 1.5 * substep,
            "gain {} above 1.5·δ/s at dt = {}",
            row.peak_gain,
            row.dt
        );
        assert!(row.peak_gain_midpoint > 0.5 * row.peak_gain, "{row:?}");
        assert!(row.peak_gain_after_1s < 0.0, "above E0 after 1 s: {row:?}");
        assert!(row.final_change < 0.0, "net gain: {row:?}");
    }
    for w in e.rows.windows(2) {
        let gain = w[0].peak_gain / w[1].peak_gain;
        let loss = w[0].final_change / w[1].final_change;
        assert!((1.8..=2.2).contains(&gain), "gain ratio {gain}");
        assert!((1.8..=2.2).contains(&loss), "loss ratio {loss}");
    }
}

#[test]
fn model_mismatch_up_to_20_percent_never_touches() {
    // Measured with the default gains (20 rad/s) and 16 engine substeps: no contact
    // anywhere; final errors 1.2–2.5 mm at ±20 % (1.8–2.5 mm at 0.8, 1.2–1.5 mm at
    // 1.2; with one substep 1.6–2.3 and 1.3–1.7 mm: the old engine's bias offset part
    // of an underestimated model), 0.01–0.013 mm with the exact model; fig1f stays
    // blocked, ≤ 1 mm from its stop point.
    let scenarios = built_ins();
    let rows = dynamics::mismatch(&scenarios, &[0.8, 0.9, 1.1, 1.2]).expect("mismatch runs");
    assert_eq!(rows.len(), scenarios.len() * 4);
    for r in &rows {
        println!(
            "{:<6} × {:.1}: {:<8} final {:.3} mm, goal {:.3} mm, peak tracking {:.3} mm, clearance {:.2} mm, contact {}",
            r.scenario,
            r.scale,
            r.outcome.name(),
            r.final_error * 1e3,
            r.goal_error * 1e3,
            r.peak_tracking_error * 1e3,
            r.min_clearance * 1e3,
            r.contact_steps
        );
        assert_eq!(r.contact_steps, 0, "{r:?}");
        // A missed row says what failed, and only a missed row.
        assert_eq!(
            r.outcome == Outcome::Missed,
            !r.missed_by.is_empty(),
            "{r:?}"
        );
        if r.outcome == Outcome::Missed && r.final_error <= 1e-3 {
            assert!(r.missed_by.starts_with("speed "), "{r:?}");
        }
        assert!(r.min_clearance > 0.0, "{r:?}");
        assert!(r.goal_error < 5e-3, "{r:?}");
        if r.scenario == "fig1f" {
            assert_eq!(r.outcome, Outcome::Blocked);
        } else {
            assert!(r.final_error < 5e-3, "{r:?}");
        }
    }
}

#[test]
fn single_state_matches_model_and_scheme() {
    // Reference: Robot's eq. 1 terms and dynamics::scheme_acceleration.
    let robot = Robot::default();
    let rest = State {
        q: Vector2::new(0.3, 1.1),
        qd: Vector2::zeros(),
        tau: Vector2::new(0.2, -0.1),
    };
    let s = dynamics::single_state(&robot, &rest, 9.81, 1e-3).expect("single state");
    let rel = (s.qdd_engine - s.qdd_analytic).norm() / s.qdd_analytic.norm();
    assert!(rel <= 1e-9, "from rest: {rel:e}");
    assert_eq!(s.mass_matrix, robot.mass_matrix(&rest.q));
    assert_eq!(s.gravity_torque, robot.gravity(&rest.q, 9.81));
    let moving = State {
        qd: Vector2::new(2.0, -3.0),
        ..rest
    };
    let s = dynamics::single_state(&robot, &moving, 9.81, 1e-3).expect("single state");
    let rel = (s.qdd_engine - s.qdd_scheme).norm() / s.qdd_analytic.norm();
    assert!(rel <= 1e-9, "in motion, against the scheme: {rel:e}");
    let bad = State {
        q: Vector2::new(f64::NAN, 0.0),
        ..rest
    };
    assert!(dynamics::single_state(&robot, &bad, 9.81, 1e-3).is_err());
}

#[test]
fn report_is_deterministic_and_every_writer_renders_it() {
    let robot = Robot::default();
    let settings = DynamicsSettings {
        states: 8,
        ladder: vec![2e-3, 1e-3],
        horizon: 0.2,
        energy_duration: 0.5,
        mismatch_scales: vec![0.9],
        ..DynamicsSettings::default()
    };
    let scenarios = vec![built_ins().remove(0)];
    let a = dynamics::report(&robot, &scenarios, &settings).expect("report");
    let b = dynamics::report(&robot, &scenarios, &settings).expect("report");
    let json = output::dynamics::json::report(&a);
    assert_eq!(
        json,
        output::dynamics::json::report(&b),
        "same input, same bytes"
    );
    assert!(json.contains("\"bias\"") && json.contains("\"error_rad\""));
    let text = output::dynamics::table::report(&a);
    for section in [
        "1. Model terms",
        "2. Accelerations",
        "3. Trajectories",
        "4. Model mismatch",
    ] {
        assert!(text.contains(section), "missing {section}");
    }
    let svg = output::dynamics::svg::error_vs_dt(&a.convergence);
    assert!(svg.starts_with("<svg") && svg.ends_with("</svg>\n"));
    assert_eq!(svg.matches("<polyline").count(), 2, "one line per profile");
    assert!(!svg.contains("NaN") && !svg.contains("inf"));

    let bad = DynamicsSettings {
        ladder: vec![1e-3, 2e-3],
        ..DynamicsSettings::default()
    };
    let err = dynamics::report(&robot, &scenarios, &bad).unwrap_err();
    assert!(err.to_string().starts_with("ladder:"), "{err}");
}

fn trajred(args: &[&str]) -> std::process::Output {
    common::bin().args(args).output().expect("the binary runs")
}

/// The two numbers of `"key": [a, b]` in a JSON text.
fn json_pair(text: &str, key: &str) -> [f64; 2] {
    let start = text.find(&format!("\"{key}\": [")).expect(key) + key.len() + 5;
    let end = start + text[start..].find(']').expect("closing bracket");
    let v: Vec<f64> = text[start..end]
        .split(',')
        .map(|x| x.trim().parse().expect("a number"))
        .collect();
    [v[0], v[1]]
}

#[test]
fn cli_prints_a_single_state_as_json() {
    let out = trajred(&[
        "dynamics",
        "--state",
        "0.3,1.1,2,-3",
        "--torque",
        "0.2,-0.1",
        "--gravity",
        "9.81",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).expect("UTF-8");
    // The same code path as the library call, with the built-in `free` scenario's arm
    // and dt (1 ms).
    let state = State {
        q: Vector2::new(0.3, 1.1),
        qd: Vector2::new(2.0, -3.0),
        tau: Vector2::new(0.2, -0.1),
    };
    let s = dynamics::single_state(&Robot::default(), &state, 9.81, 1e-3).expect("state");
    assert_eq!(text, output::dynamics::json::single_state(&s));
    for key in [
        "M_kgm2",
        "b_nm",
        "g_nm",
        "qdd_analytic_radps2",
        "qdd_engine_radps2",
    ] {
        assert!(text.contains(&format!("\"{key}\"")), "missing {key}");
    }
    let engine = json_pair(&text, "qdd_engine_radps2");
    let scheme = json_pair(&text, "qdd_scheme_radps2");
    let analytic = json_pair(&text, "qdd_analytic_radps2");
    let norm = |v: [f64; 2]| v[0].hypot(v[1]);
    let rel = norm([engine[0] - scheme[0], engine[1] - scheme[1]]) / norm(analytic);
    assert!(rel <= 1e-9, "{rel:e}");
    assert_eq!(
        json_pair(&text, "g_nm"),
        [s.gravity_torque[0], s.gravity_torque[1]]
    );
}

#[test]
fn cli_rejects_bad_arguments_with_status_2() {
    let cases: [&[&str]; 8] = [
        &["dynamics", "--state", "1,2,3"],
        &["dynamics", "--state", "a,b,c,d"],
        &["dynamics", "--state", "0,0,inf,0"],
        &["dynamics", "--state"],
        &["dynamics", "--torque", "1,2"],
        &["dynamics", "--gravity", "-1"],
        &["dynamics", "--bogus"],
        &["dynamics", "--scenario", "no/such/file.toml"],
    ];
    for args in cases {
        let out = trajred(args);
        let err = String::from_utf8_lossy(&out.stderr);
        println!("{args:?}: {}", err.trim_end());
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(out.stdout.is_empty(), "{args:?} printed to stdout");
        assert_eq!(err.lines().count(), 1, "{args:?}: one line");
        assert!(err.starts_with("trajred: error: "), "{err}");
    }
}

#[test]
fn cli_report_writes_its_files() {
    let dir = common::scratch("cli");
    let out = trajred(&[
        "dynamics",
        "--json",
        "--out",
        dir.to_str().expect("UTF-8 path"),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json = std::fs::read(dir.join("dynamics.json")).expect("dynamics.json");
    assert_eq!(out.stdout, json, "--json prints exactly dynamics.json");
    let text = std::fs::read_to_string(dir.join("dynamics.txt")).expect("dynamics.txt");
    assert!(text.contains("4. Model mismatch"));
    let svg = std::fs::read_to_string(dir.join("error_vs_dt.svg")).expect("error_vs_dt.svg");
    assert!(svg.starts_with("<svg"));
    let names: Vec<String> = std::fs::read_dir(&dir)
        .expect("dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 3, "no temporary files left: {names:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
