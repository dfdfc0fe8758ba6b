//! The least duration of a run whose plan breaks a torque or speed limit, and the run
//! stretched to it (`stretch = true`, `trajred run --stretch`): the time
//! parameterisation of the same task, from the same optimiser.
//!
//! **Scaling.** A horizon of `N'` samples turns the task over `T = N h` into one over
//! `T' = N' h` ([`scaled`]): every via point's time is scaled by `T'/T` (rounded to a
//! sample) and its velocity by `T/T'` (the same path, slower), the target stays the
//! point at rest at the end. Obstacles, their motion and the hold keep their own times.
//!
//! **Feasible.** A horizon is feasible when [`prepare`] of the scaled scenario is not
//! blocked by a limit reason (it blocks every plan whose `|Γᵢ|`, joint angles or speeds
//! break a limit, without margin: [`crate::run::plan_breach`]) and its plan ends at rest
//! at its goal ([`feasible`]): a plan within the exact limits exists. That is the
//! least duration (`least_duration_s`), the quantity an optimiser's shortest feasible
//! horizon is compared with (without the plan's margin).
//!
//! **Run.** The plan aims at [`LIMIT_MARGIN`] inside every limit so that the feedback
//! terms have room before the motor saturates; near the least duration it may keep the
//! limits without reaching that margin. A stretched run uses the shortest horizon whose
//! plan also keeps half its margin ([`feasible_with_margin`]: `|Γᵢ| ≤ (1 − m/2)·limit`,
//! `|q̇ᵢ|` likewise, `JOINT_MARGIN/2` inside the stops; as a plan is judged clear at
//! half the clearance margin), reported as `stretched_to_s`. A horizon feasible so is
//! feasible (the same plan, a stricter judgement), so that search starts from the
//! least duration's bracket ([`stretch_duration`]).
//!
//! **Bisection.** The plan at `T` breaks a limit, so `T` is the infeasible lower end.
//! The upper end doubles from `2T` until a horizon is feasible, up to
//! [`STRETCH_CAP`]` · T` (and [`MAX_SAMPLES`] samples); none feasible there gives no
//! least duration. Bisection over the whole samples between them then stops when the
//! two ends are at most 1 ms apart (or one sample, when `h` > 1 ms): the feasible end
//! is the least duration. Deterministic: each [`prepare`] counts its budget in
//! evaluations, not time. It builds at most `log₂(STRETCH_CAP)` plans for the bracket
//! and `⌈log₂((STRETCH_CAP − 1) T / 1 ms)⌉` for the bisection (18 for `T` = 0.6 s),
//! counted in [`LeastDuration::plans`]. The stretched horizon's search brackets from the
//! least duration upward by gaps of 2, 4, 8, … ms and bisects the same way.

use super::limits::plan_breach;
use super::outcome::{BlockReason, EpisodeError};
use super::prepare::{prepare, Prepared};
use crate::plan::regime::{JOINT_MARGIN, LIMIT_MARGIN};
use crate::scenario::{Scenario, MAX_SAMPLES};

/// The longest horizon the bisection tries, as a multiple of the scenario's `T`.
pub const STRETCH_CAP: usize = 16;

/// The resolution of the least duration, in s.
pub const DURATION_RESOLUTION: f64 = 1e-3;

/// What keeps a prepared plan from running within its scenario's limits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Breach {
    /// The plan breaks a torque or speed limit of joint `joint` (0 at the base): a
    /// longer horizon may keep it.
    Plan {
        /// The joint.
        joint: usize,
    },
    /// A limit that no horizon changes: the holding torque at the target, or a joint
    /// limit (of the target's pose or of the plan).
    Fixed,
}

/// The least duration of a run ([`least_duration`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LeastDuration {
    /// The shortest feasible horizon, in s; `None` when none up to
    /// [`STRETCH_CAP`]` · T` is.
    pub seconds: Option<f64>,
    /// Its number of samples (0 when none).
    pub samples: usize,
    /// The plans the search built ([`prepare`] calls, count).
    pub plans: usize,
    /// The longest horizon found infeasible, in samples (the bracket's lower end).
    pub infeasible: usize,
}

/// What a run's stretch did (summary.json's `least_duration_s`, `stretched_to_s`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StretchUse {
    /// The least duration, when it was searched and found, in s.
    pub least_duration: Option<f64>,
    /// The horizon the run used instead of its own, when it was stretched, in s: the
    /// shortest whose plan keeps half its margin inside the limits
    /// ([`feasible_with_margin`]), at or above the least duration.
    pub stretched_to: Option<f64>,
    /// The plans the search built (count; 0: not searched).
    pub plans: usize,
}

