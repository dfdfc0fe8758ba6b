//! The console table and the JSON of `trajred bench` ([`crate::report::bench`]).
//!
//! The table: a header (settings, build, load), then one block per measurement (the
//! learning iteration by horizon and by obstacle count, the controller's, engine's and
//! holding steps, the converged plans, the closed loop, the route search), times in µs
//! or ms. The JSON holds the same numbers with SI units in every key's name (`_s`, `_m`,
//! `_bytes`).

use super::json::{extend, to_text};
use crate::control::controller::REPLAN_ITERATIONS_PER_SAMPLE;
use crate::report::bench::{
    reference_effort, Report, SizeResult, Timing, EFFORT_RUNS, STALL_COST, STALL_UPDATE,
};
use crate::report::stats::growth_exponent;
use serde_json::{json, Value};
use std::fmt::Write;

/// `bytes` in MiB (GiB from 1024 MiB on), for the table.
fn mib(bytes: usize) -> String {
    let m = bytes as f64 / (1u64 << 20) as f64;
    if m >= 1024.0 {
        format!("{:.1} GiB", m / 1024.0)
    } else {
        format!("{m:.0} MiB")
    }
}

/// `s` seconds in µs with one decimal.
fn us(s: f64) -> String {
    format!("{:.1}", s * 1e6)
}

/// A timing's median, 99th percentile and largest value, in µs.
fn spread(t: &Timing) -> String {
    format!(
        "median {} µs, p99 {} µs, max {} µs",
        us(t.median),
        us(t.p99),
        us(t.max)
    )
}

/// A load average's three numbers, or `unknown`.
fn load_text(l: &Option<[f64; 3]>) -> String {
    l.map_or("unknown".into(), |[a, b, c]| {
        format!("{a:.2} {b:.2} {c:.2}")
    })
}

/// The horizons a growth exponent was fitted over (the dense ones when `dense`).
fn range(sizes: &[SizeResult], dense: bool) -> String {
    let ns: Vec<usize> = sizes
        .iter()
        .filter(|s| !dense || s.dense.is_some())
        .map(|s| s.samples)
        .collect();
    match (ns.first(), ns.last()) {
        (Some(a), Some(b)) => format!("N = {a}…{b}"),
        _ => "no sizes".into(),
    }
}

/// The console table of a report: a header, then one block per measurement.
pub fn table(r: &Report) -> String {
    let mut out = String::new();
    render_header(&mut out, r);
    render_iterations(&mut out, r);
    render_steps(&mut out, r);
    render_chain_steps(&mut out, r);
    render_effort(&mut out, r);
    render_loops(&mut out, r);
    render_route(&mut out, r);
    out
}

/// The settings, the build and the machine's load.
fn render_header(out: &mut String, r: &Report) {
    let _ = writeln!(
        out,
        "trajred bench: fig1c geometry (one ball, whole-arm clearance), T = {} s, one thread",
        r.settings.duration
    );
    if !r.optimized {
        let _ = writeln!(
            out,
            "DEBUG BUILD: these numbers mean little; run `cargo run --release -- bench`"
        );
    }
    let _ = writeln!(
        out,
        "load average (1/5/15 min): {} at start, {} at end; {} logical processors",
        load_text(&r.load[0]),
        load_text(&r.load[1]),
        r.processors
    );
}

