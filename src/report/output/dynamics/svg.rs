//! The log–log plot of trajectory error against the engine step: one line per profile
//! of [`Convergence`], with a dashed order-1 guide through each profile's finest point.
//! Axes: the step in ms (ticks at the ladder's steps) and the joint-angle error in rad
//! (a tick per decade), both on log scales.

use crate::report::dynamics::{Convergence, Profile};
use crate::report::output::plot::{decade_ticks, f2, Axes, Margins, Plot, Scale, Svg, Tick};

const WIDTH: f64 = 640.0;
const HEIGHT: f64 = 440.0;
const MARGINS: Margins = Margins::new(80.0, 24.0, 44.0, 120.0);
const LEFT: f64 = MARGINS.left;
const COLORS: [&str; 4] = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd"];

/// Shortest decimal of a step in ms for a tick label (`0.125`, `2`).
fn ms(x: f64) -> String {
    let s = format!("{:.3}", x * 1e3);
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// The legend words of a profile.
fn label(c: &Convergence) -> String {
    match c.profile {
        Profile::Torque => "torque profile (0.3 sin 2πt, 0.1 cos 3t) N·m, gravity off".into(),
        Profile::Swing => format!("passive swing from rest, g = {} m/s²", c.gravity),
    }
}

/// The (step, error) points of a profile that can go on a log–log plot.
fn points(c: &Convergence) -> Vec<(f64, f64)> {
    c.dts
        .iter()
        .copied()
        .zip(c.errors.iter().copied())
        .filter(|(d, e)| d.is_finite() && *d > 0.0 && e.is_finite() && *e > 0.0)
        .collect()
}

/// The plot area: a little room left and right of the steps, whole decades of error.
fn plot_of(runs: &[Convergence]) -> (Plot, i32, i32) {
    let all: Vec<(f64, f64)> = runs.iter().flat_map(points).collect();
    let (mut x0, mut x1, mut y0, mut y1) = (-4.0, -3.0, -6.0, -1.0);
    if let Some(&(d, e)) = all.first() {
        (x0, x1, y0, y1) = (d.log10(), d.log10(), e.log10(), e.log10());
        for (d, e) in &all {
            x0 = x0.min(d.log10());
            x1 = x1.max(d.log10());
            y0 = y0.min(e.log10());
            y1 = y1.max(e.log10());
        }
    }
    let pad = 0.08 * (x1 - x0).max(0.3);
    let (lo_exp, hi_exp) = (
        y0.floor() as i32,
        (y1.ceil() as i32).max(y0.floor() as i32 + 1),
    );
    let plot = Plot {
        frame: MARGINS.frame(WIDTH, HEIGHT),
        x: Scale::log(10f64.powf(x0 - pad), 10f64.powf(x1 + pad)),
        y: Scale::log(10f64.powi(lo_exp), 10f64.powi(hi_exp)),
    };
    (plot, lo_exp, hi_exp)
}

/// One profile: its order-1 guide, line, markers and legend row `i`.
fn profile(svg: &mut Svg, plot: &Plot, c: &Convergence, i: usize) {
    let color = COLORS[i % COLORS.len()];
    let pts = points(c);
    // Order-1 guide through the finest point.
    if let Some(&(df, ef)) = pts.iter().min_by(|a, b| a.0.total_cmp(&b.0)) {
        let dc = pts.iter().map(|p| p.0).fold(df, f64::max);
        svg.line(
            plot.p(df, ef),
            plot.p(dc, ef * dc / df),
            r##"stroke="#888" stroke-width="1" stroke-dasharray="4,4""##,
        );
    }
    svg.polyline(
        pts.iter().map(|&(x, y)| plot.p(x, y)),
        &format!(r#"stroke="{color}" stroke-width="2""#),
    );
    for &(x, y) in &pts {
        let (cx, cy) = plot.p(x, y);
        svg.put(format_args!(
            r#"<circle cx="{}" cy="{}" r="3.5" fill="{color}"/>"#,
            f2(cx),
            f2(cy)
        ));
    }
    let ly = plot.frame.y + plot.frame.h + 58.0 + 18.0 * i as f64;
    svg.line(
        (LEFT, ly - 4.0),
        (LEFT + 24.0, ly - 4.0),
        &format!(r#"stroke="{color}" stroke-width="2""#),
    );
    svg.text(
        LEFT + 30.0,
        ly,
        12.0,
        "",
        &format!("{}: observed order {:.3}", label(c), c.order),
    );
}

/// The SVG text of the plot for the profiles in `runs` (errors that are not finite and
/// positive are left out).
pub fn error_vs_dt(runs: &[Convergence]) -> String {
    let (plot, lo_exp, hi_exp) = plot_of(runs);
    let mut svg = Svg::new(WIDTH, HEIGHT, "");
    let horizon = runs.first().map_or(1.0, |c| c.horizon);
    svg.text(
        LEFT,
        24.0,
        15.0,
        "",
        &format!("Engine against RK4: joint-angle error at {horizon} s against the step"),
    );
    let mut dts: Vec<f64> = runs
        .iter()
        .flat_map(|c| c.dts.iter().copied())
        .filter(|d| d.is_finite() && *d > 0.0)
        .collect();
    dts.sort_by(f64::total_cmp);
    dts.dedup();
    let x_ticks: Vec<Tick> = dts
        .iter()
        .map(|&d| Tick {
            value: d,
            label: ms(d),
        })
        .collect();
    let x_title = format!(
        "control sample dt (ms, log scale), {} engine substeps each",
        runs.first().map_or(1, |c| c.substeps)
    );
    plot.axes(
        &mut svg,
        &Axes {
            x_ticks: &x_ticks,
            y_ticks: &decade_ticks(lo_exp, hi_exp),
            x_title: Some(&x_title),
            y_title: "‖q_engine − q_RK4‖ (rad, log scale)",
        },
    );
    for (i, c) in runs.iter().enumerate() {
        profile(&mut svg, &plot, c, i);
    }
    let ly = plot.frame.y + plot.frame.h + 58.0 + 18.0 * runs.len() as f64;
    svg.line(
        (LEFT, ly - 4.0),
        (LEFT + 24.0, ly - 4.0),
        r##"stroke="#888" stroke-dasharray="4,4""##,
    );
    svg.text(LEFT + 30.0, ly, 12.0, "", "order 1 through the finest step");
    svg.finish()
}
