//! `trajred compare`: what learning during the motion buys against a moving obstacle.
//!
//! A ball (radius [`CompareSettings::radius`]) crosses the straight path of the built-in
//! `free` scenario, perpendicular to it, from the left: at crossing time `t_c` it is at
//! the point the least-norm (straight-line) plan passes at `t_c`, moving at speed `v`.
//! It waits [`CompareSettings::lead`] from the path until `t_c − lead/v` (from `t = 0`
//! on, closer, when `v·t_c` is less than the lead) and then crosses at `v`, on through
//! the arm's side (waypoints motion). Every placement whose ball overlaps the start arm
//! is skipped (bad input, counted). Each placement runs in four modes:
//!
//! - (a) `plan`: the plan converged before motion against the ball where it is at
//!   `t = 0` (`frozen`), no learning during the motion (`iterations_per_sample = 0`),
//!   the safety filter only;
//! - (b) `frozen`, (c) `constant_velocity`, (d) `known`: learning during the motion
//!   (`r` iterations per sample, as the scenario's schedule), with that prediction;
//! - with `--replan`, (e) `replan`: a converged re-plan every sample
//!   ([`crate::control::controller::Online::Replan`]), `constant_velocity` prediction.
//!
//! The outcome is judged [`CompareSettings::hold`] after `T` (the arm holding its goal
//! by feedback, the filter on). The table and the CSV are written by
//! [`crate::report::output::compare`].
//!
//! `trajred compare --redundancy`, what each of the two redundancies buys on arms of
//! more than two links, is [`redundancy`].

use crate::geometry::motion::{Motion, ObstacleMotion, Prediction};
use crate::geometry::obstacle::Obstacle;
use crate::report::stats::quantile;
use crate::run::{self as episode, Episode, Outcome};
use crate::scenario::Scenario;
use nalgebra::{Point2, Vector2};

pub mod redundancy;

/// The comparison's grid and settings.
#[derive(Clone, Debug, PartialEq)]
pub struct CompareSettings {
    /// Crossing speeds `v`, in m/s.
    pub speeds: Vec<f64>,
    /// Crossing times `t_c`, in s.
    pub times: Vec<f64>,
    /// Ball radius, in m.
    pub radius: f64,
    /// Distance from the path at which the ball waits, in m.
    pub lead: f64,
    /// Time the outcome is judged after `T`, in s.
    pub hold: f64,
}

impl Default for CompareSettings {
    /// Speeds 0.05, 0.1, 0.2, 0.4, 0.7, 1 m/s; crossing times 0.15, 0.3, 0.45 s; a 3 cm
    /// ball waiting 12 cm from the path; judged 0.3 s after `T`.
    fn default() -> Self {
        Self {
            speeds: vec![0.05, 0.1, 0.2, 0.4, 0.7, 1.0],
            times: vec![0.15, 0.3, 0.45],
            radius: 0.03,
            lead: 0.12,
            hold: 0.3,
        }
    }
}

/// The four modes, in table order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// (a) The plan converged at `t = 0`, filter only.
    Plan,
    /// (b)–(d) Learning during the motion with this prediction.
    Online(Prediction),
    /// (e) A converged re-plan every sample, `constant_velocity` prediction.
    Replan,
}

impl Mode {
    /// Every mode, (a) to (d).
    pub const ALL: [Mode; 4] = [
        Mode::Plan,
        Mode::Online(Prediction::Frozen),
        Mode::Online(Prediction::ConstantVelocity),
        Mode::Online(Prediction::Known),
    ];

    /// Every mode and the re-plan, (a) to (e) (`trajred compare --replan`).
    pub const WITH_REPLAN: [Mode; 5] = [
        Mode::Plan,
        Mode::Online(Prediction::Frozen),
        Mode::Online(Prediction::ConstantVelocity),
        Mode::Online(Prediction::Known),
        Mode::Replan,
    ];

    /// The name in the table and CSV.
    pub fn name(&self) -> &'static str {
        match self {
            Mode::Plan => "(a) plan at t=0 + filter only",
            Mode::Online(Prediction::Frozen) => "(b) online frozen",
            Mode::Online(Prediction::ConstantVelocity) => "(c) online constant_velocity",
            Mode::Online(Prediction::Known) => "(d) online known",
            Mode::Replan => "(e) replan constant_velocity",
        }
    }

    /// `scenario` set up for this mode.
    pub fn apply(&self, scenario: &mut Scenario) {
        match self {
            Mode::Plan => {
                scenario.obstacle_prediction = Prediction::Frozen;
                scenario.controller.iterations_per_sample = 0;
            }
            Mode::Online(p) => scenario.obstacle_prediction = *p,
            Mode::Replan => {
                scenario.obstacle_prediction = Prediction::ConstantVelocity;
                scenario.controller.online = crate::control::controller::Online::Replan;
            }
        }
    }
}

/// One run of the comparison.
#[derive(Clone, Debug)]
pub struct CompareRun {
    /// Crossing speed, in m/s.
    pub speed: f64,
    /// Crossing time, in s.
    pub time: f64,
    /// The mode.
    pub mode: Mode,
    /// How it ended.
    pub outcome: Outcome,
    /// Rows with an engine contact.
    pub contact_steps: usize,
    /// Smallest clearance, in m.
    pub min_clearance: f64,
    /// Share of samples in which the filter changed the command.
    pub filter_share: f64,
    /// `∫|ν − ν_cmd|² dt`, in m²/s³.
    pub filter_energy: f64,
    /// Executed effort `∫|ν|² dt`, in m²/s³.
    pub effort: f64,
    /// Controller time per sample, in s.
    pub step_times: Vec<f64>,
}

