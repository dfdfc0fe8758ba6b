//! The timing loops of `trajred bench`: each `measure_*` sets up one measurement
//! (outside the clock where a run sets it up once), times it and returns its
//! statistics; [`super::run`] calls them in turn.

use super::{
    planner_for, BenchError, BenchSettings, ConvergedPlan, EffortPlan, LoopResult, ReplanTiming,
    RouteTiming, SizeResult, Timing, EFFORT_RUNS, OBSTACLE_COUNTS, ROUTE_GRIDS, STALL_COST,
    STALL_UPDATE,
};
use crate::control::controller::{Controller, Online, REPLAN_ITERATIONS_PER_SAMPLE};
use crate::geometry::clearance::ArmClearance;
use crate::plan::planner::Planner;
use crate::plan::route::{RouteGrid, RouteSettings, Waypoint};
use crate::plan::DensePlanner;
use crate::report::stats::median;
use crate::run::{self as episode, EpisodeError};
use crate::scenario::presets::{
    built_in, clear_objective, fig1c, fig1c_with_obstacles, paper_schedule,
};
use crate::scenario::Scenario;
use std::time::Instant;

/// Times the route search from `fig1c`'s start to its target, `runs` times per grid of
/// [`ROUTE_GRIDS`].
pub(super) fn measure_route(runs: usize) -> Result<Vec<RouteTiming>, BenchError> {
    let s = built_in("fig1c")?;
    let clearance = ArmClearance::new(&s.robot, &s.obstacles)
        .map_err(|e| BenchError::Setting(e.to_string()))?;
    let target = Waypoint {
        sample: s.samples,
        position: s.target,
        velocity: nalgebra::Vector2::zeros(),
    };
    let mut out = Vec::new();
    for (cells_q1, cells_q2) in ROUTE_GRIDS {
        let settings = RouteSettings {
            cells_q1,
            cells_q2,
            ..RouteSettings::default()
        };
        let mut times = Vec::new();
        let mut last = None;
        for _ in 0..runs.max(3) {
            let t = Instant::now();
            let mut grid = RouteGrid::new(&clearance, s.margin, &s.start_q, &settings);
            let found = grid.search(&clearance, &s.start_q, &[target]).is_ok();
            times.push(t.elapsed().as_secs_f64());
            if !found {
                return Err(BenchError::Setting("no route on fig1c".into()));
            }
            last = Some(grid);
        }
        if let Some(grid) = last {
            out.push(RouteTiming {
                cells: grid.cells(),
                resolution: grid.resolution_m(),
                queries: grid.queries,
                median: median(&times),
                count: times.len(),
            });
        }
    }
    Ok(out)
}

/// `ν_N` before and after one structured iteration.
type Snapshot = (Vec<f64>, Vec<f64>);

/// Times every iteration of runs of the paper's schedule from `base` (N iterations from
/// the least-norm plan), repeated until `min_time` (s) has passed (at most 50 runs).
/// Returns the timings (s) and, from the first run, `ν_N` before and after each
/// iteration listed in `marks`.
fn structured_runs(base: &Planner, min_time: f64, marks: &[usize]) -> (Vec<f64>, Vec<Snapshot>) {
    let n = base.model().samples();
    let mut times = Vec::with_capacity(n);
    let mut snapshots = Vec::new();
    let started = Instant::now();
    let mut runs = 0;
    while runs == 0 || (started.elapsed().as_secs_f64() < min_time && runs < 50) {
        let mut p = base.clone();
        let mut next_mark = 0;
        for k in 0..n {
            let before = (runs == 0 && marks.get(next_mark) == Some(&k))
                .then(|| p.null_space_input().to_vec());
            let t = Instant::now();
            p.iterate();
            times.push(t.elapsed().as_secs_f64());
            if let Some(b) = before {
                snapshots.push((b, p.null_space_input().to_vec()));
                next_mark += 1;
            }
        }
        runs += 1;
    }
    (times, snapshots)
}

