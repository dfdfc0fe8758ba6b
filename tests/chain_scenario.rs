//! n-link arms from scenario files: `[[robot.links]]` repeated n times and `[start]
//! q_rad` with n angles. A two-link file reads as the same chain as its `Robot`; a
//! 3-link file gives `trajred dynamics --state … --json` the chain model's M, b, g and
//! q̈ exactly, and the engine's q̈ beside it; a run of it reads its limits (and is
//! refused for its missing target only).

use serde_json::Value;
use trajred::model::chain::Chain;
use trajred::scenario::{ChainScenario, Scenario, BUILT_IN, NEEDS_TWO_LINKS, N_LINK_RUNS};

use crate::common;
use common::{bin, scratch};

const THREE: &str = "gravity_mps2 = 9.81
[start]
q_rad = [0.3, 0.8, -0.5]
[[robot.links]]
length_m = 1.0
com_m = 0.4
mass_kg = 1.2
inertia_kgm2 = 0.1
[[robot.links]]
length_m = 0.8
com_m = 0.3
mass_kg = 0.9
inertia_kgm2 = 0.06
joint_limits_rad = [-2.0, 2.0]
[[robot.links]]
length_m = 0.6
com_m = 0.2
mass_kg = 0.5
inertia_kgm2 = 0.02
torque_limit_nm = 4.0
";

#[test]
fn every_two_link_built_in_reads_as_its_robot() {
    for (name, text) in BUILT_IN {
        let s = Scenario::from_toml(name, text).unwrap();
        let c = ChainScenario::from_toml(name, text).unwrap();
        assert_eq!(c.chain, Chain::from_robot(&s.robot), "{name}");
        assert_eq!(&c.start_q.as_slice()[..2], s.start_q.as_slice(), "{name}");
        assert_eq!((c.dt, c.gravity), (s.dt, s.gravity), "{name}");
        assert_eq!(c.torque_limits, s.torque_limits.to_vec(), "{name}");
    }
}

#[test]
fn a_three_link_file_reads_with_its_limits_and_a_run_refuses_it() {
    let c = ChainScenario::from_toml("three.toml", THREE).unwrap();
    assert_eq!(c.chain.n(), 3);
    assert_eq!(c.torque_limits, vec![None, None, Some(4.0)]);
    assert_eq!(c.joint_limits, vec![None, Some([-2.0, 2.0]), None]);
    let e = Scenario::from_toml("three.toml", THREE).unwrap_err();
    assert_eq!(e.key, "robot.links");
    assert!(e.message.starts_with(N_LINK_RUNS), "{e}");
    // The chain's own checks come first.
    let bad = THREE.replace("q_rad = [0.3, 0.8, -0.5]", "q_rad = [0.3, 0.8]");
    let e = Scenario::from_toml("three.toml", &bad).unwrap_err();
    assert!(
        e.key == "start.q_rad" && e.message.contains("3 links"),
        "{e}"
    );
    let bad = THREE.replace("q_rad = [0.3, 0.8, -0.5]", "q_rad = [0.3, 0.0, 0.0]");
    let e = ChainScenario::from_toml("three.toml", &bad).unwrap_err();
    assert!(e.message.contains("singularity"), "{e}");
}

/// Equal to the last bits serde_json's float parsing keeps (it prints exactly, and
/// reads to within an ulp or so).
fn same(a: &[f64], b: &[f64]) {
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        assert!(
            (x - y).abs() <= 4.0 * f64::EPSILON * y.abs(),
            "{a:?} vs {b:?}"
        );
    }
}

fn numbers(v: &Value) -> Vec<f64> {
    match v {
        Value::Array(a) => a.iter().flat_map(numbers).collect(),
        Value::Number(x) => vec![x.as_f64().unwrap()],
        _ => panic!("{v}"),
    }
}

#[test]
fn dynamics_of_a_three_link_file_is_the_chain_model_and_the_engine() {
    let dir = scratch("chain_scenario");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("three.toml");
    std::fs::write(&file, THREE).unwrap();
    let state = "0.1,0.2,0.3,1,-1,0.5";
    let out = bin()
        .args([
            "dynamics",
            "--json",
            "--state",
            state,
            "--torque",
            "1,2,3",
            "--scenario",
        ])
        .arg(&file)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: Value = serde_json::from_slice(&out.stdout).unwrap();
    let c = ChainScenario::from_toml("three.toml", THREE).unwrap().chain;
    let q = Chain::joint_vector(&[0.1, 0.2, 0.3]);
    let qd = Chain::joint_vector(&[1.0, -1.0, 0.5]);
    let tau = Chain::joint_vector(&[1.0, 2.0, 3.0]);
    let m = c.mass_matrix(&q);
    let m3: Vec<f64> = (0..3)
        .flat_map(|r| (0..3).map(move |k| (r, k)))
        .map(|rk| m[rk])
        .collect();
    same(&numbers(&j["M_kgm2"]), &m3);
    same(&numbers(&j["b_nm"]), &c.bias(&q, &qd).as_slice()[..3]);
    same(&numbers(&j["g_nm"]), &c.gravity(&q, 9.81).as_slice()[..3]);
    let analytic = numbers(&j["qdd_analytic_radps2"]);
    same(
        &analytic,
        &c.forward_dynamics(&q, &qd, &tau, 9.81).as_slice()[..3],
    );
    let engine = numbers(&j["qdd_engine_radps2"]);
    let d: f64 = engine
        .iter()
        .zip(&analytic)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    let r: f64 = analytic.iter().map(|a| a * a).sum::<f64>().sqrt();
    // One substep of 1 ms at |q̇| ≤ 1 rad/s: O(h |q̇|), the scheme's first-order term.
    assert!(d / r < 1e-2 && d > 0.0, "engine {engine:?} vs {analytic:?}");
    for (args, phrase) in [
        (&["--state", "1,2,3,4"][..], "6 numbers"),
        (
            &["--state", state, "--torque", "1,2"][..],
            "--torque 3 numbers",
        ),
        (&[][..], "single states"),
    ] {
        let out = bin()
            .arg("dynamics")
            .args(args)
            .arg("--scenario")
            .arg(&file)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.lines().count() == 1 && err.contains(phrase),
            "{args:?}: {err}"
        );
    }
    // An n-link run takes its limits now: the file is refused for its missing target
    // only.
    let out = bin().arg("run").arg(&file).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.lines().count() == 1 && err.contains("target") && !err.contains(NEEDS_TWO_LINKS),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
