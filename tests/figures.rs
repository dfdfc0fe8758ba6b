//! What the console and the figures show a user (issue 16, section 4): the reason of
//! every blocked run under the table, via points drawn in `paths.svg` with their times,
//! a one-scenario `paths.svg` whose legend fits, and at least 3 labelled ticks on every
//! panel of a time-series figure.

use std::path::Path;

use crate::common;
use common::{bin, scratch};

/// A scene with a via point at (0.415, 2.30) m at 0.3 s (tests/route.rs: met).
pub const VIA_SCENE: &str = "name = \"via_scene\"\n[target]\noffset_m = [0.25, 0.0]\n\
[[via]]\ntime_s = 0.3\nposition_m = [0.415, 2.30]\nvelocity_mps = [0.5, 0.0]\n\
[[obstacles]]\nshape = \"ball\"\npath_fraction = 0.5\npath_offset_m = 0.0\nradius_m = 0.05\n";

/// The numbers of attribute `name` in the start tag `tag`.
fn attr<'a>(tag: &'a str, name: &str) -> &'a str {
    let key = format!(" {name}=\"");
    let from = tag
        .find(&key)
        .unwrap_or_else(|| panic!("no {name} in {tag}"))
        + key.len();
    &tag[from..from + tag[from..].find('"').unwrap()]
}

fn num(tag: &str, name: &str) -> f64 {
    attr(tag, name).parse().unwrap()
}

/// Every start tag of `svg` that begins with `start`.
fn tags<'a>(svg: &'a str, start: &'a str) -> impl Iterator<Item = &'a str> + 'a {
    svg.match_indices(start)
        .map(move |(at, _)| &svg[at..at + svg[at..].find('>').unwrap()])
}

fn run_via_scene(dir: &Path) {
    std::fs::write(dir.join("via_scene.toml"), VIA_SCENE).unwrap();
    let run = bin()
        .current_dir(dir)
        .args(["run", "via_scene.toml", "--out", "out"])
        .output()
        .unwrap();
    assert!(run.status.success(), "{run:?}");
}

#[test]
fn the_default_run_names_every_blocked_reason_fig1f_too() {
    let dir = scratch("blocked");
    let run = bin()
        .current_dir(&dir)
        .args(["--out", "out"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    let line = stdout
        .lines()
        .find(|l| l.starts_with("fig1f: "))
        .unwrap_or_else(|| panic!("no reason for fig1f:\n{stdout}"));
    assert!(line.contains("target blocked by obstacle 0"), "{line}");
    assert!(line.contains("margin") && line.contains("short"), "{line}");

    // orbit's series: every panel has at least 3 labelled y ticks (its ν panel had one).
    let svg = std::fs::read_to_string(dir.join("out").join("orbit_series.svg")).unwrap();
    for k in 0..4 {
        // Panels: 40 px from the top, 104 px high, 22 px apart (series.rs); a y tick
        // label is `text-anchor="end"`, 11 px, 4 px below its tick.
        let (top, bottom) = (40.0 + k as f64 * 126.0, 40.0 + k as f64 * 126.0 + 104.0);
        let labels = tags(&svg, "<text ")
            .filter(|t| t.contains(r#"font-size="11.00" text-anchor="end""#))
            .filter(|t| (top..=bottom + 4.5).contains(&num(t, "y")))
            .count();
        assert!(
            labels >= 3,
            "orbit_series.svg panel {k}: {labels} tick labels"
        );
    }
}

#[test]
fn paths_svg_draws_the_via_point_at_its_place_and_its_legend_fits() {
    let dir = scratch("via");
    run_via_scene(&dir);
    let svg = std::fs::read_to_string(dir.join("out").join("paths.svg")).unwrap();
    let root = tags(&svg, "<svg ").next().unwrap();
    let width = num(root, "width");
    // The via point: a circle at (0.415, 2.30) m inside a group whose transform maps m
    // to px; that px lies inside the panel (16 px from the left, 50 px from the top,
    // 300 px wide).
    let group = tags(&svg, r#"<g class="via""#)
        .next()
        .expect("a via marker");
    assert_eq!(num(group, "data-time-s"), 0.3);
    let m: Vec<f64> = attr(group, "transform")
        .trim_start_matches("matrix(")
        .trim_end_matches(')')
        .split(' ')
        .map(|v| v.parse().unwrap())
        .collect();
    let at = svg.find(r#"<g class="via""#).unwrap();
    let circle = tags(&svg[at..], "<circle ").next().unwrap();
    let (x, y) = (num(circle, "cx"), num(circle, "cy"));
    assert!(
        (x - 0.415).abs() < 1e-9 && (y - 2.30).abs() < 1e-9,
        "{circle}"
    );
    let (px, py) = (m[0] * x + m[2] * y + m[4], m[1] * x + m[3] * y + m[5]);
    assert!(
        (16.0..316.0).contains(&px) && (50.0..350.0).contains(&py),
        "({px}, {py})"
    );
    // Its time, beside it.
    assert!(svg.contains(">via 0: 0.3 s</text>"), "no via time label");
    assert!(svg.contains("via point, its time"), "no legend entry");

    // One scenario: the legend's lines fit the width (12 px text, at most 7.8 px a
    // character: svg.rs' CHAR_PX) and the height.
    let height = num(root, "height");
    let lines: Vec<&str> = tags(&svg, r#"<text class="legend""#).collect();
    assert!(!lines.is_empty());
    for (at, _) in svg.match_indices(r#"<text class="legend""#) {
        let tag = &svg[at..at + svg[at..].find('>').unwrap()];
        let body = &svg[at + tag.len() + 1..at + svg[at..].find("</text>").unwrap()];
        let text: String = body
            .split('<')
            .map(|p| p.split_once('>').map_or(p, |(_, t)| t))
            .collect();
        let right = num(tag, "x") + text.chars().count() as f64 * 7.8;
        assert!(
            right <= width,
            "legend line {text:?} ends at {right} px of {width}"
        );
        assert!(num(tag, "y") <= height - 4.0, "{tag}");
    }
}