/// One learning iteration, structured against dense, by horizon and by obstacle count.
fn render_iterations(out: &mut String, r: &Report) {
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "one learning iteration, median (structured: every iteration of a run of N; dense: {} of its states)",
        r.settings.dense_samples
    );
    let _ = writeln!(
        out,
        "{:>6} {:>8} {:>15} {:>12} {:>8} {:>10}",
        "N", "h ms", "structured µs", "dense µs", "ratio", "agreement"
    );
    for s in &r.sizes {
        let head = format!(
            "{:>6} {:>8.4} {:>15}",
            s.samples,
            s.sample_time * 1e3,
            us(s.structured)
        );
        match (s.dense, s.agreement) {
            (Some(d), a) => {
                let _ = writeln!(
                    out,
                    "{head} {:>12} {:>7.0}× {:>10}",
                    us(d),
                    d / s.structured,
                    a.map_or("-".into(), |a| format!("{a:.0e}"))
                );
            }
            (None, _) => {
                let _ = writeln!(
                    out,
                    "{head}   dense skipped: G and Ξ would need {} (budget {})",
                    mib(s.dense_bytes),
                    mib(r.settings.dense_budget)
                );
            }
        }
    }
    let _ = writeln!(
        out,
        "agreement: largest |ν_N dense − ν_N structured| / max |ν_N| after the same iteration, at every timed\n  state but the least-norm plan (its tip crosses the ball's centre, where the normal is rounding's choice)"
    );
    let exp = |e: Option<f64>| e.map_or("-".into(), |e| format!("{e:.2}"));
    let _ = writeln!(
        out,
        "growth exponent k (time ∝ N^k): structured {} ({}), dense {} ({})",
        exp(r.structured_exponent),
        range(&r.sizes, false),
        exp(r.dense_exponent),
        range(&r.sizes, true)
    );
    let per: Vec<String> = r
        .obstacles
        .iter()
        .map(|(k, t)| format!("{k}: {} µs", us(*t)))
        .collect();
    let _ = writeln!(
        out,
        "obstacles (N = 600, fig1c plus 2 cm balls clear of the arm, clear objective), median iteration: {}",
        per.join(", ")
    );
    if let (Some(a), Some(b)) = (r.obstacles.first(), r.obstacles.last()) {
        if b.0 > a.0 {
            let _ = writeln!(
                out,
                "  {} µs per obstacle clear of the arm (growth exponent {})",
                us((b.1 - a.1) / (b.0 - a.0) as f64),
                exp(growth_exponent(
                    &r.obstacles
                        .iter()
                        .map(|(k, t)| (*k as f64, *t))
                        .collect::<Vec<_>>()
                ))
            );
        }
    }
}

/// The controller's, engine's and holding steps, and the converged plan.
fn render_steps(out: &mut String, r: &Report) {
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "controller step, N = {}, r = 1, no iterations before motion ({} steps): {}",
        r.step_samples,
        r.step.count,
        spread(&r.step)
    );
    let _ = writeln!(
        out,
        "controller step with one moving obstacle (cross, N = {}, r = 1, plan converged before motion, {} steps): {}",
        r.step_samples,
        r.moving_step.count,
        spread(&r.moving_step)
    );
    for (name, rp) in &r.replan_step {
        let _ = writeln!(
            out,
            "replan_step, {name}: a converged re-plan every sample (online = \"replan\", at most {} iterations a sample, {} steps): {}; {:.2} iterations a motion sample (at most {}), converged in {:.1} % of them",
            crate::control::controller::REPLAN_STEP_ITERATIONS_MAX,
            rp.timing.count,
            spread(&rp.timing),
            rp.iterations_mean,
            rp.iterations_max,
            100.0 * rp.converged_share
        );
    }
    let _ = writeln!(
        out,
        "engine step per control sample (Rapier, {} substeps), same runs: median {} µs, p99 {} µs; with 1 substep: median {} µs, p99 {} µs",
        r.engine_substeps,
        us(r.engine_step.median),
        us(r.engine_step.p99),
        us(r.engine_step_one_substep.median),
        us(r.engine_step_one_substep.p99)
    );
    let _ = writeln!(
        out,
        "holding still while a new motion is planned ({REPLAN_ITERATIONS_PER_SAMPLE} iterations per sample, {} samples): {}",
        r.hold_step.count,
        spread(&r.hold_step)
    );
    let _ = writeln!(
        out,
        "converged fig1c plan before motion: {:.2} ms (set-up {:.2} ms + {} iterations, until an iteration moves the plan < {:.1} µm and lowers J₂ < {:.0e} m²)",
        r.converged.wall * 1e3,
        r.converged.set_up * 1e3,
        r.converged.iterations,
        STALL_UPDATE * 1e6,
        STALL_COST
    );
}

/// The n-link controller and engine steps (issue 19).
fn render_chain_steps(out: &mut String, r: &Report) {
    for c in &r.chain_steps {
        let _ = writeln!(
            out,
            "n-link controller step, n = {} ({}, clearance joint task near a ball, N = {}, {} steps): {}; engine step: median {} µs, p99 {} µs",
            c.links,
            c.scenario,
            c.samples,
            c.step.count,
            spread(&c.step),
            us(c.engine_step.median),
            us(c.engine_step.p99)
        );
        let _ = writeln!(
            out,
            "n-link controller step + safety filter acting, n = {} ({} without its joint task, its ball on the straight path, {} steps): {}",
            c.links,
            c.scenario,
            c.filtered_step.count,
            spread(&c.filtered_step)
        );
    }
    let p = &r.chain_planner;
    let two_link = r.sizes.iter().find(|s| s.samples == p.samples);
    let _ = writeln!(
        out,
        "n-link planner, n = {} ({}, N = {}): {} evaluations, {} steps, {:.1} ms in all (median of {}), {} µs per evaluation{}",
        p.links,
        p.scenario,
        p.samples,
        p.evaluations,
        p.steps,
        p.total.median * 1e3,
        p.total.count,
        us(p.per_evaluation),
        two_link.map_or(String::new(), |s| format!(
            " = {:.0}× one two-link learning iteration at N = {}",
            p.per_evaluation / s.structured,
            s.samples
        ))
    );
}

