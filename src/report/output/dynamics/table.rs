//! The console text of the dynamics report and of a single state.

use crate::report::dynamics::{ChainState, Report, SingleState, State, TermError};
use nalgebra::{Matrix2, Vector2};
use std::fmt::Write;

fn pair(v: &Vector2<f64>) -> String {
    format!("({:.4}, {:.4})", v[0], v[1])
}

fn at(s: &State) -> String {
    format!("q = {} rad, q̇ = {} rad/s", pair(&s.q), pair(&s.qd))
}

/// `text` padded with spaces to `width` columns on a terminal (combining marks, as in
/// `q̇`, take no column).
fn pad(text: &str, width: usize) -> String {
    let columns = text
        .chars()
        .filter(|c| !('\u{0300}'..='\u{036f}').contains(c))
        .count();
    format!("{text}{}", " ".repeat(width.saturating_sub(columns)))
}

fn term_line(out: &mut String, name: &str, t: &TermError, note: &str) {
    let _ = writeln!(
        out,
        "  {} {:>10.2e}   {note}",
        pad(name, 28),
        t.max_relative
    );
}

fn mm(x: f64) -> String {
    if x.is_finite() {
        format!("{:.3}", x * 1e3)
    } else {
        "-".into()
    }
}

/// The console text of the whole report: a header, then one section per part of
/// the report.
pub fn report(r: &Report) -> String {
    let mut out = String::new();
    header(&mut out, r);
    model_terms(&mut out, r);
    accelerations(&mut out, r);
    convergence(&mut out, r);
    energy(&mut out, r);
    mismatch(&mut out, r);
    out
}

/// The settings and the arm.
fn header(out: &mut String, r: &Report) {
    let s = &r.settings;
    let [l1, l2] = r.robot.links;
    let _ = writeln!(
        out,
        "Analytic model (eq. 1) against Rapier (f64, reduced coordinates); a control sample runs {} substeps",
        s.substeps
    );
    let _ = writeln!(
        out,
        "arm: lengths {} / {} m, masses {} / {} kg, inertias {} / {} kg·m², centres of mass {} / {} m",
        l1.length, l2.length, l1.mass, l2.mass, l1.inertia, l2.inertia, l1.com, l2.com
    );
}

/// Section 1: the model terms against the engine's step.
fn model_terms(out: &mut String, r: &Report) {
    let s = &r.settings;
    let m = &r.model_terms;
    let _ = writeln!(
        out,
        "\n1. Model terms at {} seeded states (seed {:#x}; angles over the whole circle, |q̇_j| ≤ {} rad/s)",
        m.states, s.seed, s.max_speed
    );
    let _ = writeln!(
        out,
        "   engine step identified from 4 probe steps of {} ms (torques 0, {k} e1, {k} e2, {k} (e1+e2) N·m)",
        m.dt * 1e3,
        k = s.probe_torque
    );
    let _ = writeln!(out, "  {:<28} {:>10}", "term", "max rel.");
    term_line(
        out,
        "M(q)",
        &m.mass_matrix,
        "Rapier's assembled mass matrix",
    );
    term_line(
        out,
        "b(q, q̇)",
        &m.bias,
        "torque-free force of the step, gravity off",
    );
    term_line(
        out,
        &format!("g(q), g = {} m/s²", m.gravity),
        &m.gravity_torque,
        "torque-free force of the step from rest",
    );
    term_line(
        out,
        "C_R(q, q̇), implicit term",
        &m.coriolis_matrix,
        "(N − M)/h against ∂b/∂q̇ + m2 c2 (l1 − c1) sin q2 q̇2 [[1,0],[1,0]]",
    );
    term_line(
        out,
        "b from one step, −M·q̈",
        &m.bias_single_step,
        &format!(
            "includes the scheme's h·C_R·q̈ term; at {}",
            at(&m.bias_single_step.worst)
        ),
    );
    let _ = writeln!(
        out,
        "  {:<28} {:>10.2e}   0 when the step is affine in the torque",
        "affinity residual", m.affinity_residual
    );
}