/// Structured passes over all sizes: each size gets `structured_time / ROUNDS` per
/// round, so that a burst of load on a shared machine spreads over every size instead of
/// biasing one.
const ROUNDS: usize = 3;

/// Times one learning iteration at every horizon of `settings`, structured and (within
/// the budget) dense, on the same states.
pub(super) fn measure_sizes(
    settings: &BenchSettings,
    progress: &mut dyn FnMut(&str),
) -> Result<Vec<SizeResult>, BenchError> {
    let mut bases = Vec::new();
    for &n in &settings.sizes {
        let scenario = clear_objective(&fig1c(n, settings.duration)?);
        let (base, task) = planner_for(&scenario)?;
        bases.push((scenario, base, task));
    }
    let mut times: Vec<Vec<f64>> = vec![Vec::new(); bases.len()];
    let mut out = Vec::new();
    for round in 0..ROUNDS {
        for (slot, (scenario, base, task)) in bases.iter().enumerate() {
            let n = scenario.samples;
            progress(&format!(
                "one learning iteration at N = {n} (round {} of {ROUNDS})",
                round + 1
            ));
            let dense_bytes = DensePlanner::bytes(base.model());
            let run_dense =
                round == 0 && dense_bytes <= settings.dense_budget && settings.dense_samples > 0;
            let marks: Vec<usize> = if run_dense {
                let k = settings.dense_samples.min(n);
                (0..k).map(|i| i * n / k).collect()
            } else {
                Vec::new()
            };
            let (t, snapshots) =
                structured_runs(base, settings.structured_time / ROUNDS as f64, &marks);
            times[slot].extend(t);
            if round > 0 {
                continue;
            }
            // Dense: one iteration from each snapshot, compared with the structured one.
            let mut dense_times = Vec::new();
            let mut agreement: Option<f64> = None;
            if run_dense {
                let mut d = DensePlanner::new(base, task);
                let worst = |a: &[f64], b: &[f64]| {
                    let scale = b.iter().fold(0.0f64, |s, v| s.max(v.abs())).max(1e-300);
                    a.iter()
                        .zip(b)
                        .fold(0.0f64, |s, (x, y)| s.max((x - y).abs()))
                        / scale
                };
                let mut worst_seen = worst(d.tracking_input(), base.tracking_input());
                for (k, (before, after)) in snapshots.iter().enumerate() {
                    d.set_null_space_input(before);
                    let t = Instant::now();
                    d.iterate();
                    dense_times.push(t.elapsed().as_secs_f64());
                    if k > 0 {
                        worst_seen = worst_seen.max(worst(d.null_space_input(), after));
                    }
                }
                agreement = Some(worst_seen);
            }
            out.push(SizeResult {
                samples: n,
                sample_time: scenario.dt,
                structured: 0.0,
                structured_count: 0,
                dense: run_dense.then(|| median(&dense_times)),
                dense_count: dense_times.len(),
                dense_bytes,
                agreement,
            });
        }
    }
    for (r, t) in out.iter_mut().zip(&times) {
        r.structured = median(t);
        r.structured_count = t.len();
    }
    Ok(out)
}

/// Controller and engine steps of `runs` closed-loop runs of `scenario`: the
/// controller step, the engine step with the scenario's substeps, and a second engine
/// with one substep fed the same torques.
pub(super) fn measure_steps(
    scenario: &Scenario,
    runs: usize,
) -> Result<(Timing, Timing, Timing), BenchError> {
    let mut control = Vec::new();
    let mut physics = Vec::new();
    let mut plain = Vec::new();
    for _ in 0..runs {
        let (mut controller, _, _) = episode::build_controller(scenario)?;
        let mut engine = episode::engine_for(scenario)?;
        let mut one = episode::engine_for(scenario)?
            .with_substeps(1)
            .map_err(EpisodeError::Engine)?;
        controller.prepare();
        for j in 0..=scenario.samples {
            let (q, qd) = (engine.q(), engine.qd());
            let t = Instant::now();
            let cmd = controller.step(j, &q, &qd);
            control.push(t.elapsed().as_secs_f64());
            let t = Instant::now();
            engine.step(&cmd.torque);
            physics.push(t.elapsed().as_secs_f64());
            let t = Instant::now();
            one.step(&cmd.torque);
            plain.push(t.elapsed().as_secs_f64());
        }
    }
    Ok((
        Timing::of(&control),
        Timing::of(&physics),
        Timing::of(&plain),
    ))
}

