//! `NAME_series.svg`: one run against time, four stacked panels on a shared time axis:
//! the arm's clearance to the obstacles (mm, with the safety filter's distance dashed),
//! the tracking error `‖x − x_plan‖` (mm), the joint torques `τ1, τ2` (N·m) and the
//! task-space command `ν` (m/s²). Bands (at least 2 px wide) mark the samples where the
//! safety filter changed the command; a dotted line marks `T`, the end of the motion.
//!
//! The root element carries the time axis' mapping (`data-t0-s`, `data-t1-s`,
//! `data-x0-px`, `data-x1-px`, `data-top-px`, `data-bottom-px`) so the viewer page
//! ([`super::html`]) can draw a time cursor over it.

use super::plot::{f2, finite_range, linear_ticks, Axes, Frame, Margins, Plot, Scale, Svg};
use crate::run::{ChainEpisode, Episode};

const WIDTH: f64 = 560.0;
/// Around the stack of panels; each panel is `PANEL` high, `GAP` apart, px.
const MARGINS: Margins = Margins::new(76.0, 16.0, 40.0, 70.0);
const PANEL: f64 = 104.0;
const GAP: f64 = 22.0;
/// Curve colours, in legend order (a two-link panel has at most two curves).
const COLORS: [&str; 6] = [
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#8c564b", "#e377c2",
];
/// Legend entries this far apart at most, px.
const LEGEND_STEP: f64 = 110.0;

/// One panel: its title with unit and its curves (legend name, one value per row in
/// the shown unit).
struct Panel {
    title: &'static str,
    curves: Vec<(String, Vec<f64>)>,
}

/// What the figure shows of one run: its name and outcome, the rows' times (s), the
/// four panels, the samples where the safety filter acted and how many, the safety
/// distance to mark (mm, when the filter is on), the sample time and `T` (s).
struct Series {
    title: String,
    times: Vec<f64>,
    panels: [Panel; 4],
    filter_active: Vec<bool>,
    filter_count: usize,
    safety_distance: Option<f64>,
    dt: f64,
    duration: f64,
}

/// The curve `name` of the values `f(row) · factor` over `rows`.
fn curve<R>(name: &str, rows: &[R], factor: f64, f: impl Fn(&R) -> f64) -> (String, Vec<f64>) {
    (
        name.to_string(),
        rows.iter().map(|r| f(r) * factor).collect(),
    )
}

/// Where a row of a run keeps what the figure shows.
struct Columns<R> {
    /// Whole-arm clearance, in m.
    clearance: fn(&R) -> f64,
    /// `‖x − x_plan‖`, in m.
    tracking: fn(&R) -> f64,
    /// Joints (count) and the torque of joint `i`, in N·m.
    torques: (usize, fn(&R, usize) -> f64),
    /// The command `ν`, in m/s².
    nu: fn(&R) -> (f64, f64),
}

/// The four panels of rows `rows`, read through `c`: clearance, tracking error, the
/// joint torques and the command `ν`.
fn panels<R>(rows: &[R], c: &Columns<R>) -> [Panel; 4] {
    let (clearance, tracking, (torques, tau), nu) = (c.clearance, c.tracking, c.torques, c.nu);
    [
        Panel {
            title: "clearance (mm)",
            curves: vec![curve("arm–obstacle", rows, 1e3, clearance)],
        },
        Panel {
            title: "tracking error (mm)",
            curves: vec![curve("‖x − x_plan‖", rows, 1e3, tracking)],
        },
        Panel {
            title: "torque (N·m)",
            curves: (0..torques)
                .map(|i| curve(&format!("τ{}", i + 1), rows, 1.0, |r| tau(r, i)))
                .collect(),
        },
        Panel {
            title: "command ν (m/s²)",
            curves: vec![
                curve("ν_x", rows, 1.0, |r| nu(r).0),
                curve("ν_y", rows, 1.0, |r| nu(r).1),
            ],
        },
    ]
}

/// The total height of the figure, px.
fn height() -> f64 {
    MARGINS.top + 4.0 * PANEL + 3.0 * GAP + MARGINS.bottom
}

