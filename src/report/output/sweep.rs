//! The sweep's files: `sweep.csv` (one row a placement, deterministic), `sweep_timing.csv`
//! (wall times, the only sweep output that changes between runs) and `sweep.svg` (a map
//! of the placements coloured by outcome and minimum clearance).
//!
//! `sweep.csv` columns: `index`; `radius_m`; `column,row` (grid indices);
//! `along_m,across_m` (offsets of the ball's centre from the path's midpoint, along the
//! path and to its left, m); `x_m,y_m` (the centre in the world, m); `outcome`
//! (`reached`, `blocked`, `stopped`, `missed`, `rejected` or `failed`); `final_error_m`
//! (m); `final_speed_mps` (m/s); `min_clearance_m` (m); `contact_steps` (count);
//! `filter_interventions` (samples where the safety filter changed the command);
//! `filter_peak_dnu_mps2` (its largest change, m/s²); `replans` (new motions in the
//! hold, count); `reason` (quoted text). Numbers of a placement that was not run are
//! empty.
//!
//! `sweep_timing.csv` columns: `index`, `wall_s` (the run's wall time, s).

use super::{csv_text, num};
use crate::report::sweep::{PathFrame, SweepOutcome, SweepRun, SweepSettings};
use crate::sim::episode::Outcome;
use ::csv::{QuoteStyle, WriterBuilder};
use nalgebra::Point2;
use std::fmt::Write;

/// The header line of `sweep.csv`.
pub const HEADER: &str = "index,radius_m,column,row,along_m,across_m,x_m,y_m,outcome,final_error_m,final_speed_mps,min_clearance_m,contact_steps,filter_interventions,filter_peak_dnu_mps2,replans,reason";

/// `s` as a CSV field in quotes, `"` doubled: the `reason` column is always quoted.
fn quoted(s: &str) -> String {
    let mut line = csv_text(WriterBuilder::new().quote_style(QuoteStyle::Always), |w| {
        w.write_record([s])
    });
    line.pop(); // the record's `\n`
    line
}

fn opt(x: f64) -> String {
    if x.is_nan() {
        String::new()
    } else {
        num(x)
    }
}

/// The fields of one row of `sweep.csv`.
fn row(r: &SweepRun) -> [String; 17] {
    let p = &r.placement;
    let ran = !matches!(r.outcome, SweepOutcome::Rejected | SweepOutcome::Failed);
    let count = |n: usize| if ran { n.to_string() } else { String::new() };
    [
        p.index.to_string(),
        num(p.radius),
        p.column.to_string(),
        p.row.to_string(),
        num(p.along),
        num(p.across),
        num(p.center.x),
        num(p.center.y),
        r.outcome.name().to_string(),
        opt(r.final_error),
        opt(r.final_speed),
        opt(r.min_clearance),
        count(r.contact_steps),
        count(r.filter_interventions),
        if ran {
            num(r.filter_peak_dnu)
        } else {
            String::new()
        },
        count(r.replans),
        quoted(&r.reason),
    ]
}

/// The text of `sweep.csv`. Only `reason` can need quotes, and it has them already,
/// so the writer adds none.
pub fn csv(runs: &[SweepRun]) -> String {
    csv_text(WriterBuilder::new().quote_style(QuoteStyle::Never), |w| {
        w.write_record(HEADER.split(','))?;
        for r in runs {
            w.write_record(row(r))?;
        }
        Ok(())
    })
}

/// The text of `sweep_timing.csv`.
pub fn timing(runs: &[SweepRun]) -> String {
    csv_text(&mut WriterBuilder::new(), |w| {
        w.write_record(["index", "wall_s"])?;
        for r in runs {
            w.write_record([r.placement.index.to_string(), num(r.wall)])?;
        }
        Ok(())
    })
}

fn f2(x: f64) -> String {
    format!("{x:.2}")
}

