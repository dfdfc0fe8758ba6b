//! Via points on n-link arms: the task through `[[via]]` at its times (eqs. 15–17's
//! targets), judged as for two links (met within the position tolerance and the via
//! velocity tolerance at the via's sample; a run that misses one is not reached).

use serde_json::Value;
use trajred::model::chain::Chain;
use trajred::run::{run_chain, Outcome, VIA_VELOCITY_TOLERANCE_MPS};
use trajred::scenario::{ChainRun, CHAIN_BUILT_IN};

use crate::common;
use common::{bin, scratch};

/// `text` with a via point at `time` (s) and `position` (m).
fn with_via(text: &str, time: f64, position: nalgebra::Point2<f64>) -> String {
    format!(
        "{text}\n[[via]]\ntime_s = {time}\nposition_m = [{}, {}]\n",
        position.x, position.y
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
fn three_link_passes_a_via_point_off_its_straight_path() {
    let s = ChainRun::from_toml("three_link.toml", three_link_text()).unwrap();
    let mid = s.start_position() + 0.5 * (s.target - s.start_position());
    let via = mid + nalgebra::Vector2::new(0.0, 0.05);
    let text = with_via(three_link_text(), 0.3, via);
    let s = ChainRun::from_toml("three_link_via.toml", &text).unwrap();
    assert_eq!(s.vias.len(), 1);
    let e = run_chain(&s).unwrap();
    let v = &e.vias[0];
    println!(
        "via: {:.3e} m, {:.3e} m/s off at {} s; target {:.3e} m",
        v.position_error, v.velocity_error, v.time, e.final_error
    );
    assert_eq!(e.outcome, Outcome::Reached, "{:.3e} m", e.final_error);
    assert!(v.met && v.position_error <= 1e-4, "{v:?}");
    // The straight run misses that point by 5 cm at 0.3 s: the via is what moved it.
    let straight = run_chain(&ChainRun::from_toml("t.toml", three_link_text()).unwrap()).unwrap();
    let j = (0.3 / s.arm.dt).round() as usize;
    assert!((straight.rows[j].x - via).norm() > 0.04);
    // `trajred run` writes it into summary.json as the two-link run does.
    let dir = scratch("chain_via");
    let file = dir.join("three_link_via.toml");
    std::fs::write(&file, &text).unwrap();
    let out = bin()
        .arg("run")
        .arg(&file)
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out/summary.json")).unwrap())
            .unwrap();
    let entry = &summary["scenarios"][0]["via"][0];
    assert_eq!(entry["met"], Value::Bool(true), "{entry}");
    assert_eq!(entry["time_s"].as_f64(), Some(0.3));
}

#[test]
fn random_n_link_scenes_with_a_via_point_meet_it_and_reach() {
    // Seeded random 3- to 6-link scenes (crate::chain_run::random_scene: random links,
    // start, target 10-40 cm away, gravity on and off, random joint task), each with a
    // via point at 30-70 % of T, up to 6 cm off the straight start-target line.
    let mut rng = common::Rng::new(29);
    let mut table = Vec::new();
    for n in 3..=6 {
        let mut made = 0;
        while made < 4 {
            let text = crate::chain_run::random_scene(&mut rng, n, made % 2 == 1);
            let s = ChainRun::from_toml("random.toml", &text).unwrap();
            let f = rng.uniform(0.3, 0.7);
            let time = (f * s.duration / s.arm.dt).round() * s.arm.dt;
            let line = s.target - s.start_position();
            let side = nalgebra::Vector2::new(-line.y, line.x).normalize();
            let via = s.start_position() + f * line + rng.uniform(-0.06, 0.06) * side;
            let text = with_via(&text, (time * 1e6).round() / 1e6, via);
            let Ok(s) = ChainRun::from_toml("random_via.toml", &text) else {
                continue; // out of the workspace: drawn again
            };
            made += 1;
            let e = run_chain(&s).unwrap();
            let v = &e.vias[0];
            let chain: Chain = s.arm.chain;
            let fk = e
                .rows
                .iter()
                .map(|r| (chain.tip(&r.q) - r.x).norm())
                .fold(0.0, f64::max);
            table.push(format!(
                "| {n} | {} | {} | {:.2} | {:.3} | {:.3} | {:.3} |",
                s.joint_task.task.name(),
                if s.arm.gravity > 0.0 { "on" } else { "off" },
                time,
                1e3 * v.position_error,
                1e3 * v.velocity_error,
                1e3 * e.final_error
            ));
            assert_eq!(e.outcome, Outcome::Reached, "n = {n}\n{text}");
            assert!(v.met, "n = {n}: {v:?}\n{text}");
            assert!(v.velocity_error <= VIA_VELOCITY_TOLERANCE_MPS);
            assert!(fk <= 1e-6, "n = {n}: fk {fk:.3e} m");
        }
    }
    println!("| links | joint task | gravity | via time s | via error mm | via speed error mm/s | target error mm |");
    println!("|---|---|---|---|---|---|---|");
    println!("{}", table.join("\n"));
}
