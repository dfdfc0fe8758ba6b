//! `NAME.html`: a page that plays one run back. It needs no network: the run's data is a
//! JSON blob in the page, the drawing is inline SVG made by an inline script
//! (`viewer.js`), and the time-series figure ([`super::series`]) sits beside it.
//!
//! The page animates the arm (both links as capsules of their collision radius), the
//! obstacles, the plan sample in use (`x_plan`, `y_plan`) and the executed end-effector
//! path, with play/pause, a time slider, a speed choice and a cursor on the time
//! series. It shows the sample nearest to the chosen time (`t_j = j·dt`).
//!
//! The data blob (`<script type="application/json" id="trajred-data">`) holds:
//! - `summary`: the run's entry of `summary.json` (robot, obstacles, outcome, …); the
//!   obstacles are drawn from its `obstacles` descriptions;
//! - `initial_plan_m`: the plan at the start of motion, `[x, y]` per sample, m;
//! - `series`: one array per column, a value per sample: `t_s`, `q1_rad`, `q2_rad`,
//!   `x_m`, `y_m`, `x_plan_m`, `y_plan_m`, `clearance_m` (`null` when infinite),
//!   `filter_active` (0 or 1);
//! - `obstacle_tracks`: one entry per obstacle, `null` for a fixed one, or
//!   `{"t_s": [...], "center_m": [[x, y], ...]}` for one that moves (its shape is then
//!   drawn translated by `center(t) − center_m`, linearly interpolated), sampled every
//!   10 ms and at the last row. An obstacle is hidden outside `appear_s ≤ t ≤ vanish_s`
//!   (its `summary` entry).
//!
//! - `vias`: the scenario's via points, `{"time_s": …, "position_m": [x, y]}` each; the
//!   page draws each at its position with its time (`circle.via`, world m), and the
//!   executed end-effector at that time (`circle.via-actual`, shown once passed).
//!
//! The layout is responsive: the controls and the views wrap, the world view and the
//! time series shrink to the window (no sideways scroll at 900 px), and the whole-arm
//! inset (`#overview`, 200 px) stands under the world view, beside the legend.
//!
//! A run that learned across trials (`--trials K`, K > 1) also shows its error against
//! the trial (`<div id="trials">`, the figure of `NAME_trials.svg`) after the time
//! series, and its `summary` has the `trials` array.
//!
//! For tests, the page reads a time from its address (`NAME.html#t=0.3`) and shows that
//! sample paused; the drawn pose is in the DOM: the link capsules `#link1`, `#link2` are
//! `<line>` elements in world metres (the view flips y with a transform), and `#arm`
//! carries `data-sample`, `data-t-s` and `data-joints-m` (base, elbow, tip as `x,y`
//! triples in m). `window.trajred.pose()` returns the same joints.
//!
//! The page of an n-link run is [`super::chain_view`]'s, built on the same template
//! (`page_text`).

use super::{json, series};
use crate::run::{Episode, TrialRow};
use serde_json::{json, Value};

/// The viewer script of a two-link page (an n-link page's is derived from it,
/// [`super::chain_view`]).
pub(super) const SCRIPT: &str = include_str!("viewer.js");

const STYLE: &str = "body{font-family:sans-serif;margin:16px;color:#222}\
h1{font-size:18px;margin:0 0 4px}p{margin:0 0 8px;font-size:13px;color:#555}\
#controls{display:flex;flex-wrap:wrap;gap:10px;align-items:center;margin:6px 0 10px;font-size:13px}\
#slider{width:420px;max-width:60vw}#views{display:flex;flex-wrap:wrap;gap:16px;align-items:flex-start}\
#views-world{width:482px;max-width:100%}#world-row{display:flex;gap:12px;align-items:flex-start;margin-top:8px}\
#legend{flex:1;min-width:0;margin:0;font-size:12px}\
#world{border:1px solid #999;background:#fff;max-width:100%;height:auto}\
#overview{border:1px solid #999;background:#fff;max-width:100%;height:auto}\
#series{max-width:100%}#series svg{max-width:100%;height:auto}button{width:64px}";

/// The run's data for the page (see the module docs).
fn data(e: &Episode, csv: &str, trials: Option<&[TrialRow]>) -> Value {
    let summary_text = json::summary_with_trials(&[(e, csv.to_string())], &[trials]);
    let summary = serde_json::from_str::<Value>(&summary_text)
        .ok()
        .and_then(|mut v| v.get_mut("scenarios")?.get_mut(0).map(Value::take))
        .unwrap_or(Value::Null);
    let column = |f: fn(&crate::run::Row) -> f64| -> Value {
        e.rows.iter().map(f).collect::<Vec<f64>>().into()
    };
    let plan: Vec<[f64; 2]> = e.initial_plan.iter().map(|p| [p.x, p.y]).collect();
    json!({
        "format": "trajred viewer data 1",
        "summary": summary,
        "initial_plan_m": plan,
        "series": {
            "t_s": column(|r| r.t),
            "q1_rad": column(|r| r.q[0]),
            "q2_rad": column(|r| r.q[1]),
            "x_m": column(|r| r.x.x),
            "y_m": column(|r| r.x.y),
            "x_plan_m": column(|r| r.x_plan.x),
            "y_plan_m": column(|r| r.x_plan.y),
            "clearance_m": column(|r| r.clearance),
            "filter_active": column(|r| f64::from(u8::from(r.filter_active))),
        },
        "obstacle_tracks": tracks(e),
        "vias": e.scenario.vias.iter().map(|v| json!({
            "time_s": v.time,
            "position_m": [v.position.x, v.position.y],
        })).collect::<Vec<_>>(),
    })
}