/// Controller steps of a scenario with moving obstacles, each with the obstacles'
/// measurement ([`crate::control::controller::Controller::observe`]) as a run makes it,
/// `runs` times from a plan converged before motion.
pub(super) fn measure_moving_steps(scenario: &Scenario, runs: usize) -> Result<Timing, BenchError> {
    moving_steps(scenario, runs, |_, _| {})
}

/// [`measure_moving_steps`] with a converged re-plan every sample
/// ([`Online::Replan`]): the timing, and per motion sample the iterations run and
/// whether the re-plan converged.
pub(super) fn measure_replan_steps(
    scenario: &Scenario,
    runs: usize,
) -> Result<ReplanTiming, BenchError> {
    let mut s = scenario.clone();
    s.controller.online = Online::Replan;
    let (mut iterations, mut converged) = (Vec::new(), 0);
    let timing = moving_steps(&s, runs, |controller, ran| {
        iterations.push(ran);
        let planner = controller.planner();
        converged += usize::from(planner.is_converged(controller.settings().convergence));
    })?;
    let samples = iterations.len().max(1) as f64;
    Ok(ReplanTiming {
        timing,
        iterations_mean: iterations.iter().sum::<usize>() as f64 / samples,
        iterations_max: iterations.iter().copied().max().unwrap_or(0),
        converged_share: converged as f64 / samples,
    })
}

/// The loop of [`measure_moving_steps`]; `after` hears the controller and the learning
/// iterations of each motion sample's step (`j < N`).
fn moving_steps(
    scenario: &Scenario,
    runs: usize,
    mut after: impl FnMut(&Controller, usize),
) -> Result<Timing, BenchError> {
    let mut times = Vec::new();
    let scene = scenario.moving_scene();
    let mut states = scenario.obstacle_states(0.0);
    for _ in 0..runs {
        let prepared = episode::prepare(scenario)?;
        let mut controller = prepared.controller;
        let mut engine = episode::engine_for(scenario)?;
        for j in 0..=scenario.samples {
            let t_j = j as f64 * scenario.dt;
            if let Some(scene) = &scene {
                scene.truth(t_j, &mut states);
                let mut next = states.clone();
                scene.truth(t_j + scenario.dt, &mut next);
                for &k in scene.dynamic() {
                    engine.drive_obstacle(k, &next[k].center, states[k].present);
                }
            }
            let (q, qd) = (engine.q(), engine.qd());
            let before = controller.iterations();
            let t = Instant::now();
            controller.observe(t_j, 0.0, &states);
            let cmd = controller.step(j, &q, &qd);
            times.push(t.elapsed().as_secs_f64());
            if j < scenario.samples {
                after(&controller, controller.iterations() - before);
            }
            engine.step(&cmd.torque);
        }
    }
    Ok(Timing::of(&times))
}

