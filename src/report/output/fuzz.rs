//! The fuzz's outputs: `fuzz.csv` (one row a scene, deterministic) and the console
//! table of outcomes.
//!
//! `fuzz.csv` columns: `index` (the scene's index `i`); `seed` (its own seed `s_i`;
//! `trajred fuzz --show i --seed S` prints its file); `outcome` (`reached`, `blocked`,
//! `stopped`, `missed`, `rejected`, `failed` or `panicked`); `duration_s` (`T`, s);
//! `distance_m` (start tip to target, m); `gravity_mps2` (m/s²); `via` (`yes` or `no`);
//! `obstacles` (count); `shapes` (their shapes in file order, joined by `+`);
//! `target_clearance_m`, `via_clearance_m` (the arm's clearance from every obstacle at
//! the target and at the via point, on the start's elbow branch, m; empty without a
//! via point);
//! `final_error_m` (m); `final_speed_mps` (m/s); `min_clearance_m` (smallest
//! arm–obstacle distance over the run, m); `plan_min_clearance_m` (of the last plan
//! followed, m); `contact_steps` (count); `filter_interventions` (samples where the
//! safety filter changed the command); `peak_torque_nm` (largest |torque| of either
//! joint, N·m); `peak_tracking_error_m` (largest plan-to-arm distance, m); `replans`
//! (new motions in the hold, count); `min_abs_sin_q2` (smallest `|sin q2|` over the
//! run; 0 is the elbow singularity); `reason` (quoted text: why it was blocked,
//! stopped or missed, the parser's error, or where a panic happened and what it said).
//! Numbers of a scene that was not run are empty.

use super::{csv_text, num};
use crate::report::fuzz::{counts, FuzzRun, FuzzSettings};
use crate::report::sweep::SweepOutcome;
use ::csv::{QuoteStyle, WriterBuilder};
use std::fmt::Write;

/// The header line of `fuzz.csv`.
pub const HEADER: &str = "index,seed,outcome,duration_s,distance_m,gravity_mps2,via,obstacles,shapes,target_clearance_m,via_clearance_m,final_error_m,final_speed_mps,min_clearance_m,plan_min_clearance_m,contact_steps,filter_interventions,peak_torque_nm,peak_tracking_error_m,replans,min_abs_sin_q2,reason";

pub(super) fn quoted(s: &str) -> String {
    format!("\"{}\"", s.replace('"', "\"\""))
}

pub(super) fn opt(x: f64) -> String {
    if x.is_nan() {
        String::new()
    } else {
        num(x)
    }
}

/// One row of `fuzz.csv`, in the order of [`HEADER`].
pub(super) fn row(r: &FuzzRun) -> [String; 22] {
    let s = &r.scene;
    let ran = r.started();
    let count = |n: usize| if ran { n.to_string() } else { String::new() };
    [
        s.index.to_string(),
        s.seed.to_string(),
        r.outcome.name().to_string(),
        opt(s.duration),
        opt(s.distance),
        opt(s.gravity),
        (if s.via { "yes" } else { "no" }).to_string(),
        s.shapes.len().to_string(),
        s.shapes.join("+"),
        opt(s.target_clearance),
        opt(s.via_clearance),
        opt(r.final_error),
        opt(r.final_speed),
        opt(r.min_clearance),
        opt(r.plan_min_clearance),
        count(r.contact_steps),
        count(r.filter_interventions),
        opt(r.peak_torque),
        opt(r.peak_tracking_error),
        count(r.replans),
        opt(r.min_abs_sin_q2),
        quoted(&r.reason),
    ]
}

/// The text of `fuzz.csv`. Only `reason` can need quotes, and it has them already, so
/// the writer adds none. With `--trials`, [`super::trials::TRIAL_COLUMNS`] follow.
pub fn csv(runs: &[FuzzRun]) -> String {
    let learned = runs.iter().any(|r| !r.trials.is_empty());
    csv_text(WriterBuilder::new().quote_style(QuoteStyle::Never), |w| {
        let mut header: Vec<&str> = HEADER.split(',').collect();
        if learned {
            header.extend(super::trials::TRIAL_COLUMNS);
        }
        w.write_record(header)?;
        for r in runs {
            let mut fields = row(r).to_vec();
            if learned {
                fields.extend(super::trials::trial_fields(&r.trials));
            }
            w.write_record(fields)?;
        }
        Ok(())
    })
}