/// The runs of consecutive samples where the safety filter acted, as (first, last) times.
fn interventions(times: &[f64], active: &[bool]) -> Vec<(f64, f64)> {
    let mut bands: Vec<(f64, f64)> = Vec::new();
    let mut open: Option<f64> = None;
    for (k, (&t, &a)) in times.iter().zip(active).enumerate() {
        match (a, open) {
            (true, None) => open = Some(t),
            (false, Some(t0)) => {
                bands.push((t0, times[k - 1]));
                open = None;
            }
            _ => {}
        }
    }
    if let (Some(t0), Some(&last)) = (open, times.last()) {
        bands.push((t0, last));
    }
    bands
}

/// What panel `k` shows, in its unit.
struct Span {
    /// Lowest and highest finite value, widened to `extra`; `None` when none is finite.
    range: Option<(f64, f64)>,
    /// The safety distance drawn on the clearance panel when the filter is on, in mm.
    extra: Option<f64>,
    /// The axis' ends: the range (or 0 to 1 without one; from at most 0 on the
    /// clearance and tracking panels) padded by 6 % of its length.
    axis: (f64, f64),
}

/// The span of panel `k` (`p`) of `s`.
fn span(s: &Series, k: usize, p: &Panel) -> Span {
    let values = p.curves.iter().flat_map(|(_, v)| v.iter().copied());
    let extra = if k == 0 { s.safety_distance } else { None };
    let range =
        finite_range(values).map(|(lo, hi)| extra.map_or((lo, hi), |d| (lo.min(d), hi.max(d))));
    let (lo, hi) = range.unwrap_or((0.0, 1.0));
    let lo = if k <= 1 { lo.min(0.0) } else { lo };
    let pad = 0.06 * (hi - lo).max(1e-9);
    Span {
        range,
        extra,
        axis: (lo - pad, hi + pad),
    }
}

/// Bands over the runs of samples where the safety filter acted, each widened by half
/// a sample `dt` (s) on both sides and at least 2 px wide.
fn draw_interventions(svg: &mut Svg, s: &Series, plot: &Plot) {
    let frame = plot.frame;
    for (t0, t1) in interventions(&s.times, &s.filter_active) {
        let (x0, x1) = (plot.px(t0 - 0.5 * s.dt), plot.px(t1 + 0.5 * s.dt));
        svg.put(format_args!(
            r##"<rect x="{}" y="{}" width="{}" height="{}" fill="#ff7f0e" fill-opacity="0.35"/>"##,
            f2(x0),
            f2(frame.y),
            f2((x1 - x0).max(2.0)),
            f2(frame.h)
        ));
    }
}

/// The marks over a panel: the note of a clearance panel without obstacles, the safety
/// distance (dashed) and the end of the motion `T` (dotted).
fn draw_marks(svg: &mut Svg, s: &Series, plot: &Plot, span: &Span) {
    let frame = plot.frame;
    if span.range.is_none() {
        svg.text(
            frame.x + frame.w / 2.0,
            frame.y + frame.h / 2.0,
            12.0,
            r##" text-anchor="middle" fill="#777""##,
            "no obstacles: clearance is infinite",
        );
    }
    if let (Some(d), Some(_)) = (span.extra, span.range) {
        let y = plot.py(d);
        svg.line(
            (frame.x, y),
            (frame.x + frame.w, y),
            r##"stroke="#ff7f0e" stroke-dasharray="5,3""##,
        );
    }
    let tx = plot.px(s.duration);
    svg.line(
        (tx, frame.y),
        (tx, frame.y + frame.h),
        r##"stroke="#555" stroke-dasharray="1,3""##,
    );
}