/// The times (s) of an obstacle track: every 10 ms of a run's row times `times`
/// (rows `dt` s apart), and the last.
pub(super) fn track_times(times: impl ExactSizeIterator<Item = f64>, dt: f64) -> Vec<f64> {
    let every = ((0.01 / dt).round() as usize).max(1);
    let last = times.len().saturating_sub(1);
    times
        .enumerate()
        .filter(|(j, _)| j % every == 0 || *j == last)
        .map(|(_, t)| t)
        .collect()
}

/// Per obstacle, `null` when it is static, else its track (module doc).
fn tracks(e: &Episode) -> Value {
    let s = &e.scenario;
    let times = track_times(e.rows.iter().map(|r| r.t), s.dt);
    (0..s.obstacles.len())
        .map(|k| {
            let m = s.motion_of(k);
            if !m.motion.moves() {
                return Value::Null;
            }
            let centers: Vec<[f64; 2]> = times
                .iter()
                .map(|t| {
                    let c = s.described_position(k, *t);
                    [c.x, c.y]
                })
                .collect();
            json!({ "t_s": times, "center_m": centers })
        })
        .collect::<Vec<_>>()
        .into()
}

/// The page of `e`, whose CSV is named `csv`.
pub fn page(e: &Episode, csv: &str) -> String {
    page_with_trials(e, csv, None)
}

/// [`page`] of the last trial `e` of a run that learned across the trials `trials`:
/// with more than one, the page also shows the error against the trial
/// (`<div id="trials">`, [`super::trials::figure`]) and its summary has the `trials`
/// array; otherwise it is [`page`]'s text.
pub fn page_with_trials(e: &Episode, csv: &str, trials: Option<&[TrialRow]>) -> String {
    let trials = trials.filter(|t| t.len() > 1);
    let trials_figure = trials.map_or(String::new(), |t| {
        format!(
            "<div id=\"trials\">\n{}</div>\n",
            super::trials::figure(&e.scenario.name, t)
        )
    });
    page_text(&Page {
        name: &e.scenario.name,
        description: &e.scenario.description,
        outcome: e.outcome.name(),
        samples: e.rows.len().saturating_sub(1),
        series: &series::figure(e),
        trials_figure: &trials_figure,
        data: &data(e, csv, trials),
        script: SCRIPT,
    })
}

/// What a viewer page shows: the run's name, description and outcome, its last sample
/// index, the time-series figure and the trials figure (SVG text, or empty), the data
/// blob and the viewer script.
pub(super) struct Page<'a> {
    pub name: &'a str,
    pub description: &'a str,
    pub outcome: &'a str,
    pub samples: usize,
    pub series: &'a str,
    pub trials_figure: &'a str,
    pub data: &'a Value,
    pub script: &'a str,
}

/// The HTML text of a viewer page.
pub(super) fn page_text(p: &Page) -> String {
    // `<` only occurs inside JSON strings, where `\u003c` means the same: the blob then
    // cannot close its script element.
    let blob = p.data.to_string().replace('<', "\\u003c");
    let name = super::plot::escape(p.name);
    let description = super::plot::escape(p.description);
    let (samples, outcome, series, trials_figure, script) =
        (p.samples, p.outcome, p.series, p.trials_figure, p.script);
    format!(
        r#"<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>trajred: {name}</title>
<style>{STYLE}</style>
</head>
<body>
<h1>{name}: {outcome}</h1>
<p>{description}</p>
<div id="controls">
<button id="play" type="button">play</button>
<input id="slider" type="range" min="0" max="{samples}" step="1" value="0" aria-label="time">
<span id="time">t = 0.000 s</span>
<label>speed <select id="speed">
<option value="0.1">0.1×</option><option value="0.25">0.25×</option><option value="0.5">0.5×</option><option value="1" selected>1×</option><option value="2">2×</option>
</select></label>
</div>
<div id="views">
<div id="views-world">
<svg id="world" xmlns="http://www.w3.org/2000/svg" width="480" height="480"></svg>
<div id="world-row">
<svg id="overview" xmlns="http://www.w3.org/2000/svg" width="200" height="200"></svg>
<p id="legend"><span style="color:#d62728">— executed path</span> · <span style="color:#1f77b4">○ plan sample in use, ┄ its trace</span> · <span style="color:#8fb3d6">┄ plan at start of motion</span> · <span style="color:#ff7f0e">● safety filter acted</span> · <span style="color:#2ca02c">○ target</span> · <span style="color:#555">● obstacle</span> · <span style="color:#9467bd">● via point at its time, ○ the arm then</span> · left: the whole arm, red frame = the view above</p>
</div>
</div>
<div id="series">
{series}</div>
{trials_figure}</div>
<script type="application/json" id="trajred-data">{blob}</script>
<script type="module">
{script}</script>
</body>
</html>
"#
    )
}
