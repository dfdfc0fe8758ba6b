//! `NAME.html` of an n-link run (3 to 6 links): the viewer page of [`super::html`]
//! drawing every link.
//!
//! The page is the two-link page's, with the same controls, world view, whole-arm inset
//! and data blob, except:
//! - `series` has one `q{i}_rad` column per link (`q1_rad … qn_rad`); `filter_active`
//!   is 1 where the n-link safety filter changed the torque (the CSV's column, drawn as
//!   the two-link page draws it: dots on the path); `obstacle_tracks` as the two-link
//!   page has them ([`super::chain_moving::tracks`], all `null` in a static scene);
//!   `vias` the file's via points, as on the two-link page;
//! - `summary` is the run's n-link `summary.json` entry ([`super::chain::episode`]);
//! - `initial_plan_m` is the plan the run followed (`x_plan, y_plan` of samples
//!   `0..=N`: the n-link plan is fixed before motion);
//! - the time-series figure is the two-link run's four panels with one torque curve
//!   per joint (`τ1 … τn`, [`super::series::chain_figure`]);
//! - the script is `viewer.js` with its two-link pieces ([`CHAIN_EDITS`]) replaced by
//!   loops over the links, so the link capsules are `#link1 … #linkn`, the joints
//!   `data-joints-m` of `#arm` are the base, the `n − 1` joints between links and the
//!   tip, and `window.trajred.pose()` returns them. The two-link page keeps the script
//!   as it is, byte for byte.

use super::html::{page_text, Page, SCRIPT};
use super::series;
use crate::run::{ChainEpisode, ChainRow};
use serde_json::{json, Map, Value};

/// The two-link pieces of `viewer.js` and what an n-link page has in their place: each
/// piece occurs exactly once in the script (a test checks it).
pub const CHAIN_EDITS: [(&str, &str); 7] = [
    (
        "var l1 = robot.links[0].length_m, l2 = robot.links[1].length_m;",
        "var lengths = robot.links.map(function (k) { return k.length_m; });",
    ),
    (
        "var links = [1, 2].map(function (k) {",
        "var links = robot.links.map(function (_, i) { return i + 1; }).map(function (k) {",
    ),
    (
        "var dots = [0, 1, 2].map(function () {",
        "var dots = [0].concat(lengths).map(function () {",
    ),
    (
        "var reach = 1.05 * (l1 + l2) + Math.max(robot.links[0].radius_m, robot.links[1].radius_m);",
        "var reach = 1.05 * lengths.reduce(function (a, b) { return a + b; }, 0) +\n    \
         Math.max.apply(null, robot.links.map(function (k) { return k.radius_m; }));",
    ),
    (
        "  var q1 = S.q1_rad[j], q2 = S.q2_rad[j];
  var e = [base[0] + l1 * Math.cos(q1), base[1] + l1 * Math.sin(q1)];
  var tip = [e[0] + l2 * Math.cos(q1 + q2), e[1] + l2 * Math.sin(q1 + q2)];
  return [base.slice(), e, tip];",
        "  var p = base.slice(), a = 0, out = [p];
  for (var k = 0; k < lengths.length; k++) {
    a += S[\"q\" + (k + 1) + \"_rad\"][j];
    p = [p[0] + lengths[k] * Math.cos(a), p[1] + lengths[k] * Math.sin(a)];
    out.push(p);
  }
  return out;",
    ),
    (
        "for (var k = 0; k < 2; k++) {",
        "for (var k = 0; k < links.length; k++) {",
    ),
    ("for (k = 0; k < 3; k++) {", "for (k = 0; k < dots.length; k++) {"),
];

/// The viewer script of an n-link page: `SCRIPT` with [`CHAIN_EDITS`] made.
pub fn chain_script() -> String {
    CHAIN_EDITS
        .iter()
        .fold(SCRIPT.to_string(), |s, (two, n)| s.replacen(two, n, 1))
}

/// The page's data (see the module docs).
fn data(e: &ChainEpisode, csv: &str) -> Value {
    let n = e.scenario.arm.chain.n();
    let column = |f: &dyn Fn(&ChainRow) -> f64| -> Value {
        e.rows.iter().map(f).collect::<Vec<f64>>().into()
    };
    let mut series = Map::new();
    series.insert("t_s".into(), column(&|r| r.t));
    for i in 0..n {
        series.insert(format!("q{}_rad", i + 1), column(&|r| r.q[i]));
    }
    series.insert("x_m".into(), column(&|r| r.x.x));
    series.insert("y_m".into(), column(&|r| r.x.y));
    series.insert("x_plan_m".into(), column(&|r| r.x_plan.x));
    series.insert("y_plan_m".into(), column(&|r| r.x_plan.y));
    series.insert("clearance_m".into(), column(&|r| r.clearance));
    series.insert(
        "filter_active".into(),
        column(&|r| f64::from(u8::from(r.filter_active))),
    );
    let plan: Vec<[f64; 2]> = e
        .rows
        .iter()
        .take(e.scenario.samples + 1)
        .map(|r| [r.x_plan.x, r.x_plan.y])
        .collect();
    json!({
        "format": "trajred viewer data 1",
        "summary": super::chain::episode(e, csv),
        "initial_plan_m": plan,
        "series": series,
        "obstacle_tracks": super::chain_moving::tracks(e),
        "vias": e.scenario.vias.iter().map(|v| json!({
            "time_s": v.time,
            "position_m": [v.position.x, v.position.y],
        })).collect::<Vec<_>>(),
    })
}

/// The page of the n-link run `e`, whose CSV is named `csv`.
pub fn chain_page(e: &ChainEpisode, csv: &str) -> String {
    page_text(&Page {
        name: &e.scenario.arm.name,
        description: &e.scenario.description,
        outcome: e.outcome.name(),
        samples: e.rows.len().saturating_sub(1),
        series: &series::chain_figure(e),
        trials_figure: "",
        data: &data(e, csv),
        script: &chain_script(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_two_link_piece_occurs_once_in_the_script() {
        for (two, _) in CHAIN_EDITS {
            assert_eq!(SCRIPT.matches(two).count(), 1, "{two}");
        }
        let s = chain_script();
        for (two, n) in CHAIN_EDITS {
            assert!(!s.contains(two) && s.contains(n), "{two}");
        }
        // Nothing of the two-link arm's lengths is left.
        assert!(!s.contains("l1") && !s.contains("l2") && !s.contains("q2_rad"));
    }
}
