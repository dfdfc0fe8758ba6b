//! Scenarios made from the built-ins for measurements: the benchmark, the tests and the
//! benches start from these, so that each states its conditions by name (`fig1c` at
//! another horizon, the paper's schedule, the clear objective, extra obstacles).
//!
//! They only change a parsed [`Scenario`]'s fields; the planner and controller a run
//! builds from them are the run's business.

use super::{Scenario, ScenarioError};
use crate::control::controller::ControllerSettings;
use crate::geometry::obstacle::Obstacle;
use crate::plan::cost::Objective;
use nalgebra::Point2;

/// The built-in scenario `name` ([`super::BUILT_IN`]), parsed; an error names it when
/// there is none of that name.
pub fn built_in(name: &str) -> Result<Scenario, ScenarioError> {
    Scenario::built_in(name).unwrap_or_else(|| {
        Err(ScenarioError {
            file: name.to_string(),
            key: String::new(),
            message: "is not a built-in scenario".into(),
        })
    })
}

/// `fig1c` with `samples` = N samples over `duration` seconds (`h = duration/N`).
pub fn fig1c(samples: usize, duration: f64) -> Result<Scenario, ScenarioError> {
    let mut s = built_in("fig1c")?;
    s.duration = duration;
    s.samples = samples;
    s.dt = duration / samples as f64;
    Ok(s)
}

/// `fig1c` over 0.7 s (N = 700) with each joint's torque limited to half of the
/// unlimited 0.6 s plan's peak (4.3060 and 0.12763 N·m, so 2.1530 and 0.063817 N·m):
/// the limited plan that issue 17 compares with IPOPT (its optimum 5.5918 m²/s³,
/// `python/oracles/least_effort.py solve fig1c --warm-run --torque-fraction 0.5
/// --duration 0.7`; the limits are those of `python/oracles/limited_reference.json`).
/// Named `fig1c-50%`.
pub fn fig1c_limited() -> Result<Scenario, ScenarioError> {
    let mut s = fig1c(700, 0.7)?;
    s.torque_limits = [Some(2.153019020813613), Some(0.06381691116517056)];
    s.name = "fig1c-50%".into();
    Ok(s)
}

/// The paper's schedule (eq. 31): one iteration per sample, none before motion; the
/// scenario's gains are kept.
pub fn paper_schedule(s: &Scenario) -> Scenario {
    let mut out = s.clone();
    out.controller = ControllerSettings {
        iterations_per_sample: 1,
        pre_iterations_max: 0,
        ..s.controller
    };
    out
}

/// The scenario with the clear objective (learn until clear, as before the effort
/// objective): the conditions of the iteration, step and first-clear-plan timings.
pub fn clear_objective(s: &Scenario) -> Scenario {
    let mut out = s.clone();
    out.objective = Objective::Clear;
    out
}

/// `fig1c` (clear objective) with `count − 1` more balls of 2 cm above the path, on a
/// grid of 6 cm pitch, 50 to a row, from 16 cm above the path up, 3 m wide: clear of the arm
/// throughout the motion, so the plan is `fig1c`'s and only the culling grows.
pub fn fig1c_with_obstacles(count: usize) -> Result<Scenario, ScenarioError> {
    let mut s = clear_objective(&built_in("fig1c")?);
    let Some(first) = s.obstacles.first().cloned() else {
        return Err(ScenarioError {
            file: s.name.clone(),
            key: "obstacles".into(),
            message: "has no obstacle to place the extra balls by".into(),
        });
    };
    let c = first.center();
    for k in 0..count.saturating_sub(1) {
        let (column, row) = ((k % 50) as f64, (k / 50) as f64);
        s.obstacles.push(Obstacle::Ball {
            center: Point2::new(c.x - 1.5 + 0.06 * column, c.y + 0.16 + 0.06 * row),
            radius: 0.02,
        });
    }
    Ok(s)
}