/// Section 2: accelerations after one step and over one control sample.
fn accelerations(out: &mut String, r: &Report) {
    let a = &r.accelerations;
    let _ = writeln!(
        out,
        "\n2. Accelerations after one engine step of {} ms (one substep) against M⁻¹(Γ − b − g), g = {} m/s², random Γ",
        a.dt * 1e3,
        a.gravity
    );
    term_line(
        out,
        "from rest",
        &a.from_rest,
        "expected: round-off (C_R = 0 at q̇ = 0)",
    );
    term_line(
        out,
        "in motion, vs textbook q̈",
        &a.in_motion,
        &format!(
            "expected {:.2e} from the scheme; ≤ {:.2}·h·max|q̇_j| (h·max|q̇_j| in rad)",
            a.in_motion_expected, a.per_step_turn
        ),
    );
    term_line(
        out,
        "in motion, vs the scheme",
        &a.in_motion_residual,
        "against (M + h·C_R)⁻¹(Γ − b − g): the engine step to round-off",
    );
    let _ = writeln!(
        out,
        "   One control sample of {} ms with {} substeps, mean (q̇⁺ − q̇)/h against the exact mean (RK4, torque held)",
        a.dt * 1e3,
        a.substeps
    );
    term_line(
        out,
        "sample vs the scheme",
        &a.sample_residual,
        &format!(
            "against {} scheme steps of h/{}: the engine sample to round-off",
            a.substeps, a.substeps
        ),
    );
    term_line(
        out,
        &format!("sample, {} substeps", a.substeps),
        &a.sample_error,
        "against the exact mean acceleration over the sample",
    );
    term_line(
        out,
        "sample, 1 substep",
        &a.sample_error_one_substep,
        "the same with Rapier's plain step at h",
    );
}

/// Section 3: trajectory errors over the dt ladder and their orders.
fn convergence(out: &mut String, r: &Report) {
    let s = &r.settings;
    let _ = writeln!(
        out,
        "\n3. Trajectories against RK4 of the analytic model ({} s from q = {} rad at rest, same zero-order-hold torques),\n   {} substeps per sample (1 substep beside)",
        s.horizon,
        pair(&s.start_q),
        s.substeps
    );
    let _ = write!(out, "  {:>8}", "dt ms");
    for c in &r.convergence {
        let _ = write!(
            out,
            "  {:>14} {:>7} {:>11}",
            format!("{} |Δq| rad", c.profile.name()),
            "order",
            "1 substep"
        );
    }
    out.push('\n');
    if let Some(first) = r.convergence.first() {
        for i in 0..first.dts.len() {
            let _ = write!(out, "  {:>8.3}", first.dts[i] * 1e3);
            for c in &r.convergence {
                let order = if i == 0 {
                    "-".to_string()
                } else {
                    format!("{:.3}", c.pairwise_orders[i - 1])
                };
                let _ = write!(
                    out,
                    "  {:>14.3e} {:>7} {:>11.3e}",
                    c.errors[i], order, c.errors_one_substep[i]
                );
            }
            out.push('\n');
        }
        let _ = write!(out, "  {:>8}", "fitted");
        for c in &r.convergence {
            let _ = write!(out, "  {:>14} {:>7.3} {:>11}", "", c.order, "");
        }
        out.push('\n');
    }
    for c in &r.convergence {
        let reference = c.reference_errors.iter().copied().fold(0.0, f64::max);
        let _ = writeln!(
            out,
            "  {}: {}; the arm moves {:.3} rad; RK4 reference error ≤ {:.1e} rad",
            c.profile.name(),
            c.profile.description(),
            c.moved,
            reference
        );
    }
}

/// Section 3, continued: energy in free motion.
fn energy(out: &mut String, r: &Report) {
    let e = &r.energy;
    let _ = writeln!(
        out,
        "\n   Energy in free motion (gravity off, no torque, q = {} rad, q̇ = {} rad/s, E0 = {:.6} J, {} s, {} substeps)",
        pair(&e.q0),
        pair(&e.qd0),
        e.e0,
        e.duration,
        e.substeps
    );
    let _ = writeln!(
        out,
        "  {:>8} {:>12} {:>8} {:>14} {:>12} {:>12}",
        "dt ms", "peak gain", "at s", "midpoint gain", "after 1 s", "at end"
    );
    for row in &e.rows {
        let _ = writeln!(
            out,
            "  {:>8.3} {:>+12.3e} {:>8.3} {:>+14.3e} {:>+12.3e} {:>+12.3e}",
            row.dt * 1e3,
            row.peak_gain,
            row.peak_time,
            row.peak_gain_midpoint,
            row.peak_gain_after_1s,
            row.final_change
        );
    }
    let _ = writeln!(
        out,
        "  (relative to E0; \"midpoint\" evaluates E at q_n − δ/2·q̇_n, δ = dt/substeps, with the last substep's velocity.\n   \
         The early gain is the O(δ) energy error of semi-implicit Euler with a q-dependent M;\n   \
         the implicit Coriolis term then dissipates, O(δ) per second.)"
    );
}

