//! The small SVG toolkit every figure shares: the document header and background
//! ([`Svg`]), a plot frame with linear or logarithmic scales ([`Plot`]), its axes with
//! ticks, grid lines, tick labels and unit-bearing axis titles ([`Plot::axes`]), and
//! "nice" tick positions ([`linear_ticks`], [`decade_ticks`]).
//!
//! The text goes into a `String`, and `fmt::Write` into a `String` cannot fail, so
//! [`Svg::put`] is the one place that discards that `Result`.

use std::fmt::{self, Write};

/// A pixel coordinate rounded to 0.01 px, the precision of every figure.
pub fn f2(x: f64) -> String {
    format!("{x:.2}")
}

/// Escapes `&`, `<` and `>` for SVG or HTML text.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// An SVG document being written: [`Svg::new`] writes the header and a white
/// background, [`Svg::finish`] closes it.
pub struct Svg {
    out: String,
}

impl Svg {
    /// Opens a `width` × `height` px document (sans-serif text) with a white background;
    /// `attributes` (e.g. `data-…="…"`) go on the root element as given.
    pub fn new(width: f64, height: f64, attributes: &str) -> Self {
        let mut svg = Svg { out: String::new() };
        let (w, h) = (f2(width), f2(height));
        svg.put(format_args!(
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif"{attributes}>"#
        ));
        svg.put(format_args!(
            r#"<rect width="100%" height="100%" fill="white"/>"#
        ));
        svg
    }

    /// Appends one line (a newline is added).
    pub fn put(&mut self, line: fmt::Arguments) {
        // Writing into a String cannot fail.
        let _ = self.out.write_fmt(line);
        self.out.push('\n');
    }

    /// Appends `text` as it is.
    pub fn raw(&mut self, text: &str) {
        self.out.push_str(text);
    }

    /// A text element at (`x`, `y`) in px, `size` px high; `extra` holds further
    /// attributes (`text-anchor="end"`, `fill="…"`); `text` is escaped.
    pub fn text(&mut self, x: f64, y: f64, size: f64, extra: &str, text: &str) {
        self.put(format_args!(
            r#"<text x="{}" y="{}" font-size="{}"{extra}>{}</text>"#,
            f2(x),
            f2(y),
            f2(size),
            escape(text)
        ));
    }

    /// A straight line from (`x1`, `y1`) to (`x2`, `y2`) in px with the given `style`
    /// attributes.
    pub fn line(&mut self, (x1, y1): (f64, f64), (x2, y2): (f64, f64), style: &str) {
        self.put(format_args!(
            r#"<line x1="{}" y1="{}" x2="{}" y2="{}" {style}/>"#,
            f2(x1),
            f2(y1),
            f2(x2),
            f2(y2)
        ));
    }

    /// A polyline through `points` (px) with the given `style` attributes.
    pub fn polyline(&mut self, points: impl IntoIterator<Item = (f64, f64)>, style: &str) {
        let d: Vec<String> = points
            .into_iter()
            .map(|(x, y)| format!("{},{}", f2(x), f2(y)))
            .collect();
        self.put(format_args!(
            r#"<polyline points="{}" fill="none" {style}/>"#,
            d.join(" ")
        ));
    }

    /// Closes the document and returns its text.
    pub fn finish(mut self) -> String {
        self.out.push_str("</svg>\n");
        self.out
    }
}

/// A rectangle in px: top-left corner, width and height.
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    /// Left edge, px.
    pub x: f64,
    /// Top edge, px.
    pub y: f64,
    /// Width, px.
    pub w: f64,
    /// Height, px.
    pub h: f64,
}

/// The room around a plot area, px.
#[derive(Clone, Copy, Debug)]
pub struct Margins {
    /// Left of the area (tick labels and the y title go here), px.
    pub left: f64,
    /// Right of the area, px.
    pub right: f64,
    /// Above the area (the figure's title), px.
    pub top: f64,
    /// Below the area (tick labels, the x title, legends), px.
    pub bottom: f64,
}

impl Margins {
    /// Margins of `left`, `right`, `top` and `bottom` px.
    pub const fn new(left: f64, right: f64, top: f64, bottom: f64) -> Self {
        Margins {
            left,
            right,
            top,
            bottom,
        }
    }

    /// The plot area inside a `width` × `height` px figure.
    pub fn frame(&self, width: f64, height: f64) -> Frame {
        Frame {
            x: self.left,
            y: self.top,
            w: width - self.left - self.right,
            h: height - self.top - self.bottom,
        }
    }
}

/// A map from data values onto `[0, 1]`, linear or logarithmic (base 10).
#[derive(Clone, Copy, Debug)]
pub struct Scale {
    lo: f64,
    hi: f64,
    log: bool,
}

impl Scale {
    /// The linear scale from `lo` to `hi` (an empty range is widened by 1).
    pub fn linear(lo: f64, hi: f64) -> Self {
        let hi = if hi > lo { hi } else { lo + 1.0 };
        Scale { lo, hi, log: false }
    }