/// `scenario` over a horizon of `samples` samples (`T' = samples · h`), its via
/// points' times scaled by `T'/T` to the nearest sample and their velocities by `T/T'`.
pub fn scaled(scenario: &Scenario, samples: usize) -> Scenario {
    let ratio = samples as f64 / scenario.samples as f64;
    let mut out = scenario.clone();
    // Times to the nearest ns, so that 344 samples of 1 ms read 0.344 s.
    let time = |k: f64| (k * scenario.dt * 1e9).round() / 1e9;
    out.samples = samples;
    out.duration = time(samples as f64);
    for v in &mut out.vias {
        v.time = time((v.time / scenario.dt * ratio).round());
        v.velocity /= ratio;
    }
    out
}

/// The limit that the prepared run `prepared` breaks, if any: read off the limit
/// block of [`prepare`] (which blocks every plan that breaks a limit).
pub fn breach(prepared: &Prepared) -> Option<Breach> {
    if let Some(b) = &prepared.blocked {
        return match b.reason {
            // The plan (and its fallback) broke a torque or speed limit
            // ([`crate::run::plan_breach`]): a longer horizon may keep it.
            BlockReason::TorqueLimit {
                joint,
                in_plan: true,
                ..
            }
            | BlockReason::SpeedLimit { joint, .. } => Some(Breach::Plan { joint }),
            // A block said from the target alone (the holding torque, the target's
            // pose outside the stops), or a plan outside the joint stops, holds for
            // every horizon.
            BlockReason::TorqueLimit { .. } | BlockReason::JointLimit { .. } => Some(Breach::Fixed),
            _ => None,
        };
    }
    // Not blocked: `prepare` blocks every plan that breaks a limit
    // ([`crate::run::plan_breach`]), so this plan keeps them all.
    None
}

/// True when the run of `scenario` over `samples` samples is feasible (see the module
/// documentation): [`prepare`] of the [`scaled`] scenario is not blocked by a limit,
/// its plan keeps every limit ([`breach`]), and it ends within half the scenario's
/// position and speed tolerances of its goal at rest (a plan that gives up the target
/// to keep a limit is no plan of the task; the other half is the tracking's).
pub fn feasible(scenario: &Scenario, samples: usize) -> Result<bool, EpisodeError> {
    judged(scenario, samples, false)
}

/// True when the run of `scenario` over `samples` samples is [`feasible`] and its plan
/// keeps half its margin inside every limit (`(1 − LIMIT_MARGIN/2)` of a torque or speed
/// limit, `JOINT_MARGIN/2` inside a joint's stops; [`half_margin`]).
pub fn feasible_with_margin(scenario: &Scenario, samples: usize) -> Result<bool, EpisodeError> {
    judged(scenario, samples, true)
}

/// [`feasible`], and with `margin` [`feasible_with_margin`].
fn judged(scenario: &Scenario, samples: usize, margin: bool) -> Result<bool, EpisodeError> {
    let s = scaled(scenario, samples);
    let prepared = prepare(&s)?;
    let planner = prepared.controller.planner();
    let (x, v) = planner.state(s.samples);
    let at_rest = (x - prepared.goal).norm() <= 0.5 * s.position_tolerance
        && v.norm() <= 0.5 * s.speed_tolerance;
    let kept = breach(&prepared).is_none();
    Ok(at_rest && kept && !(margin && plan_breach(planner, &half_margin(&s)).is_some()))
}

/// `scenario` with its limits drawn in by half the plan's margin: torque and speed limits
/// times `1 − LIMIT_MARGIN/2`, joint stops `JOINT_MARGIN/2` inside.
pub fn half_margin(scenario: &Scenario) -> Scenario {
    let mut s = scenario.clone();
    let k = 1.0 - 0.5 * LIMIT_MARGIN;
    for i in 0..2 {
        s.torque_limits[i] = s.torque_limits[i].map(|l| k * l);
        s.velocity_limits[i] = s.velocity_limits[i].map(|l| k * l);
        s.joint_limits[i] =
            s.joint_limits[i].map(|[lo, hi]| [lo + 0.5 * JOINT_MARGIN, hi - 0.5 * JOINT_MARGIN]);
    }
    s
}

