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
//! empty. With `--trials K`, the trial columns follow
//! ([`super::trials::TRIAL_COLUMNS`]).
//!
//! `sweep_timing.csv` columns: `index`, `wall_s` (the run's wall time, s).

use super::plot::{f2, linear_ticks, Axes, Frame, Margins, Plot, Scale, Svg};
use super::{csv_text, num};
use crate::report::sweep::{PathFrame, SweepOutcome, SweepRun, SweepSettings};
use crate::run::Outcome;
use ::csv::{QuoteStyle, WriterBuilder};
use nalgebra::Point2;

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
    let ran = !matches!(
        r.outcome,
        SweepOutcome::Rejected | SweepOutcome::Failed | SweepOutcome::Panicked
    );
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
/// so the writer adds none. With trials, [`TRIAL_COLUMNS`] follow.
///
/// [`TRIAL_COLUMNS`]: super::trials::TRIAL_COLUMNS
pub fn csv(runs: &[SweepRun]) -> String {
    let learned = runs.iter().any(|r| !r.trials.is_empty());
    csv_text(WriterBuilder::new().quote_style(QuoteStyle::Never), |w| {
        let mut header: Vec<&str> = HEADER.split(',').collect();
        if learned {
            header.extend(super::trials::TRIAL_COLUMNS);
        }
        w.write_record(header)?;
        for r in runs {
            let mut fields = row(r).to_vec();
            if learned {
                fields.extend(super::trials::trial_fields(&r.trials));
            }
            w.write_record(fields)?;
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

/// Hue (degrees) and saturation (%) of an outcome; `None` for grey.
fn hue(o: SweepOutcome) -> Option<(u32, u32)> {
    match o {
        SweepOutcome::Run(Outcome::Reached) => Some((120, 55)),
        SweepOutcome::Run(Outcome::Blocked) => Some((215, 60)),
        SweepOutcome::Run(Outcome::Stopped) => Some((32, 90)),
        SweepOutcome::Run(Outcome::Missed) => Some((0, 75)),
        SweepOutcome::Failed | SweepOutcome::Panicked | SweepOutcome::Run(Outcome::Diverged) => {
            Some((300, 70))
        }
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

/// The map's scale, px per m.
const SCALE: f64 = 1400.0;
/// Around the panels (the head holds the title and the notes), px.
const MARGINS: Margins = Margins::new(72.0, 24.0, 72.0, 40.0);
/// Height below each panel for its x tick labels and axis title, and above it for its
/// title, px.
const BELOW: f64 = 44.0;
const ABOVE: f64 = 24.0;

/// The map's layout: the grid's cell size and extent in m, panel size in px.
struct Layout {
    /// A cell's extent along and across the path, m.
    cell: [f64; 2],
    /// A panel's width and height, px.
    panel: [f64; 2],
}

impl Layout {
    fn of(settings: &SweepSettings) -> Self {
        let cell = |span: f64, n: usize| if n > 1 { span / (n - 1) as f64 } else { 0.02 };
        let cell_u = cell(settings.along, settings.columns);
        let cell_w = cell(settings.across, settings.rows);
        Layout {
            cell: [cell_u, cell_w],
            panel: [
                (settings.along + cell_u) * SCALE,
                (settings.across + cell_w) * SCALE,
            ],
        }
    }

    /// The plot of panel `k`: path-frame metres (along, across) onto px.
    fn plot(&self, settings: &SweepSettings, k: usize) -> Plot {
        let (hu, hw) = (
            0.5 * (settings.along + self.cell[0]),
            0.5 * (settings.across + self.cell[1]),
        );
        Plot {
            frame: Frame {
                x: MARGINS.left,
                y: MARGINS.top + k as f64 * (self.panel[1] + BELOW + ABOVE) + ABOVE,
                w: self.panel[0],
                h: self.panel[1],
            },
            x: Scale::linear(-hu, hu),
            y: Scale::linear(-hw, hw),
        }
    }
}

/// The cells of panel `k`, one per placement, clipped to the panel.
fn cells(svg: &mut Svg, plot: &Plot, layout: &Layout, runs: &[SweepRun], k: usize) {
    for r in runs.iter().filter(|r| r.placement.radius_index == k) {
        let p = &r.placement;
        let (x, y) = plot.p(p.along, p.across);
        let stroke = if r.contact_steps > 0 {
            r##" stroke="black" stroke-width="3""##
        } else {
            r##" stroke="white" stroke-width="0.5""##
        };
        svg.put(format_args!(
            r#"<rect x="{}" y="{}" width="{}" height="{}" fill="{}"{stroke}/>"#,
            f2(x - 0.5 * layout.cell[0] * SCALE),
            f2(y - 0.5 * layout.cell[1] * SCALE),
            f2(layout.cell[0] * SCALE),
            f2(layout.cell[1] * SCALE),
            fill(r)
        ));
    }
}

/// The arm at its start pose, the path, the start, the target and the ball to scale.
fn scene(svg: &mut Svg, plot: &Plot, base: &crate::scenario::Scenario, radius: f64) {
    let frame = PathFrame::of(base);
    let world = |p: &Point2<f64>| {
        let (u, w) = frame.coordinates(p);
        plot.p(u, w)
    };
    for i in 0..2 {
        let (a, b) = base.robot.link_segment(i, &base.start_q);
        svg.line(
            world(&a),
            world(&b),
            &format!(
                r##"stroke="#1f77b4" stroke-opacity="0.45" stroke-width="{}" stroke-linecap="round""##,
                f2(2.0 * base.robot.links[i].radius * SCALE)
            ),
        );
    }
    let (sx, sy) = world(&base.start_position());
    let (tx, ty) = world(&base.target);
    svg.line(
        (sx, sy),
        (tx, ty),
        r##"stroke="black" stroke-width="1.5" stroke-dasharray="6,4""##,
    );
    svg.put(format_args!(
        r##"<circle cx="{}" cy="{}" r="6" fill="none" stroke="black" stroke-width="2"/>"##,
        f2(sx),
        f2(sy)
    ));
    svg.put(format_args!(
        r##"<path d="M{} {}l12 12m0 -12l-12 12" stroke="black" stroke-width="2"/>"##,
        f2(tx - 6.0),
        f2(ty - 6.0)
    ));
    // The ball to scale, drawn once at the midpoint as an outline.
    let (mx, my) = plot.p(0.0, 0.0);
    svg.put(format_args!(
        r##"<circle cx="{}" cy="{}" r="{}" fill="none" stroke="#444" stroke-dasharray="2,3"/>"##,
        f2(mx),
        f2(my),
        f2(radius * SCALE)
    ));
}

/// The text of `sweep.svg`: one panel per radius, the grid in the path's frame (along
/// the path to the right, its left upwards; axes in mm from the path's midpoint), the
/// straight path, the start (open circle), the target (cross) and the arm at its start
/// pose.
pub fn svg(
    base: &crate::scenario::Scenario,
    settings: &SweepSettings,
    runs: &[SweepRun],
    title: &str,
) -> String {
    let layout = Layout::of(settings);
    let width = MARGINS.left + layout.panel[0] + MARGINS.right;
    let height = MARGINS.top
        + settings.radii.len() as f64 * (layout.panel[1] + BELOW + ABOVE)
        + MARGINS.bottom;
    let mut svg = Svg::new(width, height, "");
    // A title wider than the panels (at about 0.62 em a character) gets a smaller font.
    let title_size =
        ((width - MARGINS.left) / (0.62 * title.chars().count().max(1) as f64)).min(16.0);
    svg.text(MARGINS.left, 22.0, title_size, "", title);
    svg.text(MARGINS.left, 40.0, 12.0, "", &format!(
        "Each cell: one placement of the ball's centre (along the path →, to its left ↑; {} × {} over {} m × {} m).",
        settings.columns, settings.rows, settings.along, settings.across
    ));
    svg.text(
        MARGINS.left,
        56.0,
        12.0,
        "",
        "Darker: smaller minimum clearance over the run (0 to 20 mm).",
    );
    for (k, &radius) in settings.radii.iter().enumerate() {
        let plot = layout.plot(settings, k);
        let Frame { x, y, w, h } = plot.frame;
        let counts =
            crate::report::sweep::Counts::of(runs.iter().filter(|r| r.placement.radius_index == k));
        svg.text(
            x,
            y - 6.0,
            13.0,
            "",
            &format!("radius {} mm: {counts}", super::num(radius * 1e3)),
        );
        svg.put(format_args!(
            r##"<clipPath id="panel{k}"><rect x="{}" y="{}" width="{}" height="{}"/></clipPath>"##,
            f2(x),
            f2(y),
            f2(w),
            f2(h)
        ));
        svg.put(format_args!(r#"<g clip-path="url(#panel{k})">"#));
        cells(&mut svg, &plot, &layout, runs, k);
        scene(&mut svg, &plot, base, radius);
        svg.raw("</g>\n");
        let half = |span: f64, cell: f64| 0.5 * (span + cell);
        let (hu, hw) = (
            half(settings.along, layout.cell[0]),
            half(settings.across, layout.cell[1]),
        );
        plot.axes(
            &mut svg,
            &Axes {
                x_ticks: &linear_ticks(-hu, hu, 8, 1e3),
                y_ticks: &linear_ticks(-hw, hw, 8, 1e3),
                x_title: Some("along the path from its midpoint (mm)"),
                y_title: "to its left (mm)",
            },
        );
    }
    let y = height - 30.0;
    svg.put(format_args!(
        r##"<text x="{left}" y="{}" font-size="12"><tspan fill="hsl(120,55%,40%)">■ reached</tspan>   <tspan fill="hsl(215,60%,40%)">■ blocked</tspan>   <tspan fill="hsl(32,90%,45%)">■ stopped by the safety filter</tspan>   <tspan fill="hsl(0,75%,45%)">■ missed</tspan>   <tspan fill="#999">■ rejected (on the start arm)</tspan></text>"##,
        f2(y),
        left = MARGINS.left
    ));
    svg.text(MARGINS.left, y + 16.0, 12.0, "", "Black frame: touched. Dashed: path, ○ start, × target. Blue: arm at start. Dotted: ball to scale.");
    svg.finish()
}
