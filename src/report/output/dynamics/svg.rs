//! The log–log plot of trajectory error against the engine step: one line per profile
//! of [`Convergence`], with a dashed order-1 guide through each profile's finest point.

use crate::report::dynamics::{Convergence, Profile};
use std::fmt::Write;

const WIDTH: f64 = 640.0;
const HEIGHT: f64 = 440.0;
const LEFT: f64 = 80.0;
const RIGHT: f64 = 24.0;
const TOP: f64 = 44.0;
const BOTTOM: f64 = 120.0;
const COLORS: [&str; 4] = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd"];

fn r(x: f64) -> String {
    format!("{x:.2}")
}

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

/// The SVG text of the plot for the profiles in `runs` (errors that are not finite and
/// positive are left out).
pub fn error_vs_dt(runs: &[Convergence]) -> String {
    let points: Vec<(f64, f64)> = runs
        .iter()
        .flat_map(|c| c.dts.iter().copied().zip(c.errors.iter().copied()))
        .filter(|(d, e)| d.is_finite() && *d > 0.0 && e.is_finite() && *e > 0.0)
        .collect();
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for (d, e) in &points {
        x0 = x0.min(d.log10());
        x1 = x1.max(d.log10());
        y0 = y0.min(e.log10());
        y1 = y1.max(e.log10());
    }
    if points.is_empty() {
        (x0, x1, y0, y1) = (-4.0, -3.0, -6.0, -1.0);
    }
    // A little room left and right; whole decades up and down.
    let pad = 0.08 * (x1 - x0).max(0.3);
    let (x0, x1) = (x0 - pad, x1 + pad);
    let (y0, y1) = (y0.floor(), y1.ceil().max(y0.floor() + 1.0));
    let pw = WIDTH - LEFT - RIGHT;
    let ph = HEIGHT - TOP - BOTTOM;
    let px = |d: f64| LEFT + (d.log10() - x0) / (x1 - x0) * pw;
    let py = |e: f64| TOP + (y1 - e.log10()) / (y1 - y0) * ph;

    let mut out = String::new();
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{HEIGHT}" viewBox="0 0 {WIDTH} {HEIGHT}" font-family="sans-serif">"#
    );
    let _ = writeln!(out, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let horizon = runs.first().map_or(1.0, |c| c.horizon);
    let _ = writeln!(
        out,
        r#"<text x="{LEFT}" y="24" font-size="15">Engine against RK4: joint-angle error at {horizon} s against the step</text>"#
    );
    let _ = writeln!(
        out,
        r##"<rect x="{LEFT}" y="{TOP}" width="{}" height="{}" fill="none" stroke="#444"/>"##,
        r(pw),
        r(ph)
    );
    // Decade grid and labels on the error axis.
    let mut k = y0 as i32;
    while f64::from(k) <= y1 {
        let y = py(10f64.powi(k));
        let _ = writeln!(
            out,
            r##"<line x1="{LEFT}" y1="{}" x2="{}" y2="{}" stroke="#ddd"/>"##,
            r(y),
            r(LEFT + pw),
            r(y)
        );
        let _ = writeln!(
            out,
            r#"<text x="{}" y="{}" font-size="12" text-anchor="end">1e{k}</text>"#,
            r(LEFT - 6.0),
            r(y + 4.0)
        );
        k += 1;
    }
    // Ticks at the steps of the ladder.
    let mut dts: Vec<f64> = runs.iter().flat_map(|c| c.dts.iter().copied()).collect();
    dts.sort_by(f64::total_cmp);
    dts.dedup();
    for d in dts.iter().filter(|d| d.is_finite() && **d > 0.0) {
        let x = px(*d);
        let _ = writeln!(
            out,
            r##"<line x1="{}" y1="{TOP}" x2="{}" y2="{}" stroke="#eee"/>"##,
            r(x),
            r(x),
            r(TOP + ph)
        );
        let _ = writeln!(
            out,
            r#"<text x="{}" y="{}" font-size="12" text-anchor="middle">{}</text>"#,
            r(x),
            r(TOP + ph + 16.0),
            ms(*d)
        );
    }
    let _ = writeln!(
        out,
        r#"<text x="{}" y="{}" font-size="13" text-anchor="middle">control sample dt (ms, log scale), {} engine substeps each</text>"#,
        r(LEFT + pw / 2.0),
        r(TOP + ph + 36.0),
        runs.first().map_or(1, |c| c.substeps)
    );
    let _ = writeln!(
        out,
        r#"<text x="18" y="{}" font-size="13" text-anchor="middle" transform="rotate(-90 18 {})">‖q_engine − q_RK4‖ (rad, log scale)</text>"#,
        r(TOP + ph / 2.0),
        r(TOP + ph / 2.0)
    );

    for (i, c) in runs.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        let pts: Vec<(f64, f64)> = c
            .dts
            .iter()
            .copied()
            .zip(c.errors.iter().copied())
            .filter(|(d, e)| d.is_finite() && *d > 0.0 && e.is_finite() && *e > 0.0)
            .collect();
        // Order-1 guide through the finest point.
        if let Some(&(df, ef)) = pts.iter().min_by(|a, b| a.0.total_cmp(&b.0)) {
            let dc = pts.iter().map(|p| p.0).fold(df, f64::max);
            let _ = writeln!(
                out,
                r##"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="#888" stroke-width="1" stroke-dasharray="4,4"/>"##,
                r(px(df)),
                r(py(ef)),
                r(px(dc)),
                r(py(ef * dc / df))
            );
        }
        let mut d = String::new();
        for (x, y) in &pts {
            let _ = write!(d, "{},{} ", r(px(*x)), r(py(*y)));
        }
        let _ = writeln!(
            out,
            r#"<polyline points="{}" fill="none" stroke="{color}" stroke-width="2"/>"#,
            d.trim_end()
        );
        for (x, y) in &pts {
            let _ = writeln!(
                out,
                r#"<circle cx="{}" cy="{}" r="3.5" fill="{color}"/>"#,
                r(px(*x)),
                r(py(*y))
            );
        }
        let ly = TOP + ph + 58.0 + 18.0 * i as f64;
        let _ = writeln!(
            out,
            r#"<line x1="{LEFT}" y1="{}" x2="{}" y2="{}" stroke="{color}" stroke-width="2"/>"#,
            r(ly - 4.0),
            r(LEFT + 24.0),
            r(ly - 4.0)
        );
        let _ = writeln!(
            out,
            r#"<text x="{}" y="{}" font-size="12">{}: observed order {:.3}</text>"#,
            r(LEFT + 30.0),
            r(ly),
            label(c),
            c.order
        );
    }
    let ly = TOP + ph + 58.0 + 18.0 * runs.len() as f64;
    let _ = writeln!(
        out,
        r##"<line x1="{LEFT}" y1="{}" x2="{}" y2="{}" stroke="#888" stroke-dasharray="4,4"/>"##,
        r(ly - 4.0),
        r(LEFT + 24.0),
        r(ly - 4.0)
    );
    let _ = writeln!(
        out,
        r#"<text x="{}" y="{}" font-size="12">order 1 through the finest step</text>"#,
        r(LEFT + 30.0),
        r(ly)
    );
    out.push_str("</svg>\n");
    out
}