/// Hue (degrees) and saturation (%) of an outcome; `None` for grey.
fn hue(o: SweepOutcome) -> Option<(u32, u32)> {
    match o {
        SweepOutcome::Run(Outcome::Reached) => Some((120, 55)),
        SweepOutcome::Run(Outcome::Blocked) => Some((215, 60)),
        SweepOutcome::Run(Outcome::Stopped) => Some((32, 90)),
        SweepOutcome::Run(Outcome::Missed) => Some((0, 75)),
        SweepOutcome::Failed => Some((300, 70)),
        SweepOutcome::Rejected => None,
    }
}

/// Fill colour of a run: the outcome's hue, darker the smaller the minimum clearance
/// (lightness 25 % at 0 mm to 80 % at 20 mm or more).
fn fill(r: &SweepRun) -> String {
    match hue(r.outcome) {
        None => "#c8c8c8".into(),
        Some((h, s)) => {
            let c = if r.min_clearance.is_finite() {
                (r.min_clearance / 0.02).clamp(0.0, 1.0)
            } else {
                1.0
            };
            format!("hsl({h},{s}%,{}%)", (25.0 + 55.0 * c).round() as u32)
        }
    }
}

/// The text of `sweep.svg`: one panel per radius, the grid in the path's frame (along
/// the path to the right, its left upwards), the straight path, the start (open
/// circle), the target (cross) and the arm at its start pose.
pub fn svg(
    base: &crate::scenario::Scenario,
    settings: &SweepSettings,
    runs: &[SweepRun],
    title: &str,
) -> String {
    const SCALE: f64 = 1400.0; // px per m
    const MARGIN: f64 = 40.0;
    const HEAD: f64 = 72.0;
    let frame = PathFrame::of(base);
    let cell_u = if settings.columns > 1 {
        settings.along / (settings.columns - 1) as f64
    } else {
        0.02
    };
    let cell_w = if settings.rows > 1 {
        settings.across / (settings.rows - 1) as f64
    } else {
        0.02
    };
    let pw = (settings.along + cell_u) * SCALE;
    let ph = (settings.across + cell_w) * SCALE;
    let panels = settings.radii.len();
    let width = pw + 2.0 * MARGIN;
    let height = HEAD + panels as f64 * (ph + MARGIN + 24.0) + 48.0;
    let mut out = String::new();
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif">"#,
        w = f2(width),
        h = f2(height)
    );
    let _ = writeln!(out, r#"<rect width="100%" height="100%" fill="white"/>"#);
    // A title wider than the panels (at about 0.62 em a character) gets a smaller font.
    let title_size = (pw / (0.62 * title.chars().count().max(1) as f64)).min(16.0);
    let _ = writeln!(
        out,
        r#"<text x="{MARGIN}" y="22" font-size="{}">{}</text>"#,
        f2(title_size),
        title.replace('&', "&amp;").replace('<', "&lt;")
    );
    let _ = writeln!(
        out,
        r#"<text x="{MARGIN}" y="40" font-size="12">Each cell: one placement of the ball's centre (along the path →, to its left ↑; {} × {} over {} m × {} m).</text>"#,
        settings.columns, settings.rows, settings.along, settings.across
    );
    let _ = writeln!(
        out,
        r#"<text x="{MARGIN}" y="56" font-size="12">Darker: smaller minimum clearance over the run (0 to 20 mm).</text>"#
    );
    for (k, &radius) in settings.radii.iter().enumerate() {
        let oy = HEAD + k as f64 * (ph + MARGIN + 24.0) + 20.0;
        let ox = MARGIN;
        // Frame (u, w) → panel pixels.
        let px = |u: f64, w: f64| {
            (
                ox + (u + 0.5 * (settings.along + cell_u)) * SCALE,
                oy + (0.5 * (settings.across + cell_w) - w) * SCALE,
            )
        };
        let world = |p: &Point2<f64>| {
            let (u, w) = frame.coordinates(p);
            px(u, w)
        };
        let counts =
            crate::report::sweep::Counts::of(runs.iter().filter(|r| r.placement.radius_index == k));
        let _ = writeln!(
            out,
            r#"<text x="{}" y="{}" font-size="13">radius {} mm: {}</text>"#,
            f2(ox),
            f2(oy - 6.0),
            num(radius * 1e3),
            counts
        );
        let _ = writeln!(
            out,
            r##"<clipPath id="panel{k}"><rect x="{}" y="{}" width="{}" height="{}"/></clipPath>"##,
            f2(ox),
            f2(oy),
            f2(pw),
            f2(ph)
        );
        let _ = writeln!(out, r#"<g clip-path="url(#panel{k})">"#);
        for r in runs.iter().filter(|r| r.placement.radius_index == k) {
            let p = &r.placement;
            let (x, y) = px(p.along, p.across);
            let stroke = if r.contact_steps > 0 {
                r##" stroke="black" stroke-width="3""##
            } else {
                r##" stroke="white" stroke-width="0.5""##
            };
            let _ = writeln!(
                out,
                r#"<rect x="{}" y="{}" width="{}" height="{}" fill="{}"{stroke}/>"#,
                f2(x - 0.5 * cell_u * SCALE),
                f2(y - 0.5 * cell_w * SCALE),
                f2(cell_u * SCALE),
                f2(cell_w * SCALE),
                fill(r)
            );
        }
        // The arm at its start pose, the path, the start and the target.
        for i in 0..2 {
            let (a, b) = base.robot.link_segment(i, &base.start_q);
            let ((x1, y1), (x2, y2)) = (world(&a), world(&b));
            let _ = writeln!(
                out,
                r##"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="#1f77b4" stroke-opacity="0.45" stroke-width="{}" stroke-linecap="round"/>"##,
                f2(x1),
                f2(y1),
                f2(x2),
                f2(y2),
                f2(2.0 * base.robot.links[i].radius * SCALE)
            );
        }
        let (sx, sy) = world(&base.start_position());
        let (tx, ty) = world(&base.target);
        let _ = writeln!(
            out,
            r##"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="black" stroke-width="1.5" stroke-dasharray="6,4"/>"##,
            f2(sx),
            f2(sy),
            f2(tx),
            f2(ty)
        );
        let _ = writeln!(
            out,
            r##"<circle cx="{}" cy="{}" r="6" fill="none" stroke="black" stroke-width="2"/>"##,
            f2(sx),
            f2(sy)
        );
        let _ = writeln!(
            out,
            r##"<path d="M{} {}l12 12m0 -12l-12 12" stroke="black" stroke-width="2"/>"##,
            f2(tx - 6.0),
            f2(ty - 6.0)
        );
        // The ball to scale, drawn once at the midpoint as an outline.
        let (mx, my) = px(0.0, 0.0);
        let _ = writeln!(
            out,
            r##"<circle cx="{}" cy="{}" r="{}" fill="none" stroke="#444" stroke-dasharray="2,3"/>"##,
            f2(mx),
            f2(my),
            f2(radius * SCALE)
        );
        let _ = writeln!(out, "</g>");
        let _ = writeln!(
            out,
            r##"<rect x="{}" y="{}" width="{}" height="{}" fill="none" stroke="#999"/>"##,
            f2(ox),
            f2(oy),
            f2(pw),
            f2(ph)
        );
    }
    let y = height - 30.0;
    let _ = writeln!(
        out,
        r##"<text x="{MARGIN}" y="{}" font-size="12"><tspan fill="hsl(120,55%,40%)">■ reached</tspan>   <tspan fill="hsl(215,60%,40%)">■ blocked</tspan>   <tspan fill="hsl(32,90%,45%)">■ stopped by the safety filter</tspan>   <tspan fill="hsl(0,75%,45%)">■ missed</tspan>   <tspan fill="#999">■ rejected (on the start arm)</tspan></text>"##,
        f2(y)
    );
    let _ = writeln!(
        out,
        r##"<text x="{MARGIN}" y="{}" font-size="12">Black frame: touched. Dashed: path, ○ start, × target. Blue: arm at start. Dotted: ball to scale.</text>"##,
        f2(y + 16.0)
    );
    out.push_str("</svg>\n");
    out
}
