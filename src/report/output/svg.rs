//! The paths figure, in the manner of the paper's Fig. 1: one panel per run, zoomed on
//! the motion, with the obstacles (filled), the target (open circle), the plan at the
//! start of motion (dashed), the executed end-effector path (solid) and the arm's
//! outline at the start and at the end (light capsules, clipped to the panel), and the
//! via points (purple dots, each labelled with its time). A scale bar in each panel's
//! lower left corner gives the length (the panels have no axes, as in the paper).
//! An n-link run ([`chain_figure`], [`PathsRun::Chain`]) has the same panel with all
//! its links in the outlines.
//!
//! A via point is a `<g class="via" data-time-s="…" transform="matrix(…)">` holding a
//! circle at the via point's world position in m: the group's transform maps world
//! metres onto the figure's px. The legend under the panels wraps onto as many lines
//! as the figure's width needs, and the figure is at least as wide as its widest entry
//! (each `<text class="legend">` line, 12 px, at most [`CHAR_PX`] px per character).

use super::plot::{f2 as r, Svg};
use crate::geometry::motion::ObstacleMotion;
use crate::geometry::obstacle::Obstacle;
use crate::run::{ChainEpisode, Episode};
use nalgebra::Point2;

/// A run the figure draws: a two-link episode, or an n-link one (3 to 6 links, static
/// obstacles, no via points; its plan is the one it followed, fixed before motion).
#[derive(Clone, Copy)]
pub enum PathsRun<'a> {
    /// A two-link run.
    Two(&'a Episode),
    /// An n-link run.
    Chain(&'a ChainEpisode),
}

impl PathsRun<'_> {
    fn name(&self) -> &str {
        match self {
            PathsRun::Two(e) => &e.scenario.name,
            PathsRun::Chain(e) => &e.scenario.arm.name,
        }
    }

    fn outcome(&self) -> &'static str {
        match self {
            PathsRun::Two(e) => e.outcome.name(),
            PathsRun::Chain(e) => e.outcome.name(),
        }
    }

    fn target(&self) -> Point2<f64> {
        match self {
            PathsRun::Two(e) => e.scenario.target,
            PathsRun::Chain(e) => e.scenario.target,
        }
    }

    /// The executed end-effector path, in m.
    fn path(&self) -> Vec<Point2<f64>> {
        match self {
            PathsRun::Two(e) => e.rows.iter().map(|r| r.x).collect(),
            PathsRun::Chain(e) => e.rows.iter().map(|r| r.x).collect(),
        }
    }

    /// The plan at the start of motion, in m.
    fn initial_plan(&self) -> Vec<Point2<f64>> {
        match self {
            PathsRun::Two(e) => e.initial_plan.clone(),
            PathsRun::Chain(e) => e
                .rows
                .iter()
                .take(e.scenario.samples + 1)
                .map(|r| r.x_plan)
                .collect(),
        }
    }

    fn vias(&self) -> &[crate::scenario::Via] {
        match self {
            PathsRun::Two(e) => &e.scenario.vias,
            PathsRun::Chain(_) => &[],
        }
    }

    /// The links' axes and collision radii at the first (`last` false) or the last row.
    fn arm_at(&self, last: bool) -> Vec<(Point2<f64>, Point2<f64>, f64)> {
        match self {
            PathsRun::Two(e) => {
                let robot = &e.scenario.robot;
                let row = if last { e.rows.last() } else { e.rows.first() };
                row.map_or(Vec::new(), |row| {
                    (0..2)
                        .map(|i| {
                            let (a, b) = robot.link_segment(i, &row.q);
                            (a, b, robot.links[i].radius)
                        })
                        .collect()
                })
            }
            PathsRun::Chain(e) => {
                let chain = &e.scenario.arm.chain;
                let row = if last { e.rows.last() } else { e.rows.first() };
                row.map_or(Vec::new(), |row| {
                    (0..chain.n())
                        .map(|i| {
                            let (a, b) = chain.link_segment(i, &row.q);
                            (a, b, chain.links()[i].radius)
                        })
                        .collect()
                })
            }
        }
    }
}

