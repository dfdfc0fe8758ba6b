//! Statistics of measured numbers, one implementation each: quantiles by nearest rank,
//! the median, and least-squares slopes on log-log axes (growth exponents and orders of
//! convergence).
//!
//! Two definitions of the middle are kept apart on purpose: [`quantile`] at `q = 0.5`
//! is the nearest-rank median (always one of the values, the lower of the two middle
//! ones for an even count), while [`median`] averages the two middle values.

/// The `q`-quantile (`q` in 0..1) of `sorted` (ascending) by nearest rank: the value
/// of rank `⌈q·n⌉`, clamped to 1..n; `None` when empty.
///
/// ```
/// use trajred::report::stats::quantile;
/// let t: Vec<f64> = (1..=100).map(f64::from).collect();
/// assert_eq!(quantile(&t, 0.99), Some(99.0));
/// assert_eq!(quantile(&[], 0.5), None);
/// ```
pub fn quantile(sorted: &[f64], q: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let rank = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    Some(sorted[rank - 1])
}

/// The median of `t` (any order): the middle value, or the mean of the two middle
/// values for an even count; 0 when empty.
///
/// ```
/// use trajred::report::stats::median;
/// assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
/// ```
pub fn median(t: &[f64]) -> f64 {
    let mut s = t.to_vec();
    s.sort_by(f64::total_cmp);
    match s.len() {
        0 => 0.0,
        n if n % 2 == 1 => s[n / 2],
        n => 0.5 * (s[n / 2 - 1] + s[n / 2]),
    }
}

/// The sums `(Σ(x − x̄)(y − ȳ), Σ(x − x̄)²)` of a least-squares line through `points`,
/// whose slope is their ratio; `x̄` and `ȳ` are the means over `count` points.
fn slope_sums(points: &[(f64, f64)]) -> (f64, f64) {
    let count = points.len() as f64;
    let mx = points.iter().map(|p| p.0).sum::<f64>() / count;
    let my = points.iter().map(|p| p.1).sum::<f64>() / count;
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = points.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    (sxy, sxx)
}

/// The least-squares slope `k` of `ln t` against `ln n` over `points` `(n, t)` (time ∝
/// Nᵏ), points with `n` or `t` not positive left out; `None` with fewer than two
/// distinct sizes.
///
/// ```
/// use trajred::report::stats::growth_exponent;
/// let points = [(100.0, 3.0e-4), (200.0, 1.2e-3), (400.0, 4.8e-3)];
/// assert!((growth_exponent(&points).unwrap() - 2.0).abs() < 1e-12);
/// ```
pub fn growth_exponent(points: &[(f64, f64)]) -> Option<f64> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|(n, t)| *n > 0.0 && *t > 0.0)
        .map(|(n, t)| (n.ln(), t.ln()))
        .collect();
    let (sxy, sxx) = slope_sums(&pts);
    (pts.len() >= 2 && sxx > 0.0).then(|| sxy / sxx)
}

/// The least-squares slope of `ln y` against `ln x` (pairs in order), every point
/// kept: NaN (or infinite) when fewer than two distinct `x` or a value is not positive.
/// An order of convergence: `error ∝ dtᵏ`.
///
/// ```
/// use trajred::report::stats::log_log_slope;
/// let k = log_log_slope(&[1e-3, 2e-3, 4e-3], &[1e-6, 4e-6, 1.6e-5]);
/// assert!((k - 2.0).abs() < 1e-12);
/// ```
pub fn log_log_slope(x: &[f64], y: &[f64]) -> f64 {
    let pts: Vec<(f64, f64)> = x.iter().zip(y).map(|(a, b)| (a.ln(), b.ln())).collect();
    let (sxy, sxx) = slope_sums(&pts);
    sxy / sxx
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantile_is_nearest_rank() {
        let t: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(quantile(&t, 0.5), Some(50.0));
        assert_eq!(quantile(&t, 0.99), Some(99.0));
        assert_eq!(quantile(&t, 1.0), Some(100.0));
        assert_eq!(quantile(&[3.0], 0.99), Some(3.0));
        assert_eq!(quantile(&[1.0, 2.0], 0.5), Some(1.0));
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
        assert_eq!(median(&[]), 0.0);
    }

    #[test]
    fn growth_exponent_of_a_line_and_of_too_few_points() {
        let pts: Vec<(f64, f64)> = [150.0, 300.0, 600.0, 1200.0]
            .iter()
            .map(|&n| (n, 2.0e-8 * n))
            .collect();
        assert!((growth_exponent(&pts).unwrap() - 1.0).abs() < 1e-12);
        assert_eq!(growth_exponent(&pts[..1]), None);
    }

    #[test]
    fn log_log_slope_keeps_every_point() {
        let (x, y): (Vec<f64>, Vec<f64>) = (1..=4).map(|k| (k as f64, 3.0 * k as f64)).unzip();
        assert!((log_log_slope(&x, &y) - 1.0).abs() < 1e-12);
        assert!(log_log_slope(&[1.0], &[2.0]).is_nan());
        assert_eq!(growth_exponent(&[(1.0, 2.0)]), None);
    }
}