/// The scenario of one placement: `base` with the crossing ball, `None` when the ball
/// would overlap the start arm (or the scenario is otherwise unusable).
pub fn scenario_for(
    base: &Scenario,
    plan: &[Point2<f64>],
    settings: &CompareSettings,
    speed: f64,
    time: f64,
) -> Option<Scenario> {
    let mut s = base.clone();
    s.name = format!("cross_v{:.0}_t{:.0}", speed * 1e3, time * 1e3);
    s.hold = settings.hold;
    s.hold_samples = (settings.hold / s.dt).round() as usize;
    let j = ((time / s.dt).round() as usize).min(plan.len() - 1);
    let crossing = plan[j];
    let chord = s.target - s.start_position();
    let left = Vector2::new(-chord.y, chord.x) / chord.norm();
    let end = s.duration + settings.hold;
    let start_distance = (speed * time).min(settings.lead);
    let start = crossing + left * start_distance;
    let go = time - start_distance / speed;
    let mut points = vec![(0.0, Vector2::zeros())];
    if go > 0.0 {
        points.push((go, Vector2::zeros()));
    }
    points.push((end, crossing - left * (speed * (end - time)) - start));
    s.obstacles.push(Obstacle::Ball {
        center: start,
        radius: settings.radius,
    });
    s.motions.push(ObstacleMotion {
        motion: Motion::Waypoints { points },
        ..ObstacleMotion::default()
    });
    s.check(&s.name.clone()).ok()?;
    Some(s)
}

/// The comparison's scenarios, each with its speed and time; the second value counts
/// the placements skipped because the ball overlaps the start arm.
pub fn scenarios(settings: &CompareSettings) -> (Vec<(f64, f64, Scenario)>, usize) {
    let Some(Ok(base)) = Scenario::built_in("free") else {
        return (Vec::new(), 0);
    };
    let plan = match episode::prepare(&base) {
        Ok(p) => (0..=base.samples)
            .map(|j| p.controller.planner().state(j).0)
            .collect::<Vec<_>>(),
        Err(_) => return (Vec::new(), 0),
    };
    let mut out = Vec::new();
    let mut skipped = 0;
    for &v in &settings.speeds {
        for &t in &settings.times {
            match scenario_for(&base, &plan, settings, v, t) {
                Some(s) => out.push((v, t, s)),
                None => skipped += 1,
            }
        }
    }
    (out, skipped)
}

/// Runs one placement in one mode.
pub fn run_one(speed: f64, time: f64, scenario: &Scenario, mode: Mode) -> Option<CompareRun> {
    let mut s = scenario.clone();
    mode.apply(&mut s);
    let mut times = Vec::with_capacity(s.samples + s.hold_samples + 1);
    let e: Episode = episode::run_timed(&s, Some(&mut times)).ok()?;
    let dt = s.dt;
    let n = e.rows.len() as f64;
    Some(CompareRun {
        speed,
        time,
        mode,
        outcome: e.outcome,
        contact_steps: e.contact_steps,
        min_clearance: e.min_clearance,
        filter_share: e.filter_interventions as f64 / n,
        filter_energy: e
            .rows
            .iter()
            .map(|r| r.filter_dnu * r.filter_dnu * dt)
            .sum(),
        effort: e.rows.iter().map(|r| r.a_cmd.norm_squared() * dt).sum(),
        step_times: times,
    })
}

/// Per mode, the totals of the table.
#[derive(Clone, Debug, PartialEq)]
pub struct ModeSummary {
    /// The mode.
    pub mode: Mode,
    /// Runs.
    pub runs: usize,
    /// Runs with any contact.
    pub contacts: usize,
    /// Reached, stopped, missed (blocked counts as missed: none is expected).
    pub reached: usize,
    /// See `reached`.
    pub stopped: usize,
    /// See `reached`.
    pub missed: usize,
    /// Smallest clearance of any run, in m.
    pub min_clearance: f64,
    /// Mean share of samples with the filter changing the command.
    pub filter_share: f64,
    /// Mean `∫|ν − ν_cmd|² dt`, in m²/s³.
    pub filter_energy: f64,
    /// Mean executed effort, in m²/s³.
    pub effort: f64,
    /// Median and 99th percentile of the controller time per sample, in s.
    pub step_median: f64,
    /// See `step_median`.
    pub step_p99: f64,
}

/// The summary of `runs` for `mode`.
pub fn summarise(runs: &[CompareRun], mode: Mode) -> ModeSummary {
    let of: Vec<&CompareRun> = runs.iter().filter(|r| r.mode == mode).collect();
    let count = |o: Outcome| of.iter().filter(|r| r.outcome == o).count();
    let mean =
        |f: fn(&CompareRun) -> f64| of.iter().map(|r| f(r)).sum::<f64>() / (of.len().max(1) as f64);
    let mut times: Vec<f64> = of
        .iter()
        .flat_map(|r| r.step_times.iter().copied())
        .collect();
    times.sort_by(f64::total_cmp);
    ModeSummary {
        mode,
        runs: of.len(),
        contacts: of.iter().filter(|r| r.contact_steps > 0).count(),
        reached: count(Outcome::Reached),
        stopped: count(Outcome::Stopped),
        missed: of.len() - count(Outcome::Reached) - count(Outcome::Stopped),
        min_clearance: of
            .iter()
            .map(|r| r.min_clearance)
            .fold(f64::INFINITY, f64::min),
        filter_share: mean(|r| r.filter_share),
        filter_energy: mean(|r| r.filter_energy),
        effort: mean(|r| r.effort),
        step_median: quantile(&times, 0.5).unwrap_or(f64::NAN),
        step_p99: quantile(&times, 0.99).unwrap_or(f64::NAN),
    }
}