/// The text of a fuzz variant's `fuzz.csv` (`--limits`, `--moving`): the static
/// columns ([`HEADER`]) and then `extra`'s (comma-separated), a row per run: the
/// static [`row`] of `run(r)` followed by `cells(r)`.
pub(super) fn csv_with<T>(
    runs: &[T],
    extra: &str,
    run: impl Fn(&T) -> &FuzzRun,
    cells: impl Fn(&T) -> Vec<String>,
) -> String {
    csv_text(WriterBuilder::new().quote_style(QuoteStyle::Never), |w| {
        let header = format!("{HEADER},{extra}");
        w.write_record(header.split(','))?;
        for r in runs {
            let mut fields = row(run(r)).to_vec();
            fields.extend(cells(r));
            w.write_record(fields)?;
        }
        Ok(())
    })
}

/// The kind of a reason: its words before the first `:`, without numbers
/// (`target blocked by obstacle 2: …` → `target blocked by obstacle`).
pub fn reason_kind(reason: &str) -> String {
    let head = reason.split(':').next().unwrap_or("");
    let words: Vec<&str> = head
        .split_whitespace()
        .filter(|w| !w.chars().all(|c| c.is_ascii_digit() || c == '.'))
        .collect();
    if words.is_empty() {
        "(no reason)".into()
    } else {
        words.join(" ")
    }
}

/// `(kind, count)` of the reasons of the runs that ended as `outcome`, most common
/// first (ties by name).
pub(super) fn kinds(runs: &[FuzzRun], outcome: SweepOutcome) -> Vec<(String, usize)> {
    let mut out: Vec<(String, usize)> = Vec::new();
    for r in runs.iter().filter(|r| r.outcome == outcome) {
        let k = reason_kind(&r.reason);
        match out.iter_mut().find(|(x, _)| *x == k) {
            Some((_, n)) => *n += 1,
            None => out.push((k, 1)),
        }
    }
    out.sort_by(|a, b| b.1.cmp(&a.1).then_with(|| a.0.cmp(&b.0)));
    out
}

/// A test that picks runs of one kind.
type Pick = dyn Fn(&FuzzRun) -> bool;

pub(super) fn pct(n: usize, of: usize) -> String {
    if of == 0 {
        "-".into()
    } else {
        format!("{:.1} %", 100.0 * n as f64 / of as f64)
    }
}

/// The smallest finite value of `f` over the runs, with its scene index.
fn least(runs: &[FuzzRun], f: impl Fn(&FuzzRun) -> f64) -> Option<(f64, usize)> {
    runs.iter()
        .map(|r| (f(r), r.scene.index))
        .filter(|(x, _)| x.is_finite())
        .min_by(|a, b| a.0.total_cmp(&b.0))
}

