//! Warm starts across horizons: the plan of one horizon, time-scaled to another, as the
//! start of the other's learning ([`super::prepare`]), so that the least-duration
//! bisection ([`super::duration`]) continues from the nearest feasible plan instead of
//! starting each horizon afresh from the least-norm plan.
//!
//! **Time scaling.** A plan over `N` samples slowed (or sped up) to `N'` samples of the
//! same `h` follows the same path: `x'(t') = x(t'·r)`, `r = N/N'`, so its input is
//! `ν'(t') = r²·ν(t'·r)` (the double integrator, eq. 6). With `ν` held over each sample
//! (zero-order hold), sample `k` of the new plan takes the mean of `r²·ν` over the old
//! samples' interval `[k·r, (k+1)·r)`: the velocity the old plan gains over that
//! interval, times `r`, so the scaled input's velocity at every new sample is the old
//! one's at the same point of the path, times `r`. The planner then projects it onto the
//! inputs that meet the targets exactly ([`crate::plan::planner::Planner::seed_null_space`],
//! eq. 23), which absorbs the rounding of the via points' samples.

use crate::plan::planner::Planner;

/// The input of `planner`'s plan (as served, [`Planner::input`], m/s²) time-scaled to
/// `samples` samples of the same sample time (see the module documentation), laid out
/// as a planner's `ν` (`2·samples` entries).
pub fn time_scaled_input(planner: &Planner, samples: usize) -> Vec<f64> {
    let n = planner.model().samples();
    let r = n as f64 / samples as f64;
    let mut out = Vec::with_capacity(2 * samples);
    for k in 0..samples {
        let (a, b) = (k as f64 * r, (k + 1) as f64 * r);
        let mut sum = nalgebra::Vector2::zeros();
        let mut j = a.floor() as usize;
        while (j as f64) < b && j < n {
            let overlap = b.min((j + 1) as f64) - a.max(j as f64);
            sum += overlap * planner.input(j);
            j += 1;
        }
        // Mean of ν over [a, b) (length r), times r².
        let nu = sum * r;
        out.push(nu.x);
        out.push(nu.y);
    }
    out
}