const PANEL: f64 = 300.0;
const GAP: f64 = 16.0;
const TITLE: f64 = 22.0;
const COLUMNS: usize = 3;
/// The widest a character of the 12 px legend is taken to be, px (sans-serif glyphs
/// average about 0.55 em; 0.65 em leaves room for wide ones).
pub const CHAR_PX: f64 = 7.8;
/// One legend line's height, px.
const LINE: f64 = 16.0;
const VIA_COLOR: &str = "#9467bd";

struct View {
    ox: f64,
    oy: f64,
    cx: f64,
    cy: f64,
    scale: f64,
}

impl View {
    fn p(&self, p: &Point2<f64>) -> (f64, f64) {
        (
            self.ox + PANEL / 2.0 + (p.x - self.cx) * self.scale,
            self.oy + PANEL / 2.0 - (p.y - self.cy) * self.scale,
        )
    }
}

fn polyline(out: &mut Svg, v: &View, pts: &[Point2<f64>], style: &str) {
    out.polyline(pts.iter().map(|p| v.p(p)), style);
}

fn obstacle(out: &mut Svg, v: &View, o: &Obstacle) {
    obstacle_faded(out, v, o, "0.85");
}

/// A moving obstacle: its track (the centre over the run, dashed) and the obstacle
/// faded at a few instants (`t = 0`, T/3, 2T/3, T, where it exists), later darker.
fn moving_obstacle(out: &mut Svg, v: &View, e: &Episode, k: usize) {
    let s = &e.scenario;
    let track = |t: f64| s.described_position(k, t);
    let times: Vec<f64> = e.rows.iter().step_by(5).map(|r| r.t).collect();
    let at = |t: f64| s.obstacle_at(k, t);
    moving_drawn(out, v, (&s.motion_of(k), s.duration), (&times, &track), &at);
}

/// [`moving_obstacle`] for an obstacle moving as `motion` over a motion of `duration`
/// (s): its track (`track` at `times`, s, dashed) when it moves, and the obstacle as
/// `at` puts it at `t = 0`, T/3, 2T/3 and T where it exists.
fn moving_drawn(
    out: &mut Svg,
    v: &View,
    (motion, duration): (&ObstacleMotion, f64),
    (times, track): (&[f64], &dyn Fn(f64) -> Point2<f64>),
    at: &dyn Fn(f64) -> Obstacle,
) {
    if motion.motion.moves() {
        let track: Vec<Point2<f64>> = times.iter().map(|t| track(*t)).collect();
        polyline(
            out,
            v,
            &track,
            r##"stroke="#555" stroke-width="1" stroke-dasharray="2,3""##,
        );
    }
    for (i, opacity) in ["0.15", "0.3", "0.45", "0.6"].iter().enumerate() {
        let t = duration * i as f64 / 3.0;
        if motion.present(t) {
            obstacle_faded(out, v, &at(t), opacity);
        }
    }
}