/// The closed loop's real-time factors.
fn render_loops(out: &mut String, r: &Report) {
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "closed loop (engine + controller, set-up included): real-time factor = simulated / wall time, median of {} runs",
        r.settings.loop_runs
    );
    let _ = writeln!(
        out,
        "{:<10} {:>22} {:>24} {:>16}",
        "scenario", "r = 1, none before", "default settings", "before motion"
    );
    for l in &r.loops {
        let _ = writeln!(
            out,
            "{:<10} {:>12.1}× {:>6.1} ms {:>14.1}× {:>6.1} ms {:>16}",
            l.scenario,
            l.paper_factor(),
            l.paper_wall * 1e3,
            l.default_factor(),
            l.default_wall * 1e3,
            l.default_pre_iterations
        );
    }
}

/// The global route search.
fn render_route(out: &mut String, r: &Report) {
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "global route search (fig1c start to target, grid classified and searched), median of runs"
    );
    for g in &r.route {
        let _ = writeln!(
            out,
            "  {:>4} × {:<4} cells, bound {:>5.1} mm per half cell: {:>7.1} ms, {} clearance queries ({} runs)",
            g.cells.0,
            g.cells.1,
            g.resolution * 1e3,
            g.median * 1e3,
            g.queries,
            g.count
        );
    }
}

/// The converged least-effort plans against the reference least effort.
fn render_effort(out: &mut String, r: &Report) {
    let _ = writeln!(
        out,
        "converged least-effort plans (objective = \"effort\", set-up included, median of {} runs; KKT: violation ≤ {:.0e} m, stationarity ≤ {:.0e}, complementarity ≤ {:.0e})",
        r.settings.loop_runs.max(EFFORT_RUNS),
        crate::plan::planner::FEASIBILITY_TOLERANCE,
        crate::plan::planner::STATIONARITY_TOLERANCE,
        crate::plan::planner::COMPLEMENTARITY_TOLERANCE
    );
    let _ = writeln!(
        out,
        "{:<10} {:>9} {:>11} {:>14} {:>14} {:>8} {:>16}",
        "scenario", "wall ms", "iterations", "effort m²/s³", "IPOPT m²/s³", "diff", "clearance mm"
    );
    for e in &r.converged_plans {
        let reference = reference_effort(&e.scenario);
        let diff = reference.map_or("-".into(), |v| {
            format!("{:+.2} %", 100.0 * (e.effort - v) / v)
        });
        let _ = writeln!(
            out,
            "{:<10} {:>9.3} {:>11} {:>14.4} {:>14} {:>8} {:>16.4}",
            e.scenario,
            e.wall * 1e3,
            if e.converged {
                e.iterations.to_string()
            } else {
                format!("{}!", e.iterations)
            },
            e.effort,
            reference.map_or("-".into(), |v| format!("{v:.2}")),
            diff,
            e.min_clearance * 1e3
        );
    }
}

/// A timing's statistics, SI units in the keys' names.
fn timing_json(t: &Timing) -> Value {
    json!({
        "median_s": t.median,
        "p99_s": t.p99,
        "max_s": t.max,
        "count": t.count,
    })
}

/// `timing_json` of `t` with the keys of `more` after its own.
fn timing_with(t: &Timing, more: Value) -> Value {
    let mut out = timing_json(t);
    extend(&mut out, more);
    out
}

/// One learning iteration per horizon.
fn sizes_json(r: &Report) -> Vec<Value> {
    r.sizes
        .iter()
        .map(|s| {
            json!({
                "samples": s.samples,
                "sample_time_s": s.sample_time,
                "structured_median_s": s.structured,
                "structured_count": s.structured_count,
                "dense_median_s": s.dense,
                "dense_count": s.dense_count,
                "dense_bytes": s.dense_bytes,
                "dense_skipped": s.dense.is_none(),
                "ratio": s.dense.map(|d| d / s.structured),
                "agreement": s.agreement,
            })
        })
        .collect()
}

