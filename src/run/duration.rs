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
//! The upper end doubles from `2T` until a horizon is feasible, up to [`STRETCH_CAP`]`
//! · T` (and [`MAX_SAMPLES`] samples); none feasible there gives no least duration.
//! Bisection over the whole samples between them then stops when the two ends are at
//! most 1 ms apart (or one sample, when `h` > 1 ms): the feasible end is the least
//! duration. Each bisected horizon is learned from the plan of the shortest feasible
//! horizon found so far, time-scaled to it with its multipliers
//! ([`crate::run::time_scaled_input`],
//! [`crate::plan::planner::Planner::seed_multipliers`]): from the least-norm plan at `λ
//! = 0` the augmented Lagrangian first trades the limits for effort and, near the least
//! duration, spends its budget before it finds them again (`fuzz --limits --seed 1`
//! scene 9 gave 1.220 s so, 1.217 s warm-started). While the least duration is searched
//! the plan aims [`SEARCH_MARGIN`] inside the torque and speed limits instead of
//! [`LIMIT_MARGIN`]: the question is whether a plan within the exact limits exists
//! (with an earlier 1 % margin, scene 8, whose holding torque is 99 % of its limit, had
//! none below 0.775 s; IPOPT has one at its own 0.705 s). Once a least duration is
//! found, `T` itself is judged again from its plan ([`prepare_stretched`]).
//! Deterministic: each [`prepare`] counts its budget in evaluations, not time. It
//! builds at most `log₂(STRETCH_CAP)` plans for the bracket and
//! `⌈log₂((STRETCH_CAP − 1) T / 1 ms)⌉` horizons for the bisection (18 for
//! `T` = 0.6 s), two plans for a horizon the warm start finds infeasible, counted in
//! [`LeastDuration::plans`] (and one more for `T` judged again). The stretched
//! horizon's search brackets from the least duration upward by gaps of 2, 4, 8, … ms
//! and bisects the same way.

use super::limits::plan_breach;
use super::outcome::{BlockReason, EpisodeError};
use super::prepare::{prepare, prepare_seeded, Prepared};
use crate::plan::regime::{JOINT_MARGIN, LIMIT_MARGIN, SEARCH_MARGIN};
use crate::scenario::{Scenario, MAX_SAMPLES};

/// The longest horizon the bisection tries, as a multiple of the scenario's `T`.
pub const STRETCH_CAP: usize = 16;

/// The resolution of the least duration, in s.
pub const DURATION_RESOLUTION: f64 = 1e-3;

/// The infeasible horizons in a row, one resolution apart, that end the least
/// duration's walk down from the bisection's result (count).
pub const DESCENT_MISSES: usize = 2;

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
    let mut out = scenario.clone();
    out.samples = samples;
    out.duration = scale_vias(&mut out.vias, scenario.dt, (scenario.samples, samples));
    out
}

/// Scales the via points `vias` of a task of `from` samples of `dt` (s) to one of `to`
/// samples ([`scaled`]: times by `to/from` to the nearest sample, velocities by
/// `from/to`); the new horizon `to · dt`, in s (to the ns).
pub(super) fn scale_vias(
    vias: &mut [crate::scenario::Via],
    dt: f64,
    (from, to): (usize, usize),
) -> f64 {
    let ratio = to as f64 / from as f64;
    // Times to the nearest ns, so that 344 samples of 1 ms read 0.344 s.
    let time = |k: f64| (k * dt * 1e9).round() / 1e9;
    for v in vias {
        v.time = time((v.time / dt * ratio).round());
        v.velocity /= ratio;
    }
    time(to as f64)
}

/// The limit that the prepared run `prepared` breaks, if any: read off the limit
/// block of [`prepare`] (which blocks every plan that breaks a limit).
pub fn breach(prepared: &Prepared) -> Option<Breach> {
    if let Some(b) = &prepared.blocked {
        return breach_of(&b.reason);
    }
    // Not blocked: `prepare` blocks every plan that breaks a limit
    // ([`crate::run::plan_breach`]), so this plan keeps them all.
    None
}