fn obstacle_faded(out: &mut Svg, v: &View, o: &Obstacle, opacity: &str) {
    let style = format!(r##"fill="#555" fill-opacity="{opacity}" stroke="#222""##);
    match o {
        Obstacle::Ball { center, radius } => {
            let (x, y) = v.p(center);
            out.put(format_args!(
                r#"<circle cx="{}" cy="{}" r="{}" {style}/>"#,
                r(x),
                r(y),
                r(radius * v.scale)
            ));
        }
        Obstacle::Capsule { a, b, radius } => {
            let (x1, y1) = v.p(a);
            let (x2, y2) = v.p(b);
            out.put(format_args!(
                r##"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="#555" stroke-opacity="{opacity}" stroke-width="{}" stroke-linecap="round"/>"##,
                r(x1),
                r(y1),
                r(x2),
                r(y2),
                r(2.0 * radius * v.scale)
            ));
        }
        Obstacle::Cuboid {
            center,
            half_extents,
            angle,
        } => {
            let rot = nalgebra::Rotation2::new(*angle);
            let corners: Vec<Point2<f64>> = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                .iter()
                .map(|(sx, sy)| {
                    center + rot * nalgebra::Vector2::new(sx * half_extents.x, sy * half_extents.y)
                })
                .collect();
            polygon(out, v, &corners, &style);
        }
        Obstacle::Polygon { vertices } => polygon(out, v, vertices, &style),
    }
}

fn polygon(out: &mut Svg, v: &View, pts: &[Point2<f64>], style: &str) {
    let d: Vec<String> = pts
        .iter()
        .map(|p| {
            let (x, y) = v.p(p);
            format!("{},{}", r(x), r(y))
        })
        .collect();
    out.put(format_args!(
        r#"<polygon points="{}" {style}/>"#,
        d.join(" ")
    ));
}

fn arm(out: &mut Svg, v: &View, links: &[(Point2<f64>, Point2<f64>, f64)], color: &str) {
    for (a, b, radius) in links {
        let (x1, y1) = v.p(a);
        let (x2, y2) = v.p(b);
        out.put(format_args!(
            r#"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="{color}" stroke-opacity="0.35" stroke-width="{}" stroke-linecap="round"/>"#,
            r(x1),
            r(y1),
            r(x2),
            r(y2),
            r(2.0 * radius * v.scale)
        ));
    }
}

/// The obstacles of `e`, a moving one with its track and instants.
fn obstacles(out: &mut Svg, view: &View, e: PathsRun) {
    match e {
        PathsRun::Two(e) => {
            let s = &e.scenario;
            for (k, o) in s.obstacles.iter().enumerate() {
                if s.motion_of(k).is_dynamic() {
                    moving_obstacle(out, view, e, k);
                } else {
                    obstacle(out, view, o);
                }
            }
        }
        PathsRun::Chain(e) => {
            let s = &e.scenario;
            let times: Vec<f64> = e.rows.iter().step_by(5).map(|r| r.t).collect();
            for (k, o) in s.obstacles.iter().enumerate() {
                match s.motions.get(k).filter(|m| m.is_dynamic()) {
                    Some(m) => {
                        let track = |t: f64| o.center() + m.motion.offset(t);
                        let at = |t: f64| o.translated(&m.motion.offset(t));
                        moving_drawn(out, view, (m, s.duration), (&times, &track), &at);
                    }
                    None => obstacle(out, view, o),
                }
            }
        }
    }
}

fn panel(out: &mut Svg, e: PathsRun, index: usize, ox: f64, oy: f64) {
    // Frame: the start, the target and the paths, plus 8 cm around them.
    let start = match e {
        PathsRun::Two(e) => e.scenario.start_position(),
        PathsRun::Chain(e) => e.scenario.start_position(),
    };
    let (path, plan) = (e.path(), e.initial_plan());
    let mut pts: Vec<Point2<f64>> = vec![start, e.target()];
    pts.extend(path.iter().copied());
    pts.extend(plan.iter().copied());
    pts.extend(e.vias().iter().map(|v| v.position));
    let (mut lo, mut hi) = (pts[0], pts[0]);
    for p in &pts {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let span = (hi - lo).max() + 0.16;
    let view = View {
        ox,
        oy: oy + TITLE,
        cx: 0.5 * (lo.x + hi.x),
        cy: 0.5 * (lo.y + hi.y),
        scale: PANEL / span,
    };
    out.put(format_args!(
        r#"<text x="{}" y="{}" font-size="13">({}) {}: {}</text>"#,
        r(ox + 4.0),
        r(oy + 15.0),
        (b'a' + (index % 26) as u8) as char,
        e.name(),
        e.outcome()
    ));
    out.put(format_args!(
        r##"<clipPath id="clip{index}"><rect x="{}" y="{}" width="{PANEL}" height="{PANEL}"/></clipPath>"##,
        r(ox),
        r(oy + TITLE)
    ));
    out.put(format_args!(
        r##"<rect x="{}" y="{}" width="{PANEL}" height="{PANEL}" fill="white" stroke="#999"/>"##,
        r(ox),
        r(oy + TITLE)
    ));
    out.put(format_args!(r#"<g clip-path="url(#clip{index})">"#));
    arm(out, &view, &e.arm_at(false), "#1f77b4");
    arm(out, &view, &e.arm_at(true), "#d62728");
    obstacles(out, &view, e);
    let (tx, ty) = view.p(&e.target());
    out.put(format_args!(
        r##"<circle cx="{}" cy="{}" r="{}" fill="#2ca02c" fill-opacity="0.15" stroke="#2ca02c"/>"##,
        r(tx),
        r(ty),
        r(0.02 * view.scale)
    ));
    polyline(
        out,
        &view,
        &plan,
        r##"stroke="#1f77b4" stroke-width="1.5" stroke-dasharray="5,4""##,
    );
    polyline(
        out,
        &view,
        &path,
        r##"stroke="#d62728" stroke-width="1.5""##,
    );
    vias(out, &view, e.vias());
    out.raw("</g>\n");
    scale_bar(out, &view);
}

/// The via points `vias`: a dot at each (in world m, inside a group whose transform
/// maps them onto px) and its time beside it.
fn vias(out: &mut Svg, v: &View, vias: &[crate::scenario::Via]) {
    let (tx, ty) = (
        v.ox + PANEL / 2.0 - v.cx * v.scale,
        v.oy + PANEL / 2.0 + v.cy * v.scale,
    );
    for (k, via) in vias.iter().enumerate() {
        let p = via.position;
        out.put(format_args!(
            r##"<g class="via" data-index="{k}" data-time-s="{}" transform="matrix({:.6} 0 0 {:.6} {:.6} {:.6})"><circle cx="{:.6}" cy="{:.6}" r="{:.6}" fill="{VIA_COLOR}" stroke="white" stroke-width="1" vector-effect="non-scaling-stroke"/></g>"##,
            via.time,
            v.scale,
            -v.scale,
            tx,
            ty,
            p.x,
            p.y,
            4.0 / v.scale
        ));
        let (x, y) = v.p(&p);
        out.text(
            x + 7.0,
            y - 6.0,
            11.0,
            &format!(r#" fill="{VIA_COLOR}""#),
            &format!("via {k}: {} s", via.time),
        );
    }
}

/// A bar of a round length (1, 2 or 5 × 10ᵏ m, about a quarter of the panel) in the
/// panel's lower left corner, labelled in cm.
fn scale_bar(out: &mut Svg, v: &View) {
    let span = PANEL / v.scale;
    let raw = 0.25 * span;
    let magnitude = 10f64.powf(raw.log10().floor());
    let length = [5.0, 2.0, 1.0]
        .iter()
        .map(|m| m * magnitude)
        .find(|l| *l <= raw)
        .unwrap_or(magnitude);
    let (x0, y) = (v.ox + 12.0, v.oy + PANEL - 12.0);
    let x1 = x0 + length * v.scale;
    let style = r##"stroke="#222" stroke-width="1.5""##;
    out.line((x0, y), (x1, y), style);
    out.line((x0, y - 4.0), (x0, y + 4.0), style);
    out.line((x1, y - 4.0), (x1, y + 4.0), style);
    out.text(
        0.5 * (x0 + x1),
        y - 6.0,
        11.0,
        r##" text-anchor="middle" fill="#222""##,
        &format!("{} cm", (length * 1e5).round() / 1e3),
    );
}

/// The legend's entries (colour, text); the via point's only when a run has one.
fn legend_entries(runs: &[PathsRun]) -> Vec<(&'static str, &'static str)> {
    let mut entries = vec![
        ("#1f77b4", "- - plan at start of motion, arm at start"),
        ("#d62728", "— executed path, arm at end"),
        ("#2ca02c", "○ target"),
        ("#555", "● obstacle"),
    ];
    if runs.iter().any(|e| !e.vias().is_empty()) {
        entries.push((VIA_COLOR, "● via point, its time"));
    }
    entries
}

/// The width of `text` in the 12 px legend at most, px.
fn text_px(text: &str) -> f64 {
    text.chars().count() as f64 * CHAR_PX
}

/// The legend's entries laid out in lines that fit `width` px (one entry a line at
/// least), entries 3 characters apart.
fn legend_lines(entries: &[(&'static str, &'static str)], width: f64) -> Vec<Vec<usize>> {
    let room = width - 2.0 * GAP;
    let mut lines: Vec<Vec<usize>> = Vec::new();
    let mut used = 0.0;
    for (k, (_, text)) in entries.iter().enumerate() {
        let w = text_px(text);
        match lines.last_mut() {
            Some(line) if used + 3.0 * CHAR_PX + w <= room => {
                line.push(k);
                used += 3.0 * CHAR_PX + w;
            }
            _ => {
                lines.push(vec![k]);
                used = w;
            }
        }
    }
    lines
}

/// The SVG text of the figure for the two-link `runs`, with an optional title line.
pub fn figure(runs: &[&Episode], title: Option<&str>) -> String {
    let runs: Vec<PathsRun> = runs.iter().map(|e| PathsRun::Two(e)).collect();
    figure_of(&runs, title)
}

/// The SVG text of the figure for the n-link `runs` (every link drawn), with an
/// optional title line.
pub fn chain_figure(runs: &[&ChainEpisode], title: Option<&str>) -> String {
    let runs: Vec<PathsRun> = runs.iter().map(|e| PathsRun::Chain(e)).collect();
    figure_of(&runs, title)
}

/// The SVG text of the figure for `runs`, with an optional title line.
pub fn figure_of(runs: &[PathsRun], title: Option<&str>) -> String {
    let cols = COLUMNS.min(runs.len()).max(1);
    let rows = runs.len().div_ceil(cols).max(1);
    let head = 28.0;
    let entries = legend_entries(runs);
    let widest = entries.iter().map(|(_, t)| text_px(t)).fold(0.0, f64::max);
    let width = (GAP + cols as f64 * (PANEL + GAP)).max(widest + 2.0 * GAP);
    let lines = legend_lines(&entries, width);
    let legend = 8.0 + LINE * lines.len() as f64;
    let height = head + rows as f64 * (PANEL + TITLE + GAP) + legend;
    let mut out = Svg::new(width, height, "");
    out.put(format_args!(
        r#"<text x="{GAP}" y="19" font-size="15">{}</text>"#,
        title.unwrap_or("End-effector paths")
    ));
    for (k, e) in runs.iter().enumerate() {
        let ox = GAP + (k % cols) as f64 * (PANEL + GAP);
        let oy = head + (k / cols) as f64 * (PANEL + TITLE + GAP);
        panel(&mut out, *e, k, ox, oy);
    }
    for (i, line) in lines.iter().enumerate() {
        let y = height - legend + LINE * (i + 1) as f64;
        let spans: Vec<String> = line
            .iter()
            .map(|&k| format!(r#"<tspan fill="{}">{}</tspan>"#, entries[k].0, entries[k].1))
            .collect();
        out.put(format_args!(
            r#"<text class="legend" x="{GAP}" y="{}" font-size="12" xml:space="preserve">{}</text>"#,
            r(y),
            spans.join("   ")
        ));
    }
    out.finish()
}