/// The closed loop of every built-in scenario.
fn loops_json(r: &Report) -> Vec<Value> {
    r.loops
        .iter()
        .map(|l| {
            json!({
                "scenario": l.scenario,
                "simulated_s": l.simulated,
                "paper_schedule_wall_s": l.paper_wall,
                "paper_schedule_real_time_factor": l.paper_factor(),
                "default_wall_s": l.default_wall,
                "default_real_time_factor": l.default_factor(),
                "default_pre_iterations": l.default_pre_iterations,
            })
        })
        .collect()
}

/// The converged least-effort plans.
fn effort_json(r: &Report) -> Vec<Value> {
    r.converged_plans
        .iter()
        .map(|e| {
            json!({
                "scenario": e.scenario,
                "wall_s": e.wall,
                "iterations": e.iterations,
                "converged": e.converged,
                "effort_m2ps3": e.effort,
                "min_clearance_m": e.min_clearance,
            })
        })
        .collect()
}

/// The route search per grid.
fn route_json(r: &Report) -> Vec<Value> {
    r.route
        .iter()
        .map(|g| {
            json!({
                "cells_q1": g.cells.0,
                "cells_q2": g.cells.1,
                "half_cell_bound_m": g.resolution,
                "queries": g.queries,
                "median_s": g.median,
                "count": g.count,
            })
        })
        .collect()
}

/// The n-link controller steps.
fn chain_steps_json(r: &Report) -> Vec<Value> {
    r.chain_steps
        .iter()
        .map(|c| {
            json!({
                "scenario": c.scenario,
                "links": c.links,
                "samples": c.samples,
                "controller_step": timing_json(&c.step),
                "engine_step": timing_json(&c.engine_step),
                "filtered_step": timing_json(&c.filtered_step),
            })
        })
        .collect()
}

/// The n-link planner row.
fn chain_planner_json(r: &Report) -> Value {
    let p = &r.chain_planner;
    json!({
        "scenario": p.scenario,
        "links": p.links,
        "samples": p.samples,
        "evaluations": p.evaluations,
        "steps": p.steps,
        "total": timing_json(&p.total),
        "per_evaluation_s": p.per_evaluation,
    })
}

/// The same numbers as [`table`], as JSON (SI units in every key's name).
pub fn json(r: &Report) -> String {
    let obstacles: Vec<Value> = r
        .obstacles
        .iter()
        .map(|(k, t)| json!({ "count": k, "iteration_median_s": t }))
        .collect();
    let step = timing_with(&r.step, json!({ "samples": r.step_samples }));
    let engine = timing_with(&r.engine_step, json!({ "substeps": r.engine_substeps }));
    let engine_one = timing_with(&r.engine_step_one_substep, json!({ "substeps": 1 }));
    let hold = json!({ "iterations": REPLAN_ITERATIONS_PER_SAMPLE });
    to_text(&json!({
        "geometry": "fig1c",
        "duration_s": r.settings.duration,
        "dense_budget_bytes": r.settings.dense_budget,
        "iteration": sizes_json(r),
        "structured_growth_exponent": r.structured_exponent,
        "dense_growth_exponent": r.dense_exponent,
        "obstacles": obstacles,
        "controller_step": step,
        "moving_controller_step": timing_json(&r.moving_step),
        "replan_step": r.replan_step.iter().map(|(name, rp)| timing_with(&rp.timing, json!({
            "scenario": name,
            "iterations_mean": rp.iterations_mean,
            "iterations_max": rp.iterations_max,
            "converged_share": rp.converged_share,
        }))).collect::<Vec<_>>(),
        "engine_step": engine,
        "engine_step_one_substep": engine_one,
        "hold_step": timing_with(&r.hold_step, hold),
        "converged_plan": {
            "wall_s": r.converged.wall,
            "set_up_s": r.converged.set_up,
            "iterations": r.converged.iterations,
            "stall_update_m": STALL_UPDATE,
            "stall_cost_m2": STALL_COST,
        },
        "converged_plans": effort_json(r),
        "closed_loop": loops_json(r),
        "route_search": route_json(r),
        "chain_controller_step": chain_steps_json(r),
        "chain_planner": chain_planner_json(r),
        "load_average_start": r.load[0],
        "load_average_end": r.load[1],
        "processors": r.processors,
        "optimized": r.optimized,
    }))
}