/// The first horizon of `tries` (increasing, in samples) above `lo` (infeasible) that
/// `test` finds feasible, none above `cap`, then bisected down to `step` samples:
/// `(least, infeasible end, plans)`, `least` `None` when no try is feasible.
fn search(
    mut lo: usize,
    tries: impl Iterator<Item = usize>,
    step: usize,
    mut test: impl FnMut(usize) -> Result<bool, EpisodeError>,
) -> Result<LeastDuration, EpisodeError> {
    let mut plans = 0;
    let mut hi = None;
    for try_n in tries {
        if try_n <= lo {
            continue;
        }
        plans += 1;
        if test(try_n)? {
            hi = Some(try_n);
            break;
        }
        lo = try_n;
    }
    let Some(mut hi) = hi else {
        return Ok(LeastDuration {
            seconds: None,
            samples: 0,
            plans,
            infeasible: lo,
        });
    };
    while hi - lo > step {
        let mid = lo + (hi - lo) / 2;
        plans += 1;
        if test(mid)? {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Ok(LeastDuration {
        seconds: None,
        samples: hi,
        plans,
        infeasible: lo,
    })
}

/// The bisection's resolution for `scenario`, in samples: 1 ms, at least one sample.
fn resolution(scenario: &Scenario) -> usize {
    ((DURATION_RESOLUTION / scenario.dt).round() as usize).max(1)
}

/// `found` with its duration in s (the [`scaled`] scenario's, to the ns).
fn with_seconds(scenario: &Scenario, mut found: LeastDuration) -> LeastDuration {
    if found.samples > 0 {
        found.seconds = Some(scaled(scenario, found.samples).duration);
    }
    found
}

/// The least duration of `scenario`, whose plan over `T` breaks a limit: bracketed by
/// doubling and found by bisection to [`DURATION_RESOLUTION`] (see the module
/// documentation), judged by [`feasible`] (the exact limits).
pub fn least_duration(scenario: &Scenario) -> Result<LeastDuration, EpisodeError> {
    let n = scenario.samples;
    let cap = (STRETCH_CAP * n).min(MAX_SAMPLES);
    let tries = std::iter::successors(Some((2 * n).min(cap)), move |&t| {
        (t < cap).then(|| (2 * t).min(cap))
    });
    let found = search(n, tries, resolution(scenario), |k| feasible(scenario, k))?;
    Ok(with_seconds(scenario, found))
}

/// The horizon a stretched run of `scenario` uses, given its `least` duration: the
/// shortest at or above it that is [`feasible_with_margin`], bracketed upward from
/// `least` by gaps of 2, 4, 8, … ms (up to [`STRETCH_CAP`]` · T`) and bisected to
/// [`DURATION_RESOLUTION`]. `least.infeasible` is infeasible for it too.
pub fn stretch_duration(
    scenario: &Scenario,
    least: &LeastDuration,
) -> Result<LeastDuration, EpisodeError> {
    let cap = (STRETCH_CAP * scenario.samples).min(MAX_SAMPLES);
    let step = resolution(scenario);
    let from = least.samples;
    let tries = std::iter::once(from).chain(
        std::iter::successors(Some(2 * step), |&gap| Some(2 * gap))
            .map(move |gap| (from + gap).min(cap))
            .take_while(move |&t| t < cap)
            .chain(std::iter::once(cap)),
    );
    let found = search(least.infeasible, tries, step, |k| {
        feasible_with_margin(scenario, k)
    })?;
    Ok(with_seconds(scenario, found))
}

/// [`prepare`] for a run of `scenario`, and the scenario the run uses: its own, or,
/// when it asks to `stretch` and its plan breaks a torque or speed limit
/// ([`Breach::Plan`]), the scenario scaled to its [`stretch_duration`], prepared again.
/// The least duration is searched when the run stretches or is blocked by such a breach
/// (reported with the block), never otherwise; the stretched horizon only when it
/// stretches.
pub fn prepare_stretched(
    scenario: &Scenario,
) -> Result<(Prepared, Option<Scenario>, StretchUse), EpisodeError> {
    let prepared = prepare(scenario)?;
    let plan_breach = matches!(breach(&prepared), Some(Breach::Plan { .. }));
    if !plan_breach || !(scenario.stretch || prepared.blocked.is_some()) {
        return Ok((prepared, None, StretchUse::default()));
    }
    let least = least_duration(scenario)?;
    let mut used = StretchUse {
        least_duration: least.seconds,
        stretched_to: None,
        plans: least.plans,
    };
    if !scenario.stretch || least.seconds.is_none() {
        return Ok((prepared, None, used));
    }
    let run = stretch_duration(scenario, &least)?;
    used.plans += run.plans;
    if run.seconds.is_none() {
        return Ok((prepared, None, used));
    }
    let s = scaled(scenario, run.samples);
    used.stretched_to = Some(s.duration);
    Ok((prepare(&s)?, Some(s), used))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scaled scenario keeps its via points on samples, at the scaled times, with
    /// the velocities slowed by the same ratio.
    #[test]
    fn scaling_scales_the_horizon_and_the_via_times() {
        let base = "duration_s = 0.6\n[start]\nq_rad = [0.7853981633974483, 1.5707963267948966]\n\
                    [target]\noffset_m = [0.25, 0.0]\n";
        let p = Scenario::from_toml("x.toml", base)
            .expect("valid")
            .start_position();
        let text = format!(
            "{base}[[via]]\ntime_s = 0.3\nposition_m = [{}, {}]\nvelocity_mps = [0.4, 0.0]\n",
            p.x + 0.1,
            p.y + 0.02
        );
        let s = Scenario::from_toml("x.toml", &text).expect("valid");
        let t = scaled(&s, 900);
        assert_eq!((t.samples, t.duration), (900, 0.9));
        assert!((t.vias[0].time - 0.45).abs() < 1e-12, "{}", t.vias[0].time);
        assert!((t.vias[0].velocity.x - 0.4 / 1.5).abs() < 1e-12);
        assert_eq!(t.vias[0].position, s.vias[0].position);
        assert_eq!(t.target, s.target);
    }
}
