//! Per-link torque limits (`robot.links[i].torque_limit_nm`) are hard: the motor
//! applies at most the limit. A run whose joint's commanded torque exceeds its link's
//! limit gets a `!` in the console table (whose peak cell shows `peak/limit`) and a
//! footnote, and `summary.json` says per link the peak, the limit and whether it was
//! exceeded. A limit the run never reaches changes nothing of its motion.

use trajred::report::output;
use trajred::run as episode;
use trajred::scenario::Scenario;

use crate::common;

/// The built-in `fig1c` (peak 4.18 N·m, on joint 1, on today's engine: README table) with the
/// given `[[robot.links]]` limits, in N·m.
///
/// The plan keeps a set limit (with 1 % inside it), so the commanded torque exceeds a
/// limit only through the feedback: every run here has a seeded torque disturbance of
/// 0.2 N·m ([`NOISE_NM`]), under which a 4.4 N·m limit on joint 1 is exceeded.
fn fig1c_with(limits: [Option<f64>; 2]) -> Scenario {
    let mut text = common::built_in_text("fig1c").to_string();
    for l in limits {
        text.push_str("\n[[robot.links]]\n");
        if let Some(x) = l {
            text.push_str(&format!("torque_limit_nm = {x}\n"));
        }
    }
    let mut s = common::parse("fig1c.toml", &text);
    s.stress.torque_noise = NOISE_NM;
    s
}

/// The torque disturbance of every run here (σ, N·m).
const NOISE_NM: f64 = 0.2;

/// The limit on joint 1 that the disturbed runs exceed (N·m): above fig1c's planned
/// peak of 4.308 N·m by less than the disturbance.
const LIMIT_NM: f64 = 4.4;

#[test]
fn a_limit_below_the_peak_is_flagged_in_the_table_and_the_summary() {
    let free = episode::run(&fig1c_with([None, None])).expect("run");
    let limited = episode::run(&fig1c_with([Some(LIMIT_NM), Some(1000.0)])).expect("run");
    // The motor saturates: the motion differs, and the applied torque keeps the limit.
    assert_ne!(free.rows, limited.rows);
    assert!(limited
        .rows
        .iter()
        .all(|r| r.tau_applied[0].abs() <= LIMIT_NM));
    // A limit above every torque of the run changes nothing of its motion.
    let loose = episode::run(&fig1c_with([Some(1000.0), None])).expect("run");
    assert_eq!(free.rows, loose.rows);
    let torques = output::table::link_torques(&limited);
    // The overall peak is the larger of the two joints' peaks.
    assert_eq!(torques[0].peak.max(torques[1].peak), limited.peak_torque);
    // Joint 1 carries the motion (4.3 N·m planned), joint 2 little (0.13 N·m).
    assert!(
        torques[0].peak > LIMIT_NM && torques[1].peak < 1000.0,
        "{torques:?}"
    );
    assert!(torques[0].exceeded && !torques[1].exceeded, "{torques:?}");

    let table = output::table::render(&[(limited.clone(), 0.0)]);
    print!("{table}");
    let row = table.lines().nth(1).expect("row");
    assert!(
        row.contains(&format!("{:.2}/{LIMIT_NM}!", limited.peak_torque)),
        "{row}"
    );
    assert!(table.contains("fig1c link 1:"), "{table}");
    assert!(table.contains(&format!("> {LIMIT_NM} N·m")), "{table}");
    assert!(!table.contains("link 2:"), "{table}");
    let plain = output::table::render(&[(free.clone(), 0.0)]);
    assert!(!plain.contains('!'), "{plain}");

    let json = output::json::summary(&[(&limited, "fig1c.csv".into())]);
    let block = json.split("\"link_torques\"").nth(1).expect("link_torques");
    let block = &block[..block.find(']').expect("end of list")];
    assert!(block.contains("\"torque_limit_nm\": 1000,"), "{block}");
    assert!(
        block.contains(&format!("\"torque_limit_nm\": {LIMIT_NM},")),
        "{block}"
    );
    assert_eq!(
        block.matches("\"exceeds_limit\": false").count(),
        1,
        "{block}"
    );
    assert_eq!(
        block.matches("\"exceeds_limit\": true").count(),
        1,
        "{block}"
    );
    let json = output::json::summary(&[(&free, "fig1c.csv".into())]);
    assert_eq!(json.matches("\"torque_limit_nm\": null").count(), 2);
    assert_eq!(json.matches("\"exceeds_limit\": true").count(), 0);
}