/// What a block `reason` says of the horizon: a torque or speed limit the plan broke
/// ([`Breach::Plan`]), a limit no horizon changes ([`Breach::Fixed`]), or none (not a
/// limit block).
pub fn breach_of(reason: &BlockReason) -> Option<Breach> {
    match *reason {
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
    }
}

/// True when the run of `scenario` over `samples` samples is feasible (see the module
/// documentation): [`prepare`] of the [`scaled`] scenario is not blocked by a limit,
/// its plan keeps every limit ([`breach`]), and it ends within half the scenario's
/// position and speed tolerances of its goal at rest (a plan that gives up the target
/// to keep a limit is no plan of the task; the other half is the tracking's).
pub fn feasible(scenario: &Scenario, samples: usize) -> Result<bool, EpisodeError> {
    Ok(judged(scenario, samples, false, None)?.is_some())
}

/// True when the run of `scenario` over `samples` samples is [`feasible`] and its plan
/// keeps half its margin inside every limit (`(1 − LIMIT_MARGIN/2)` of a torque or speed
/// limit, `JOINT_MARGIN/2` inside a joint's stops; [`half_margin`]).
pub fn feasible_with_margin(scenario: &Scenario, samples: usize) -> Result<bool, EpisodeError> {
    Ok(judged(scenario, samples, true, None)?.is_some())
}

/// [`feasible`] (with `margin`, [`feasible_with_margin`]) of the run of `scenario` over
/// `samples` samples, its learning started from the plan of `seed` time-scaled to it
/// ([`crate::run::time_scaled_input`], its multipliers too) when given, the plan aiming
/// [`SEARCH_MARGIN`] inside the limits (with `margin`, [`LIMIT_MARGIN`]): the prepared
/// run when feasible.
pub fn feasible_from(
    scenario: &Scenario,
    samples: usize,
    margin: bool,
    seed: Option<&Prepared>,
) -> Result<Option<Prepared>, EpisodeError> {
    judged(scenario, samples, margin, seed)
}

/// [`feasible_from`] of `scenario` [`scaled`] to `samples` samples.
fn judged(
    scenario: &Scenario,
    samples: usize,
    margin: bool,
    seed: Option<&Prepared>,
) -> Result<Option<Prepared>, EpisodeError> {
    judge_as_is(&scaled(scenario, samples), margin, seed)
}

/// [`feasible_from`] of `s` over its own horizon.
fn judge_as_is(
    s: &Scenario,
    margin: bool,
    seed: Option<&Prepared>,
) -> Result<Option<Prepared>, EpisodeError> {
    judge_at_margin(s, margin.then_some(LIMIT_MARGIN), seed)
}

/// [`judge_as_is`] with the plan aiming `margin` inside the torque and speed limits and
/// judged at half of it (`None`: [`SEARCH_MARGIN`], judged at the exact limits).
pub(super) fn judge_at_margin(
    s: &Scenario,
    margin: Option<f64>,
    seed: Option<&Prepared>,
) -> Result<Option<Prepared>, EpisodeError> {
    let seed = seed.map(|p| p.controller.planner());
    let prepared = match (seed, margin) {
        (None, Some(m)) if m == LIMIT_MARGIN => prepare(s)?,
        (seed, Some(m)) => prepare_seeded(s, seed, m)?,
        (seed, None) => prepare_seeded(s, seed, SEARCH_MARGIN)?,
    };
    let planner = prepared.controller.planner();
    let (x, v) = planner.state(s.samples);
    let at_rest = (x - prepared.goal).norm() <= 0.5 * s.position_tolerance
        && v.norm() <= 0.5 * s.speed_tolerance;
    let kept = breach(&prepared).is_none();
    let halved = margin.is_some_and(|m| plan_breach(planner, &half_of(s, m)).is_some());
    Ok((at_rest && kept && !halved).then_some(prepared))
}