/// Samples that hold the arm still while a new motion is planned (as a long hold does,
/// [`episode`]): `runs` times, the arm is driven half-way along `scenario`'s motion, and
/// then each of the next `N/2` samples moves the new plan's start to the measured state,
/// runs [`REPLAN_ITERATIONS_PER_SAMPLE`] iterations (all of them: no early stop) and
/// commands the hold.
pub(super) fn measure_hold(scenario: &Scenario, runs: usize) -> Result<Timing, BenchError> {
    let mut times = Vec::new();
    for _ in 0..runs {
        let (mut controller, _, goal) = episode::build_controller(scenario)?;
        let mut engine = episode::engine_for(scenario)?;
        controller.prepare();
        let half = scenario.samples / 2;
        for j in 0..half {
            let cmd = controller.step(j, &engine.q(), &engine.qd());
            engine.step(&cmd.torque);
        }
        let state = (engine.q(), engine.qd());
        let Some(mut planner) =
            episode::new_motion_planner(scenario, state, &goal, scenario.samples)?
        else {
            return Err(BenchError::Measurement(
                "no new motion from half-way along fig1c".into(),
            ));
        };
        let x_hold = controller.estimate().tip(&state.0);
        for _ in 0..half {
            let (q, qd) = (engine.q(), engine.qd());
            let t = Instant::now();
            let x = controller.estimate().tip(&q);
            let v = controller.estimate().jacobian(&q) * qd;
            planner.restart_from([x.x, x.y, v.x, v.y]);
            for _ in 0..REPLAN_ITERATIONS_PER_SAMPLE {
                planner.iterate();
            }
            let cmd = controller.hold(&x_hold, &q, &qd);
            times.push(t.elapsed().as_secs_f64());
            engine.step(&cmd.torque);
        }
    }
    Ok(Timing::of(&times))
}

/// Set-up plus iterations until the plan stalls, `runs` times.
pub(super) fn measure_converged(
    scenario: &Scenario,
    runs: usize,
) -> Result<ConvergedPlan, BenchError> {
    let mut walls = Vec::new();
    let mut set_ups = Vec::new();
    let mut iterations = 0;
    for _ in 0..runs.max(3) {
        let start = Instant::now();
        let (mut p, _) = planner_for(scenario)?;
        set_ups.push(start.elapsed().as_secs_f64());
        let mut previous = f64::INFINITY;
        let mut k = 0;
        while k < scenario.controller.pre_iterations_max.max(1) {
            p.iterate();
            k += 1;
            let drop = previous - p.cost_value();
            previous = p.cost_value();
            if p.cost_value() == 0.0 || (p.is_converged(STALL_UPDATE) && drop.abs() < STALL_COST) {
                break;
            }
        }
        walls.push(start.elapsed().as_secs_f64());
        iterations = k;
    }
    Ok(ConvergedPlan {
        wall: median(&walls),
        set_up: median(&set_ups),
        iterations,
    })
}

/// The planner's set-up ([`episode::planner_from`]: Gram matrix, `ν_R*`, step size,
/// the objective's working memory) plus its iterations until the KKT test passes (at
/// most `pre_iterations_max`), `runs` times (at least [`EFFORT_RUNS`]): the median wall
/// time, and the plan. The scene's geometry and the task are built before the clock
/// starts, as the controller builds them once per run.
pub(super) fn measure_effort(scenario: &Scenario, runs: usize) -> Result<EffortPlan, BenchError> {
    let mut s = scenario.clone();
    s.objective = crate::plan::cost::Objective::Effort;
    let (_, task) = planner_for(&s)?;
    let estimate = s.estimate();
    let clearance = s.clearance_at(&estimate, 0.0).map_err(EpisodeError::from)?;
    let mut walls = Vec::new();
    let mut last = None;
    for _ in 0..runs.max(EFFORT_RUNS) {
        let geometry = clearance.clone();
        let start = Instant::now();
        let mut p = episode::planner_from(
            &s,
            &estimate,
            geometry,
            (s.start_q, nalgebra::Vector2::zeros()),
            &task,
        )?;
        let k = p.converge(
            s.controller.pre_iterations_max.max(1),
            s.controller.convergence,
        );
        walls.push(start.elapsed().as_secs_f64());
        last = Some((p, k));
    }
    let Some((p, iterations)) = last else {
        return Err(BenchError::Setting("no effort run".into()));
    };
    let clearance = p.cost().clearance();
    let min_clearance = (0..=p.model().samples())
        .map(|j| clearance.min_distance(&p.cost().planned_q(j)))
        .fold(f64::INFINITY, f64::min);
    Ok(EffortPlan {
        scenario: s.name.clone(),
        wall: median(&walls),
        iterations,
        converged: p.is_converged(s.controller.convergence),
        effort: p.effort(),
        min_clearance,
    })
}