/// Section 4: the built-in scenarios under model mismatch.
fn mismatch(out: &mut String, r: &Report) {
    let _ = writeln!(
        out,
        "\n4. Model mismatch: the controller's estimated masses and inertias × scale (engine unchanged)"
    );
    let _ = writeln!(
        out,
        "  {:<10} {:>6} {:<8} {:>10} {:>9} {:>12} {:>14} {:>8}  missed by",
        "scenario",
        "scale",
        "outcome",
        "final mm",
        "goal mm",
        "peak track mm",
        "clearance mm",
        "contact"
    );
    for row in &r.mismatch {
        let _ = writeln!(
            out,
            "  {:<10} {:>6.2} {:<8} {:>10} {:>9} {:>12} {:>14} {:>8}  {}",
            row.scenario,
            row.scale,
            row.outcome.name(),
            mm(row.final_error),
            mm(row.goal_error),
            mm(row.peak_tracking_error),
            mm(row.min_clearance),
            row.contact_steps,
            row.missed_by
        );
    }
    let _ = writeln!(
        out,
        "  (final: distance to the target; goal: to the point the run aimed at, the stop point when blocked;\n   missed by: the quantities of a missed run outside their tolerance)"
    );
}

fn matrix(m: &Matrix2<f64>) -> String {
    format!(
        "[[{:.9e}, {:.9e}], [{:.9e}, {:.9e}]]",
        m[(0, 0)],
        m[(0, 1)],
        m[(1, 0)],
        m[(1, 1)]
    )
}

fn vector(v: &Vector2<f64>) -> String {
    format!("[{:.9e}, {:.9e}]", v[0], v[1])
}

/// The console text of a single state.
pub fn single_state(s: &SingleState) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "q = {:?} rad, q̇ = {:?} rad/s, Γ = {:?} N·m, g = {} m/s², dt = {} s (one substep)",
        [s.state.q[0], s.state.q[1]],
        [s.state.qd[0], s.state.qd[1]],
        [s.state.tau[0], s.state.tau[1]],
        s.gravity,
        s.dt
    );
    let _ = writeln!(out, "M(q)          {} kg·m²", matrix(&s.mass_matrix));
    let _ = writeln!(out, "b(q, q̇)       {} N·m", vector(&s.bias));
    let _ = writeln!(out, "g(q)          {} N·m", vector(&s.gravity_torque));
    let _ = writeln!(out, "q̈ analytic    {} rad/s²", vector(&s.qdd_analytic));
    let _ = writeln!(out, "q̈ engine      {} rad/s²", vector(&s.qdd_engine));
    let _ = writeln!(
        out,
        "q̈ scheme      {} rad/s²  ((M + dt·C_R)⁻¹(Γ − b − g), what one engine step computes)",
        vector(&s.qdd_scheme)
    );
    out
}

/// `[a, b, …]` of the first `n` entries, each as `{:.9e}`.
fn entries(v: &[f64], n: usize) -> String {
    let items: Vec<String> = v.iter().take(n).map(|x| format!("{x:.9e}")).collect();
    format!("[{}]", items.join(", "))
}

/// The console text of a single state of an n-link chain.
pub fn chain_state(s: &ChainState) -> String {
    let n = s.chain.n();
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{n} links: q = {:?} rad, q̇ = {:?} rad/s, Γ = {:?} N·m, g = {} m/s², dt = {} s (one substep)",
        &s.q.as_slice()[..n],
        &s.qd.as_slice()[..n],
        &s.tau.as_slice()[..n],
        s.gravity,
        s.dt
    );
    let rows: Vec<String> = (0..n)
        .map(|r| entries(s.mass_matrix.row(r).transpose().as_slice(), n))
        .collect();
    let _ = writeln!(out, "M(q)          [{}] kg·m²", rows.join(", "));
    let _ = writeln!(out, "b(q, q̇)       {} N·m", entries(s.bias.as_slice(), n));
    let _ = writeln!(
        out,
        "g(q)          {} N·m",
        entries(s.gravity_torque.as_slice(), n)
    );
    let _ = writeln!(
        out,
        "q̈ analytic    {} rad/s²",
        entries(s.qdd_analytic.as_slice(), n)
    );
    let _ = writeln!(
        out,
        "q̈ engine      {} rad/s²",
        entries(s.qdd_engine.as_slice(), n)
    );
    out
}
