//! The timing of a route's tip path, shared by the two-link grid route
//! ([`super::Route::tip_path`]) and the n-link sampling route
//! (the `plan::chain` route): each leg's dense tip points timed by a quintic
//! in arc length (rest to rest) plus a cubic Hermite term for the leg's end
//! velocities, the samples smoothed by two passes of a moving average, and the
//! double integrator's input (eq. 6) that follows them.

use super::Waypoint;
use nalgebra::{Point2, SVector, Vector2};

/// Dense tip points (m) along a polyline of joint-space points `leg`, at most
/// `step` (rad, max-norm) apart, with `tip` the forward kinematics; a leg of one
/// point gives that point twice (a segment of no length).
pub fn dense_tips<const D: usize>(
    leg: &[SVector<f64, D>],
    step: f64,
    tip: impl Fn(&SVector<f64, D>) -> Point2<f64>,
) -> Vec<Point2<f64>> {
    let mut pts = Vec::new();
    for seg in leg.windows(2) {
        let n = ((seg[1] - seg[0]).amax() / step).ceil().max(1.0) as usize;
        for k in 0..n {
            let q = seg[0] + (seg[1] - seg[0]) * (k as f64 / n as f64);
            pts.push(tip(&q));
        }
    }
    pts.push(tip(leg.last().expect("a leg has points")));
    if pts.len() == 1 {
        // A leg of one point stays there: a segment of no length.
        pts.push(pts[0]);
    }
    pts
}

/// The tip path of a route through the joint-space legs `legs` (rad), sampled at the
/// plan's samples `0..=N` of `h` (s): each leg's tips every 2 mrad by `tip`
/// ([`dense_tips`]), timed by [`tip_path`] from the start velocity `v0` (m/s) and
/// smoothed over [`super::SMOOTHING_S`]. For either arm: the two-link grid's route and
/// the n-link sampling route.
pub fn route_tip_path<const D: usize>(
    legs: &[Vec<SVector<f64, D>>],
    tip: impl Fn(&SVector<f64, D>) -> Point2<f64>,
    (h, v0): (f64, Vector2<f64>),
    waypoints: &[Waypoint],
) -> Vec<Point2<f64>> {
    let dense: Vec<_> = legs
        .iter()
        .map(|leg| dense_tips(leg, 0.002, &tip))
        .collect();
    let smoothing = ((super::SMOOTHING_S / h).round() as usize).max(1);
    tip_path(&dense, h, v0, (waypoints, smoothing))
}

/// The double integrator's input (eq. 6) that follows the tip path `r` of a route with
/// `waypoints` ([`route_tip_path`]), from the start velocity `v0` (m/s) to the last
/// waypoint's ([`path_input`]).
pub fn route_input(
    r: &[Point2<f64>],
    h: f64,
    v0: Vector2<f64>,
    waypoints: &[Waypoint],
) -> Vec<f64> {
    let vend = waypoints.last().map_or(Vector2::zeros(), |w| w.velocity);
    path_input(r, h, v0, vend)
}

/// The tip path of a route, sampled at the plan's samples `0..=N` of `h` (s): leg `k`
/// through its dense tip points `legs[k]` (m), timed from its start sample to its
/// waypoint's by [`time_leg`] (from the start velocity `v0`, m/s, to each waypoint's),
/// then smoothed over `smoothing` samples each way ([`smooth`]). A waypoint at the
/// previous one's sample (or before it) gives a leg of no time: it is at its end at
/// once.
pub fn tip_path(
    legs: &[Vec<Point2<f64>>],
    h: f64,
    v0: Vector2<f64>,
    (waypoints, smoothing): (&[Waypoint], usize),
) -> Vec<Point2<f64>> {
    let samples = waypoints.last().map_or(0, |w| w.sample);
    let mut r = Vec::with_capacity(samples + 1);
    let (mut s0, mut va) = (0usize, v0);
    for (pts, w) in legs.iter().zip(waypoints) {
        let steps = w.sample.saturating_sub(s0);
        time_leg(&mut r, pts, (steps, h), (va, w.velocity));
        s0 = s0.max(w.sample);
        va = w.velocity;
    }
    smooth(&r, smoothing)
}