/// The curves of panel `p` of `s`, each with its legend entry above the panel (at most
/// [`LEGEND_STEP`] apart, closer when there are many).
fn draw_curves(svg: &mut Svg, s: &Series, plot: &Plot, p: &Panel) {
    let frame = plot.frame;
    let step = LEGEND_STEP.min(frame.w / p.curves.len() as f64);
    for (i, (name, values)) in p.curves.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        let pts = s
            .times
            .iter()
            .zip(values)
            .filter(|(_, v)| v.is_finite())
            .map(|(&t, &v)| plot.p(t, v));
        svg.polyline(pts, &format!(r#"stroke="{color}" stroke-width="1.3""#));
        let lx = frame.x + frame.w - step * (p.curves.len() - 1 - i) as f64;
        svg.text(
            lx,
            frame.y - 5.0,
            11.0,
            &format!(r#" fill="{color}" text-anchor="end""#),
            &format!("— {name}"),
        );
    }
}

/// Draws panel `k` of `s` and its legend.
fn panel(svg: &mut Svg, s: &Series, k: usize, time: Scale) {
    let p = &s.panels[k];
    let frame = Frame {
        y: MARGINS.top + k as f64 * (PANEL + GAP),
        h: PANEL,
        ..MARGINS.frame(WIDTH, height())
    };
    let span = span(s, k, p);
    let (y_lo, y_hi) = span.axis;
    let plot = Plot {
        frame,
        x: time,
        y: Scale::linear(y_lo, y_hi),
    };
    draw_interventions(svg, s, &plot);
    let (t_lo, t_hi) = time_range(&s.times);
    plot.axes(
        svg,
        &Axes {
            x_ticks: &linear_ticks(t_lo, t_hi, 6, 1.0),
            y_ticks: &linear_ticks(y_lo, y_hi, 4, 1.0),
            x_title: (k == 3).then_some("time t (s)"),
            y_title: p.title,
        },
    );
    draw_marks(svg, s, &plot, &span);
    draw_curves(svg, s, &plot, p);
}

/// The first and last time of `times` (0 and 1 s without any).
fn time_range(times: &[f64]) -> (f64, f64) {
    (
        times.first().copied().unwrap_or(0.0),
        times.last().copied().unwrap_or(1.0),
    )
}

/// The SVG text of the time-series figure of the two-link run `e`.
pub fn figure(e: &Episode) -> String {
    let safety = e.scenario.controller.safety;
    draw(&Series {
        title: format!("{}: {} against time", e.scenario.name, e.outcome.name()),
        times: e.rows.iter().map(|r| r.t).collect(),
        panels: panels(
            &e.rows,
            &Columns {
                clearance: |r| r.clearance,
                tracking: |r| (r.x - r.x_plan).norm(),
                torques: (2, |r, i| r.tau[i]),
                nu: |r| (r.a_cmd.x, r.a_cmd.y),
            },
        ),
        filter_active: e.rows.iter().map(|r| r.filter_active).collect(),
        filter_count: e.filter_interventions,
        safety_distance: safety.enabled.then_some(safety.distance * 1e3),
        dt: e.scenario.dt,
        duration: e.scenario.duration,
    })
}

/// The SVG text of the time-series figure of the n-link run `e`: the same panels, with
/// one torque curve per joint (`τ1 … τn`).
pub fn chain_figure(e: &ChainEpisode) -> String {
    let s = &e.scenario;
    draw(&Series {
        title: format!("{}: {} against time", s.arm.name, e.outcome.name()),
        times: e.rows.iter().map(|r| r.t).collect(),
        panels: panels(
            &e.rows,
            &Columns {
                clearance: |r| r.clearance,
                tracking: |r| (r.x - r.x_plan).norm(),
                torques: (s.arm.chain.n(), |r, i| r.tau[i]),
                nu: |r| (r.a_cmd.x, r.a_cmd.y),
            },
        ),
        filter_active: vec![false; e.rows.len()],
        filter_count: 0,
        safety_distance: None,
        dt: s.arm.dt,
        duration: s.duration,
    })
}

/// The SVG text of the figure of `s`.
fn draw(s: &Series) -> String {
    let (t_lo, t_hi) = time_range(&s.times);
    let time = Scale::linear(t_lo, t_hi);
    let h = height();
    let area = MARGINS.frame(WIDTH, h);
    let mut svg = Svg::new(
        WIDTH,
        h,
        &format!(
            r#" data-t0-s="{t_lo}" data-t1-s="{t_hi}" data-x0-px="{}" data-x1-px="{}" data-top-px="{}" data-bottom-px="{}""#,
            f2(area.x),
            f2(area.x + area.w),
            f2(area.y),
            f2(area.y + area.h)
        ),
    );
    svg.text(MARGINS.left, 22.0, 14.0, "", &s.title);
    for k in 0..s.panels.len() {
        panel(&mut svg, s, k, time);
    }
    let y = h - 14.0;
    svg.put(format_args!(
        r##"<rect x="{left}" y="{}" width="14" height="10" fill="#ff7f0e" fill-opacity="0.35"/>"##,
        f2(y - 9.0),
        left = MARGINS.left
    ));
    svg.text(
        MARGINS.left + 20.0,
        y,
        11.0,
        "",
        &format!(
            "safety filter changed ν ({} samples)   - - safety distance   ··· end of motion T = {} s",
            s.filter_count, s.duration
        ),
    );
    svg.finish()
}