/// The likely causes of missed and stopped runs, each run counted under the first
/// that applies: its via point's arm pose lies within the margin of an obstacle (no
/// route can pass it); the last plan still crosses an obstacle (the learning stopped
/// in a local minimum); the plan clears every obstacle but the arm ended short (it
/// tracked the plan loosely and the filter held it); the rest.
fn causes(missed: &[&&FuzzRun]) -> [(&'static str, usize); 4] {
    let margin = crate::report::fuzz::MARGIN_M;
    let mut out = [
        ("via point's arm pose within the margin", 0),
        ("plan still crosses an obstacle", 0),
        ("plan clear, arm ended short of it", 0),
        ("other", 0),
    ];
    for r in missed {
        let k = if r.scene.via_clearance < margin {
            0
        } else if r.plan_min_clearance < 0.0 {
            1
        } else if r.plan_min_clearance >= 0.0 {
            2
        } else {
            3
        };
        out[k].1 += 1;
    }
    out
}

/// The console table of outcomes: counts and shares of every scene and of the started
/// ones, blocked and rejected scenes by reason, the misses with and without a via point
/// and gravity and by likely cause, the closest approach over all runs and the largest
/// torque.
pub fn table(settings: &FuzzSettings, runs: &[FuzzRun]) -> String {
    let started: Vec<&FuzzRun> = runs.iter().filter(|r| r.started()).collect();
    let mut out = String::new();
    let _ = writeln!(
        out,
        "trajred fuzz --seed {}{}: {} scenes, {} started (run in the engine)",
        settings.seed,
        if settings.filter { "" } else { " --no-filter" },
        runs.len(),
        started.len()
    );
    outcome_rows(&mut out, settings, runs, started.len());
    misses(&mut out, &started);
    extremes(&mut out, runs);
    out
}

/// The outcome rows of [`table`]: each outcome's count and its share of all scenes
/// and of the `n` started ones, blocked and rejected scenes by kind of reason, the
/// scenes that panicked (only when any did) one by one.
fn outcome_rows(out: &mut String, settings: &FuzzSettings, runs: &[FuzzRun], n: usize) {
    let c = counts(runs);
    let all = runs.len();
    let _ = writeln!(
        out,
        "{:<34} {:>7} {:>8} {:>11}",
        "outcome", "scenes", "of all", "of started"
    );
    let row = |out: &mut String, name: &str, k: usize, of_started: bool| {
        let s = if of_started { pct(k, n) } else { String::new() };
        let _ = writeln!(out, "{name:<34} {k:>7} {:>8} {s:>11}", pct(k, all));
    };
    row(out, "reached", c.reached, true);
    row(out, "blocked", c.blocked, true);
    for (kind, k) in kinds(runs, SweepOutcome::Run(crate::run::Outcome::Blocked)) {
        row(out, &format!("  {kind}"), k, true);
    }
    row(out, "stopped", c.stopped, true);
    row(out, "missed", c.missed, true);
    row(out, "rejected (the parser refused it)", c.rejected, false);
    for (kind, k) in kinds(runs, SweepOutcome::Rejected) {
        row(out, &format!("  {kind}"), k, false);
    }
    if c.failed > 0 {
        row(out, "failed (set-up error)", c.failed, false);
    }
    if c.panicked > 0 {
        row(out, "panicked (internal error)", c.panicked, false);
        panicked_scenes(out, settings, runs);
    }
    row(out, "touched (any contact)", c.touched, true);
    row(out, "safety filter acted", c.filtered, true);
    row(out, "missed or stopped", c.missed + c.stopped, true);
}

/// Most scenes that panicked listed in the table; the rest are in `fuzz.csv`.
const PANICS_LISTED: usize = 10;

/// A line per scene that panicked (the first [`PANICS_LISTED`]): its index, the
/// command that prints its file, and the panic.
fn panicked_scenes(out: &mut String, settings: &FuzzSettings, runs: &[FuzzRun]) {
    let all: Vec<&FuzzRun> = runs
        .iter()
        .filter(|r| r.outcome == SweepOutcome::Panicked)
        .collect();
    for r in all.iter().take(PANICS_LISTED) {
        let i = r.scene.index;
        let _ = writeln!(
            out,
            "  scene {i} (`trajred fuzz --show {i} --seed {}`): {}",
            settings.seed, r.reason
        );
    }
    if all.len() > PANICS_LISTED {
        let _ = writeln!(out, "  and {} more (fuzz.csv)", all.len() - PANICS_LISTED);
    }
}

/// The misses of [`table`]: missed or stopped runs among the `started` ones by kind of
/// scene, then by likely cause.
fn misses(out: &mut String, started: &[&FuzzRun]) {
    let n = started.len();
    let bad = |r: &&FuzzRun| {
        matches!(
            r.outcome,
            SweepOutcome::Run(crate::run::Outcome::Missed)
                | SweepOutcome::Run(crate::run::Outcome::Stopped)
        )
    };
    let _ = writeln!(out, "missed or stopped, by kind of started scene:");
    let margin = crate::report::fuzz::MARGIN_M;
    let groups: [(String, &Pick); 5] = [
        ("  with a via point".into(), &|r| r.scene.via),
        (
            format!(
                "    its arm pose within {:.0} mm of an obstacle",
                margin * 1e3
            ),
            &|r| r.scene.via_clearance < crate::report::fuzz::MARGIN_M,
        ),
        ("  without a via point".into(), &|r| !r.scene.via),
        ("  gravity on".into(), &|r| r.scene.gravity > 0.0),
        ("  gravity off".into(), &|r| r.scene.gravity == 0.0),
    ];
    for (name, pick) in groups {
        let group: Vec<&&FuzzRun> = started.iter().filter(|r| pick(r)).collect();
        let k = group.iter().filter(|r| bad(r)).count();
        let _ = writeln!(
            out,
            "{name:<48} {k:>5} of {:>5} {:>8}",
            group.len(),
            pct(k, group.len())
        );
    }
    let missed: Vec<&&FuzzRun> = started.iter().filter(|r| bad(r)).collect();
    let _ = writeln!(
        out,
        "missed or stopped, by likely cause (the first that applies):"
    );
    for (name, k) in causes(&missed) {
        let _ = writeln!(out, "  {name:<46} {k:>5} {:>8}", pct(k, n));
    }
}

/// The last lines of [`table`]: the closest approach over all runs and the largest
/// peak torque.
fn extremes(out: &mut String, runs: &[FuzzRun]) {
    match least(runs, |r| r.min_clearance) {
        Some((d, i)) => {
            let under = |x: f64| runs.iter().filter(|r| r.min_clearance < x).count();
            let _ = writeln!(
                out,
                "closest approach over all runs: {:.3} mm (scene {i}); runs closer than 1 mm: {}, than 2 mm: {}",
                d * 1e3,
                under(1e-3),
                under(2e-3)
            );
        }
        None => {
            let _ = writeln!(out, "closest approach over all runs: - (no run)");
        }
    }
    if let Some((t, i)) = least(runs, |r| -r.peak_torque) {
        let over = |x: f64| runs.iter().filter(|r| r.peak_torque > x).count();
        let near = runs.iter().filter(|r| r.min_abs_sin_q2 < 0.05).count();
        let _ = writeln!(
            out,
            "largest peak torque: {:.1} N·m (scene {i}); runs above 100 N·m: {}, above 1000 N·m: {}; \
             runs that came within |sin q2| < 0.05 of the elbow singularity: {near}",
            -t,
            over(100.0),
            over(1000.0)
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::fuzz::run_scene;

    #[test]
    fn a_scene_that_panicked_has_its_row_its_command_and_no_numbers() {
        let settings = FuzzSettings {
            count: 2,
            seed: 1,
            ..FuzzSettings::default()
        };
        let ran = run_scene(1, 0);
        // Scene 1 as run_scene records a panic in it.
        let broke = FuzzRun::not_run(
            run_scene(1, 1).scene,
            SweepOutcome::Panicked,
            "src/plan/route.rs:380:28: slice index starts at 1 but ends at 0".into(),
        );
        let table = table(&settings, &[ran.clone(), broke.clone()]);
        assert!(
            table.contains("\npanicked (internal error)                1   50.0 %"),
            "{table}"
        );
        assert!(
            table.contains(
                "\n  scene 1 (`trajred fuzz --show 1 --seed 1`): src/plan/route.rs:380:28: slice"
            ),
            "{table}"
        );
        // Without a panic, no such row.
        assert!(!super::table(&settings, std::slice::from_ref(&ran)).contains("panicked"));
        let csv = csv(&[ran, broke]);
        let row = csv.lines().nth(2).unwrap();
        assert!(row.starts_with(&format!(
            "1,{},panicked,",
            crate::report::fuzz::scene_seed(1, 1)
        )));
        assert!(
            row.ends_with(
                ",,,,,,,,,,,\"src/plan/route.rs:380:28: slice index starts at 1 but ends at 0\""
            ),
            "{row}"
        );
    }
}