/// `scenario` with its limits drawn in by half the plan's margin: torque and speed limits
/// times `1 − LIMIT_MARGIN/2`, joint stops `JOINT_MARGIN/2` inside.
pub fn half_margin(scenario: &Scenario) -> Scenario {
    half_of(scenario, LIMIT_MARGIN)
}

/// [`half_margin`] for a plan margin of `margin` (a fraction of each torque and speed
/// limit).
fn half_of(scenario: &Scenario, margin: f64) -> Scenario {
    let mut s = scenario.clone();
    let k = 1.0 - 0.5 * margin;
    for i in 0..2 {
        s.torque_limits[i] = s.torque_limits[i].map(|l| k * l);
        s.velocity_limits[i] = s.velocity_limits[i].map(|l| k * l);
        s.joint_limits[i] =
            s.joint_limits[i].map(|[lo, hi]| [lo + 0.5 * JOINT_MARGIN, hi - 0.5 * JOINT_MARGIN]);
    }
    s
}

/// The first horizon of `tries` (increasing, in samples) above `lo` (infeasible) that
/// `test` finds feasible, none above `cap`, each try learned from `seed` (when given),
/// then bisected down to `step` samples, each horizon learned from the plan of the
/// shortest feasible horizon found so far (a warm start, [`feasible_from`]), and from
/// the least-norm plan when that finds none and `cold` ([`warm_or_cold`]):
/// `(least, infeasible end, plans)` and the least's prepared run, `least` `None` when no
/// try is feasible. Generic in the prepared run `P` (two links or n).
pub(super) fn search<P>(
    mut lo: usize,
    tries: impl Iterator<Item = usize>,
    (step, cold): (usize, bool),
    seed: Option<&P>,
    mut test: impl FnMut(usize, Option<&P>) -> Result<Option<P>, EpisodeError>,
) -> Result<(LeastDuration, Option<P>), EpisodeError> {
    let mut plans = 0;
    let mut hi = None;
    for try_n in tries {
        if try_n <= lo {
            continue;
        }
        if let Some(p) = warm_or_cold(&mut test, try_n, seed, (cold, &mut plans))? {
            hi = Some((try_n, p));
            break;
        }
        lo = try_n;
    }
    let Some((mut hi, mut plan)) = hi else {
        let none = LeastDuration {
            seconds: None,
            samples: 0,
            plans,
            infeasible: lo,
        };
        return Ok((none, None));
    };
    while hi - lo > step {
        let mid = lo + (hi - lo) / 2;
        if let Some(p) = warm_or_cold(&mut test, mid, Some(&plan), (cold, &mut plans))? {
            (hi, plan) = (mid, p);
        } else {
            lo = mid;
        }
    }
    let found = LeastDuration {
        seconds: None,
        samples: hi,
        plans,
        infeasible: lo,
    };
    Ok((found, Some(plan)))
}

/// `test` of horizon `n` warm-started from `seed`, and when that is infeasible from the
/// least-norm plan (`seed` `None`): a warm start continues the shape of a longer
/// horizon's plan, which near the least duration is not always the better start
/// (`fuzz --limits --seed 1` scene 4: 0.567 s warm only, against IPOPT's 0.564 s).
/// Without `cold` (a `test` that ignores its seed) only the one try. Counts the plans
/// built into `plans`.
fn warm_or_cold<P>(
    test: &mut impl FnMut(usize, Option<&P>) -> Result<Option<P>, EpisodeError>,
    n: usize,
    seed: Option<&P>,
    (cold, plans): (bool, &mut usize),
) -> Result<Option<P>, EpisodeError> {
    *plans += 1;
    if let Some(p) = test(n, seed)? {
        return Ok(Some(p));
    }
    if seed.is_none() || !cold {
        return Ok(None);
    }
    *plans += 1;
    test(n, None)
}