    /// The logarithmic scale from `lo` to `hi` (both > 0).
    pub fn log(lo: f64, hi: f64) -> Self {
        let hi = if hi > lo { hi } else { lo * 10.0 };
        Scale {
            lo: lo.log10(),
            hi: hi.log10(),
            log: true,
        }
    }

    fn unit(&self, v: f64) -> f64 {
        let v = if self.log { v.log10() } else { v };
        (v - self.lo) / (self.hi - self.lo)
    }

    /// Whether `v` lies in the range (with a small tolerance).
    fn contains(&self, v: f64) -> bool {
        let u = self.unit(v);
        (-1e-9..=1.0 + 1e-9).contains(&u)
    }
}

/// A tick: a position in data units and its label.
#[derive(Clone, Debug)]
pub struct Tick {
    /// The position, in the axis' data units.
    pub value: f64,
    /// The label printed beside it.
    pub label: String,
}

/// A plot area: a frame in px and the scales of its two axes.
#[derive(Clone, Copy, Debug)]
pub struct Plot {
    /// The plot area in px.
    pub frame: Frame,
    /// The horizontal scale.
    pub x: Scale,
    /// The vertical scale (values grow upwards).
    pub y: Scale,
}

/// What [`Plot::axes`] draws beside the frame.
pub struct Axes<'a> {
    /// Ticks along the bottom edge.
    pub x_ticks: &'a [Tick],
    /// Ticks along the left edge.
    pub y_ticks: &'a [Tick],
    /// Title under the x tick labels (with its unit), or `None` for no labels at all
    /// (the ticks and grid lines stay), as in the upper panels of a stack.
    pub x_title: Option<&'a str>,
    /// Title left of the y tick labels, rotated, with its unit.
    pub y_title: &'a str,
}

impl Plot {
    /// The px column of the data value `v`.
    pub fn px(&self, v: f64) -> f64 {
        self.frame.x + self.x.unit(v) * self.frame.w
    }

    /// The px row of the data value `v`.
    pub fn py(&self, v: f64) -> f64 {
        self.frame.y + (1.0 - self.y.unit(v)) * self.frame.h
    }

    /// The px position of the data point (`x`, `y`).
    pub fn p(&self, x: f64, y: f64) -> (f64, f64) {
        (self.px(x), self.py(y))
    }

    /// Draws the frame, light grid lines and tick marks at the ticks inside the range,
    /// the tick labels and the axis titles.
    pub fn axes(&self, svg: &mut Svg, axes: &Axes) {
        let Frame { x, y, w, h } = self.frame;
        let grid = r##"stroke="#e4e4e4""##;
        let tick = r##"stroke="#444""##;
        for t in axes.x_ticks.iter().filter(|t| self.x.contains(t.value)) {
            let px = self.px(t.value);
            svg.line((px, y), (px, y + h), grid);
            svg.line((px, y + h), (px, y + h + 4.0), tick);
            if axes.x_title.is_some() {
                svg.text(px, y + h + 16.0, 11.0, r#" text-anchor="middle""#, &t.label);
            }
        }
        for t in axes.y_ticks.iter().filter(|t| self.y.contains(t.value)) {
            let py = self.py(t.value);
            svg.line((x, py), (x + w, py), grid);
            svg.line((x - 4.0, py), (x, py), tick);
            svg.text(x - 6.0, py + 4.0, 11.0, r#" text-anchor="end""#, &t.label);
        }
        svg.put(format_args!(
            r##"<rect x="{}" y="{}" width="{}" height="{}" fill="none" stroke="#444"/>"##,
            f2(x),
            f2(y),
            f2(w),
            f2(h)
        ));
        if let Some(title) = axes.x_title {
            svg.text(
                x + w / 2.0,
                y + h + 32.0,
                12.0,
                r#" text-anchor="middle""#,
                title,
            );
        }
        let label_width = axes
            .y_ticks
            .iter()
            .map(|t| t.label.chars().count())
            .max()
            .unwrap_or(0) as f64;
        let (tx, ty) = (x - 14.0 - 6.5 * label_width, y + h / 2.0);
        svg.text(
            tx,
            ty,
            12.0,
            &format!(
                r#" text-anchor="middle" transform="rotate(-90 {} {})""#,
                f2(tx),
                f2(ty)
            ),
            axes.y_title,
        );
    }
}

/// About `count` evenly spaced ticks at 1, 2 or 5 × 10ᵏ covering `[lo, hi]`, and never
/// fewer than 3 (the step shrinks along 5, 2, 1 × 10ᵏ until 3 fit: an interval of length
/// `L` holds at least `⌊L / step⌋` multiples of the step), labelled with
/// `factor × value` (e.g. 1000 to label metres in mm) to just the digits the step needs.
pub fn linear_ticks(lo: f64, hi: f64, count: usize, factor: f64) -> Vec<Tick> {
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo {
        return Vec::new();
    }
    let raw = (hi - lo) / count.max(1) as f64;
    let magnitude = 10f64.powf(raw.log10().floor());
    let mut step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * magnitude)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * magnitude);
    // A tick that misses an end by rounding only still counts.
    let ends = |step: f64| {
        (
            (lo / step - 1e-9).ceil() as i64,
            (hi / step + 1e-9).floor() as i64,
        )
    };
    while ends(step).1 - ends(step).0 + 1 < 3 {
        step = smaller_step(step);
    }
    let (first, last) = ends(step);
    let decimals = (-(step * factor).log10().floor()).max(0.0) as usize;
    (first..=last)
        .map(|k| {
            let value = k as f64 * step;
            let shown = value * factor;
            // No "-0".
            let shown = if shown.abs() < 0.5 * step * factor {
                0.0
            } else {
                shown
            };
            Tick {
                value,
                label: format!("{shown:.decimals$}").replace('-', "−"),
            }
        })
        .collect()
}

