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
use crate::run::{Episode, Row};

const WIDTH: f64 = 560.0;
/// Around the stack of panels; each panel is `PANEL` high, `GAP` apart, px.
const MARGINS: Margins = Margins::new(76.0, 16.0, 40.0, 70.0);
const PANEL: f64 = 104.0;
const GAP: f64 = 22.0;
const COLORS: [&str; 2] = ["#1f77b4", "#d62728"];

/// A curve: its legend name and its value at a row, in SI units.
type Curve = (&'static str, fn(&Row) -> f64);

/// One panel: its title with unit, the factor from SI to the shown unit, and its curves
/// (legend name, value of a row in SI units).
struct Panel {
    title: &'static str,
    factor: f64,
    curves: Vec<Curve>,
}

fn panels() -> [Panel; 4] {
    [
        Panel {
            title: "clearance (mm)",
            factor: 1e3,
            curves: vec![("arm–obstacle", |r| r.clearance)],
        },
        Panel {
            title: "tracking error (mm)",
            factor: 1e3,
            curves: vec![("‖x − x_plan‖", |r| (r.x - r.x_plan).norm())],
        },
        Panel {
            title: "torque (N·m)",
            factor: 1.0,
            curves: vec![("τ1", |r| r.tau[0]), ("τ2", |r| r.tau[1])],
        },
        Panel {
            title: "command ν (m/s²)",
            factor: 1.0,
            curves: vec![("ν_x", |r| r.a_cmd.x), ("ν_y", |r| r.a_cmd.y)],
        },
    ]
}

/// The total height of the figure, px.
fn height() -> f64 {
    MARGINS.top + 4.0 * PANEL + 3.0 * GAP + MARGINS.bottom
}

/// The runs of consecutive samples where the safety filter acted, as (first, last) times.
fn interventions(rows: &[Row]) -> Vec<(f64, f64)> {
    let mut bands: Vec<(f64, f64)> = Vec::new();
    let mut open: Option<f64> = None;
    for (k, r) in rows.iter().enumerate() {
        match (r.filter_active, open) {
            (true, None) => open = Some(r.t),
            (false, Some(t0)) => {
                bands.push((t0, rows[k - 1].t));
                open = None;
            }
            _ => {}
        }
    }
    if let (Some(t0), Some(last)) = (open, rows.last()) {
        bands.push((t0, last.t));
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

/// The span of panel `k` (`p`) of `e`.
fn span(e: &Episode, k: usize, p: &Panel) -> Span {
    let values = p
        .curves
        .iter()
        .flat_map(|(_, f)| e.rows.iter().map(|r| f(r) * p.factor));
    let safety = e.scenario.controller.safety;
    let extra = (k == 0 && safety.enabled).then_some(safety.distance * 1e3);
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
fn draw_interventions(svg: &mut Svg, rows: &[Row], plot: &Plot, dt: f64) {
    let frame = plot.frame;
    for (t0, t1) in interventions(rows) {
        let (x0, x1) = (plot.px(t0 - 0.5 * dt), plot.px(t1 + 0.5 * dt));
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
fn draw_marks(svg: &mut Svg, e: &Episode, plot: &Plot, span: &Span) {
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
    let tx = plot.px(e.scenario.duration);
    svg.line(
        (tx, frame.y),
        (tx, frame.y + frame.h),
        r##"stroke="#555" stroke-dasharray="1,3""##,
    );
}

/// The curves of panel `p` of `e`, each with its legend entry above the panel.
fn draw_curves(svg: &mut Svg, e: &Episode, plot: &Plot, p: &Panel) {
    let frame = plot.frame;
    for (i, (name, f)) in p.curves.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        let pts = e
            .rows
            .iter()
            .map(|r| (r.t, f(r) * p.factor))
            .filter(|(_, v)| v.is_finite())
            .map(|(t, v)| plot.p(t, v));
        svg.polyline(pts, &format!(r#"stroke="{color}" stroke-width="1.3""#));
        let lx = frame.x + frame.w - 110.0 * (p.curves.len() - 1 - i) as f64;
        svg.text(
            lx,
            frame.y - 5.0,
            11.0,
            &format!(r#" fill="{color}" text-anchor="end""#),
            &format!("— {name}"),
        );
    }
}

/// Draws panel `k` of `e` and its legend.
fn panel(svg: &mut Svg, e: &Episode, k: usize, p: &Panel, time: Scale, dt: f64) {
    let frame = Frame {
        y: MARGINS.top + k as f64 * (PANEL + GAP),
        h: PANEL,
        ..MARGINS.frame(WIDTH, height())
    };
    let span = span(e, k, p);
    let (y_lo, y_hi) = span.axis;
    let plot = Plot {
        frame,
        x: time,
        y: Scale::linear(y_lo, y_hi),
    };
    draw_interventions(svg, &e.rows, &plot, dt);
    let (t_lo, t_hi) = (
        e.rows.first().map_or(0.0, |r| r.t),
        e.rows.last().map_or(1.0, |r| r.t),
    );
    plot.axes(
        svg,
        &Axes {
            x_ticks: &linear_ticks(t_lo, t_hi, 6, 1.0),
            y_ticks: &linear_ticks(y_lo, y_hi, 4, 1.0),
            x_title: (k == 3).then_some("time t (s)"),
            y_title: p.title,
        },
    );
    draw_marks(svg, e, &plot, &span);
    draw_curves(svg, e, &plot, p);
}

/// The SVG text of the time-series figure of `e`.
pub fn figure(e: &Episode) -> String {
    let (t_lo, t_hi) = (
        e.rows.first().map_or(0.0, |r| r.t),
        e.rows.last().map_or(1.0, |r| r.t),
    );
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
    svg.text(
        MARGINS.left,
        22.0,
        14.0,
        "",
        &format!("{}: {} against time", e.scenario.name, e.outcome.name()),
    );
    for (k, p) in panels().iter().enumerate() {
        panel(&mut svg, e, k, p, time, e.scenario.dt);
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
            e.filter_interventions, e.scenario.duration
        ),
    );
    svg.finish()
}