/// The bisection's resolution for `scenario`, in samples: 1 ms, at least one sample.
fn resolution(scenario: &Scenario) -> usize {
    resolution_samples(scenario.dt)
}

/// [`DURATION_RESOLUTION`] in samples of `dt` (s), at least one.
pub(super) fn resolution_samples(dt: f64) -> usize {
    ((DURATION_RESOLUTION / dt).round() as usize).max(1)
}

/// The bracket's tries from a horizon of `n` samples: `2n, 4n, …` up to `cap`
/// (included).
pub(super) fn doubling_tries(n: usize, cap: usize) -> impl Iterator<Item = usize> {
    std::iter::successors(Some((2 * n).min(cap)), move |&t| {
        (t < cap).then(|| (2 * t).min(cap))
    })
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
/// documentation), judged by [`feasible`] (the exact limits), each bisected horizon
/// warm-started from the plan of the shortest feasible one found so far.
pub fn least_duration(scenario: &Scenario) -> Result<LeastDuration, EpisodeError> {
    Ok(least_duration_planned(scenario)?.0)
}

/// [`least_duration`] and the prepared run over it (`None` when none was found).
pub fn least_duration_planned(
    scenario: &Scenario,
) -> Result<(LeastDuration, Option<Prepared>), EpisodeError> {
    let n = scenario.samples;
    let cap = (STRETCH_CAP * n).min(MAX_SAMPLES);
    let tries = doubling_tries(n, cap);
    let step = resolution(scenario);
    let (found, plan) = search(n, tries, (step, true), None, |k, seed| {
        judged(scenario, k, false, seed)
    })?;
    let (found, plan) = descend(scenario, found, plan, step)?;
    Ok((with_seconds(scenario, found), plan))
}

/// After the bisection: the least duration `found` walked down by `step` samples at a
/// time, each horizon warm-started from the plan of the shortest feasible one
/// (`plan`), and from the least-norm plan when that finds none ([`warm_or_cold`]),
/// until [`DESCENT_MISSES`] horizons in a row are infeasible (or the next is `T`,
/// infeasible). The bisection's horizons are warm-started from plans up to half
/// the bracket away, and its feasible end depends on them (`fuzz --limits --seed 2`
/// scene 2: 1.233 s from `T` = 0.999 s, 1.230 s from 1.225 s); a plan 1 ms longer is
/// the closest start there is. The longest infeasible horizon becomes the one just
/// below the result.
fn descend(
    scenario: &Scenario,
    mut found: LeastDuration,
    plan: Option<Prepared>,
    step: usize,
) -> Result<(LeastDuration, Option<Prepared>), EpisodeError> {
    let Some(mut best) = plan else {
        return Ok((found, None));
    };
    let mut misses = 0;
    while misses < DESCENT_MISSES {
        let k = found.samples.saturating_sub(step * (misses + 1));
        if k <= scenario.samples {
            break;
        }
        let mut test = |k, seed: Option<&Prepared>| judged(scenario, k, false, seed);
        match warm_or_cold(&mut test, k, Some(&best), (true, &mut found.plans))? {
            Some(p) => (found.samples, best, misses) = (k, p, 0),
            None => misses += 1,
        }
    }
    found.infeasible = found.samples.saturating_sub(step).max(scenario.samples);
    Ok((found, Some(best)))
}

/// The horizon a stretched run of `scenario` uses, given its `least` duration and the
/// prepared run over it (`least_plan`, [`least_duration_planned`]): the shortest at or
/// above it that is [`feasible_with_margin`], bracketed upward from `least` by gaps of
/// 2, 4, 8, … ms (up to [`STRETCH_CAP`]` · T`), each try warm-started from `least_plan`,
/// and bisected to [`DURATION_RESOLUTION`] as [`least_duration`] is.
/// `least.infeasible` is infeasible for it too. Returns the prepared run over it too.
pub fn stretch_duration(
    scenario: &Scenario,
    least: &LeastDuration,
    least_plan: Option<&Prepared>,
) -> Result<(LeastDuration, Option<Prepared>), EpisodeError> {
    stretch_duration_at(scenario, least, least_plan, LIMIT_MARGIN)
}

/// [`stretch_duration`] with the plans aiming `margin` inside the torque and speed
/// limits (a fraction of each), judged at half of it.
pub(super) fn stretch_duration_at(
    scenario: &Scenario,
    least: &LeastDuration,
    least_plan: Option<&Prepared>,
    margin: f64,
) -> Result<(LeastDuration, Option<Prepared>), EpisodeError> {
    let cap = (STRETCH_CAP * scenario.samples).min(MAX_SAMPLES);
    let step = resolution(scenario);
    let from = least.samples;
    let tries = std::iter::once(from).chain(
        std::iter::successors(Some(2 * step), |&gap| Some(2 * gap))
            .map(move |gap| (from + gap).min(cap))
            .take_while(move |&t| t < cap)
            .chain(std::iter::once(cap)),
    );
    let (found, plan) = search(
        least.infeasible,
        tries,
        (step, true),
        least_plan,
        |k, seed| judge_at_margin(&scaled(scenario, k), Some(margin), seed),
    )?;
    Ok((with_seconds(scenario, found), plan))
}

/// [`prepare`] for a run of `scenario`, and the scenario the run uses: its own, or,
/// when it asks to `stretch` and its plan breaks a torque or speed limit
/// ([`Breach::Plan`]), the scenario scaled to its [`stretch_duration`] with that
/// search's plan. The least duration is searched when the run stretches or is blocked
/// by such a breach (reported with the block), never otherwise; the stretched horizon
/// only when it stretches. When a least duration is found, `T` itself is judged once
/// more, warm-started from the least duration's plan: a plan within the limits found
/// so runs over `T` (no block, nothing stretched).
///
/// A plan with torque limits is then checked in a rollout of the closed loop on the
/// controller's own model, and planned again with a wider margin when the motor would
/// saturate in it ([`crate::run::saturates`]).
pub fn prepare_stretched(
    scenario: &Scenario,
) -> Result<(Prepared, Option<Scenario>, StretchUse), EpisodeError> {
    let planned = plan_stretched(scenario)?;
    super::tracked::within_limits(scenario, planned)
}

/// [`prepare_stretched`] before the rollout's check.
fn plan_stretched(
    scenario: &Scenario,
) -> Result<(Prepared, Option<Scenario>, StretchUse), EpisodeError> {
    let prepared = prepare(scenario)?;
    let plan_breach = matches!(breach(&prepared), Some(Breach::Plan { .. }));
    if !plan_breach || !(scenario.stretch || prepared.blocked.is_some()) {
        return Ok((prepared, None, StretchUse::default()));
    }
    let (least, least_plan) = least_duration_planned(scenario)?;
    let mut used = StretchUse {
        least_duration: least.seconds,
        stretched_to: None,
        plans: least.plans,
    };
    let Some(least_plan) = least_plan else {
        return Ok((prepared, None, used));
    };
    used.plans += 1;
    if let Some(p) = judge_as_is(scenario, false, Some(&least_plan))? {
        let used = StretchUse {
            plans: used.plans,
            ..StretchUse::default()
        };
        return Ok((p, None, used));
    }
    if !scenario.stretch {
        return Ok((prepared, None, used));
    }
    let (run, plan) = stretch_duration(scenario, &least, Some(&least_plan))?;
    used.plans += run.plans;
    let Some(plan) = plan else {
        return Ok((prepared, None, used));
    };
    let s = scaled(scenario, run.samples);
    used.stretched_to = Some(s.duration);
    Ok((plan, Some(s), used))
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
