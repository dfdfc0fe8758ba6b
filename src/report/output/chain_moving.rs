//! What an n-link run among moving obstacles adds to its outputs (nothing in a static
//! scene, so its files keep their bytes), as a two-link run has it
//! ([`super::csv`], [`super::json`], [`super::html`]):
//!
//! - the CSV ends with `o{i}_x,o{i}_y` per obstacle `i` (0-based, in file order, static
//!   ones too): its centre (for a polygon the mean of its vertices) moved by its
//!   motion to the row's time (m), and `o{i}_present` 1 while it exists, else 0;
//! - `summary.json`'s obstacles carry `motion` and its keys, `appear_s`, `vanish_s`
//!   ([`super::json::motion`]), and the run its `obstacle_prediction`;
//! - the viewer's `obstacle_tracks` are each moving obstacle's centre every 10 ms
//!   (`t_s`, `center_m`; `null` for one that does not move), which the page draws as
//!   the two-link page does; `paths.svg` draws a moving obstacle faded at `t = 0`,
//!   T/3, 2T/3 and T with its track dashed ([`super::svg`]).

use super::json::{extend, motion, obstacle};
use super::num;
use crate::run::{chain_is_moving, ChainEpisode};
use nalgebra::Point2;
use serde_json::{json, Value};

/// The CSV columns after the n-link run's: `o{i}_x,o{i}_y,o{i}_present` per obstacle
/// in a moving scene, none in a static one.
pub fn header(e: &ChainEpisode) -> String {
    if !chain_is_moving(&e.scenario) {
        return String::new();
    }
    (0..e.scenario.obstacles.len())
        .map(|i| format!(",o{i}_x,o{i}_y,o{i}_present"))
        .collect()
}

/// Obstacle `k`'s centre at `t` (s), in m (module doc).
fn center(e: &ChainEpisode, k: usize, t: f64) -> Point2<f64> {
    let s = &e.scenario;
    s.obstacles[k].center() + s.motions[k].motion.offset(t)
}

/// The CSV cells of [`header`]'s columns at `t` (s).
pub fn cells(e: &ChainEpisode, t: f64) -> Vec<String> {
    if !chain_is_moving(&e.scenario) {
        return Vec::new();
    }
    let mut out = Vec::with_capacity(3 * e.scenario.obstacles.len());
    for (k, m) in e.scenario.motions.iter().enumerate() {
        let c = center(e, k, t);
        out.extend([num(c.x), num(c.y), u8::from(m.present(t)).to_string()]);
    }
    out
}

/// `summary.json`'s keys of a moving scene (module doc), to replace the static ones;
/// `None` in a static scene.
pub fn summary(e: &ChainEpisode) -> Option<Value> {
    let s = &e.scenario;
    if !chain_is_moving(s) {
        return None;
    }
    let obstacles: Vec<Value> = s
        .obstacles
        .iter()
        .zip(&s.motions)
        .map(|(o, m)| {
            let mut j = obstacle(o);
            extend(&mut j, motion(m));
            j
        })
        .collect();
    Some(json!({
        "obstacles": obstacles,
        "obstacle_prediction": s.obstacle_prediction.name(),
    }))
}

/// The viewer's `obstacle_tracks` (module doc).
pub fn tracks(e: &ChainEpisode) -> Value {
    let s = &e.scenario;
    let times = super::html::track_times(e.rows.iter().map(|r| r.t), s.arm.dt);
    (0..s.obstacles.len())
        .map(|k| match s.motions.get(k) {
            Some(m) if m.motion.moves() => {
                let centers: Vec<[f64; 2]> = times
                    .iter()
                    .map(|t| {
                        let c = center(e, k, *t);
                        [c.x, c.y]
                    })
                    .collect();
                json!({ "t_s": times, "center_m": centers })
            }
            _ => Value::Null,
        })
        .collect::<Vec<_>>()
        .into()
}