/// The next smaller step of the 1, 2, 5 × 10ᵏ sequence below `step`.
fn smaller_step(step: f64) -> f64 {
    let magnitude = 10f64.powf(step.log10().floor());
    let mantissa = (step / magnitude).round();
    if mantissa >= 5.0 {
        2.0 * magnitude
    } else if mantissa >= 2.0 {
        magnitude
    } else {
        0.5 * magnitude
    }
}

/// Ticks at each power of ten from `10^lo_exp` to `10^hi_exp`, labelled `1e-3`.
pub fn decade_ticks(lo_exp: i32, hi_exp: i32) -> Vec<Tick> {
    (lo_exp..=hi_exp)
        .map(|k| Tick {
            value: 10f64.powi(k),
            label: format!("1e{k}"),
        })
        .collect()
}

/// The smallest and the largest finite value of `values`, or `None` when there is none.
pub fn finite_range(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_cover_the_range() {
        let t = linear_ticks(-0.012, 0.031, 5, 1e3);
        let labels: Vec<&str> = t.iter().map(|t| t.label.as_str()).collect();
        assert_eq!(labels, ["−10", "0", "10", "20", "30"]);
        let t = linear_ticks(0.0, 0.6, 6, 1.0);
        let labels: Vec<&str> = t.iter().map(|t| t.label.as_str()).collect();
        assert_eq!(labels, ["0.0", "0.1", "0.2", "0.3", "0.4", "0.5", "0.6"]);
        assert!(linear_ticks(1.0, 1.0, 5, 1.0).is_empty());
    }

    /// Random ranges (seeded), wide and tiny, symmetric and lopsided, far from 0 and
    /// across it: at least 3 ticks inside, increasing, with distinct labels.
    #[test]
    fn every_range_gets_at_least_three_distinct_labelled_ticks() {
        let mut rng = crate::rng::SplitMix64::new(16);
        let mut ranges = vec![
            (-0.06, 1.0),
            (-1e-12, 3e-13),
            (1.0, 1.0 + 1e-9),
            (-2000.0, 5.0),
            (0.999, 1.001),
            (-3.2e5, -3.1e5),
        ];
        for _ in 0..2000 {
            let centre = (rng.unit() - 0.5) * 10f64.powf(rng.unit() * 12.0 - 6.0);
            let width = 10f64
                .powf(rng.unit() * 16.0 - 10.0)
                .max(1e-9 * centre.abs());
            let left = rng.unit();
            ranges.push((centre - left * width, centre + (1.0 - left) * width));
        }
        for (lo, hi) in ranges {
            if hi <= lo {
                continue;
            }
            for count in [4, 6] {
                let t = linear_ticks(lo, hi, count, 1.0);
                let inside: Vec<&Tick> = t
                    .iter()
                    .filter(|t| {
                        t.value >= lo - 1e-9 * (hi - lo) && t.value <= hi + 1e-9 * (hi - lo)
                    })
                    .collect();
                assert!(inside.len() >= 3, "[{lo:e}, {hi:e}] count {count}: {t:?}");
                assert!(t.windows(2).all(|w| w[0].value < w[1].value), "{t:?}");
                let mut labels: Vec<&str> = t.iter().map(|t| t.label.as_str()).collect();
                labels.dedup();
                assert_eq!(labels.len(), t.len(), "[{lo:e}, {hi:e}]: labels {labels:?}");
            }
        }
    }

    #[test]
    fn scales_map_ends_to_the_frame_edges() {
        let plot = Plot {
            frame: Frame {
                x: 10.0,
                y: 20.0,
                w: 100.0,
                h: 50.0,
            },
            x: Scale::log(1e-4, 1e-2),
            y: Scale::linear(-1.0, 1.0),
        };
        assert!((plot.px(1e-3) - 60.0).abs() < 1e-9);
        assert!((plot.py(1.0) - 20.0).abs() < 1e-12);
        assert!((plot.py(-1.0) - 70.0).abs() < 1e-12);
    }
}