/// Appends to `r` the samples of one leg through the dense tip points `pts` (m), over
/// `steps` samples of `h` (s): `u = j h/τ`, arc length `s = (10u³ − 15u⁴ + 6u⁵)·total`,
/// plus `τ (v_a h₁₀(u) + v_b h₁₁(u))` for the leg's start and end velocities
/// `(v_a, v_b)` (m/s). The leg's first sample is left out when `r` already holds the
/// previous leg's last one.
pub fn time_leg(
    r: &mut Vec<Point2<f64>>,
    pts: &[Point2<f64>],
    (steps, h): (usize, f64),
    (va, vb): (Vector2<f64>, Vector2<f64>),
) {
    let mut arc = vec![0.0];
    for p in pts.windows(2) {
        arc.push(arc.last().copied().unwrap_or(0.0) + (p[1] - p[0]).norm());
    }
    let total = arc.last().copied().unwrap_or(0.0);
    let tau = steps as f64 * h;
    let start = if r.is_empty() { 0 } else { 1 };
    let mut cursor = 0;
    for j in start..=steps {
        let u = if steps == 0 { 1.0 } else { j as f64 * h / tau };
        let s = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u) * total;
        while cursor + 2 < arc.len() && arc[cursor + 1] < s {
            cursor += 1;
        }
        let span = (arc[cursor + 1] - arc[cursor]).max(1e-15);
        let f = ((s - arc[cursor]) / span).clamp(0.0, 1.0);
        let p = pts[cursor] + (pts[cursor + 1] - pts[cursor]) * f;
        let h10 = u * u * u - 2.0 * u * u + u;
        let h11 = u * u * u - u * u;
        r.push(p + tau * (va * h10 + vb * h11));
    }
}

/// Two passes of a moving average of half-width `w` samples, the ends held.
pub fn smooth(r: &[Point2<f64>], w: usize) -> Vec<Point2<f64>> {
    let n = r.len();
    if n < 3 {
        return r.to_vec();
    }
    let pass = |x: &[Point2<f64>]| -> Vec<Point2<f64>> {
        let at = |k: isize| x[k.clamp(0, n as isize - 1) as usize].coords;
        let mut out = Vec::with_capacity(n);
        let mut sum: Vector2<f64> = (-(w as isize)..=w as isize).map(at).sum();
        let count = (2 * w + 1) as f64;
        for k in 0..n as isize {
            out.push(Point2::from(sum / count));
            sum += at(k + w as isize + 1) - at(k - w as isize);
        }
        out
    };
    let mut out = pass(&pass(r));
    out[0] = r[0];
    out[n - 1] = r[n - 1];
    out
}

/// The double integrator's input (eq. 6) that follows the sampled path `r` (m, samples
/// `0..=N` of `h` s): with `v(j)` the central difference of the path (`v0` at the
/// start, `vend` at the end, m/s), `ν(j) = (v(j+1) − v(j))/h`, in m/s², laid out as the
/// planners' `ν` (`x, y` per sample).
pub fn path_input(r: &[Point2<f64>], h: f64, v0: Vector2<f64>, vend: Vector2<f64>) -> Vec<f64> {
    let n = r.len().saturating_sub(1);
    let v = |j: usize| -> Vector2<f64> {
        if j == 0 {
            v0
        } else if j == n {
            vend
        } else {
            (r[j + 1] - r[j - 1]) / (2.0 * h)
        }
    };
    let mut nu = Vec::with_capacity(2 * n);
    for j in 0..n {
        let a = (v(j + 1) - v(j)) / h;
        nu.push(a.x);
        nu.push(a.y);
    }
    nu
}