/// The median structured iteration at `N = 600` for every count of [`OBSTACLE_COUNTS`]
/// ([`fig1c_with_obstacles`], the paper's schedule), pooled over [`ROUNDS`] rounds:
/// `(count, s)`.
pub(super) fn measure_obstacles(settings: &BenchSettings) -> Result<Vec<(usize, f64)>, BenchError> {
    let mut bases = Vec::new();
    for &count in &OBSTACLE_COUNTS {
        bases.push(planner_for(&paper_schedule(&fig1c_with_obstacles(count)?))?.0);
    }
    let mut pooled: Vec<Vec<f64>> = vec![Vec::new(); bases.len()];
    for _ in 0..ROUNDS {
        for (base, t) in bases.iter().zip(&mut pooled) {
            t.extend(structured_runs(base, settings.structured_time / ROUNDS as f64, &[]).0);
        }
    }
    Ok(OBSTACLE_COUNTS
        .iter()
        .zip(&pooled)
        .map(|(&count, t)| (count, median(t)))
        .collect())
}

/// The closed loop of the built-in `name`, `runs` times with the paper's schedule and
/// with the default settings, set-up included: the median wall times.
pub(super) fn measure_loop(name: &str, runs: usize) -> Result<LoopResult, BenchError> {
    let default = built_in(name)?;
    let paper = paper_schedule(&default);
    let mut paper_walls = Vec::new();
    let mut default_walls = Vec::new();
    let mut pre = 0;
    for _ in 0..runs {
        let t = Instant::now();
        episode::run(&paper)?;
        paper_walls.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        let e = episode::run(&default)?;
        default_walls.push(t.elapsed().as_secs_f64());
        pre = e.pre_iterations;
    }
    Ok(LoopResult {
        scenario: name.to_string(),
        simulated: default.duration,
        paper_wall: median(&paper_walls),
        default_wall: median(&default_walls),
        default_pre_iterations: pre,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dense_iteration_equals_the_structured_one() {
        // The dense oracle and the structured planner take the same step from the same
        // state: reference values from the planner itself, at a small N.
        let s = clear_objective(&paper_schedule(&fig1c(60, 0.6).unwrap()));
        let (mut p, task) = planner_for(&s).unwrap();
        let mut d = DensePlanner::new(&p, &task);
        let scale = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let diff = |a: &[f64], b: &[f64]| {
            a.iter()
                .zip(b)
                .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
        };
        assert!(diff(d.tracking_input(), p.tracking_input()) <= 1e-9 * scale(p.tracking_input()));
        for _ in 0..5 {
            d.set_null_space_input(p.null_space_input());
            d.iterate();
            p.iterate();
            assert!(p.cost_value() > 0.0, "the least-norm plan crosses the ball");
            assert!((d.cost_value() - p.cost_value()).abs() <= 1e-9 * p.cost_value());
            let e = diff(d.null_space_input(), p.null_space_input());
            assert!(e <= 1e-9 * scale(p.null_space_input()), "{e}");
        }
    }

    #[test]
    fn extra_obstacles_stay_clear_of_the_arm() {
        // The obstacle-count benchmark must time the same plan with more culling only:
        // the extra balls never come within the margin, so the iterates are identical.
        let (mut one, _) = planner_for(&paper_schedule(&fig1c_with_obstacles(1).unwrap())).unwrap();
        let many = paper_schedule(&fig1c_with_obstacles(16).unwrap());
        assert_eq!(many.obstacles.len(), 16);
        let (mut p, _) = planner_for(&many).unwrap();
        for _ in 0..many.samples {
            one.iterate();
            p.iterate();
        }
        assert_eq!(one.plan(), p.plan());
        let clearance = p.cost().clearance();
        for j in 0..=many.samples {
            let q = p.cost().planned_q(j);
            for k in 1..16 {
                for i in 0..2 {
                    assert!(
                        clearance.pair(i, k, &q, 0.1).is_none(),
                        "sample {j} ball {k}"
                    );
                }
            }
        }
    }
}
