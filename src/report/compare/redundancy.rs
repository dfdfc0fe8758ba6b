//! `trajred compare --redundancy` (issue 19): what each of the paper's two redundancies
//! buys (Sec. II, eqs. 5–8 and 21–27) on arms of `N` links (3 to 6, default 3) whose
//! straight-line plan would carry an intermediate joint, not the end effector, through
//! a ball.
//!
//! # A scene
//!
//! Scene `i` of `compare --redundancy --links N --seed S` draws every number from
//! SplitMix64 seeded with `s_i ⊕ `[`REDUNDANCY_SALT`]` ⊕ N` (`s_i` the fuzz's scene seed,
//! [`crate::report::fuzz::scene_seed`]). With `U(a, b)` uniform, each draw redrawn until
//! it meets the conditions in brackets (at most [`MAX_DRAWS`] times):
//!
//! - the arm, its start, its absolute target, `T` and gravity as `trajred fuzz --links N`
//!   draws them, with the same ranges and conditions ([`crate::report::fuzz::chain`]:
//!   links 0.3–0.8 m, targets 10–40 cm away, `T` = 0.6–1.2 s, gravity on or off, no
//!   kinematic singularity near the start or the straight plan), the joint task not
//!   drawn (the file says `clearance`; each mode sets its own);
//! - 1 or 2 balls (equal odds), each across the path of an intermediate joint: the joint
//!   `k = U{1, …, N − 1}` at the end of link `k` (between links `k` and `k + 1`), at sample
//!   `j = round(f·N_s)`, `f = U(0.3, 0.7)`, of the straight (least-norm, eq. 21) plan's
//!   predicted internal motion without obstacles (the damping alone: the `none` task's
//!   motion); radius `r = U(0.02, 0.05)` m; centre at that joint's predicted position
//!   plus `U(−r/2, r/2)` across its direction of motion there, so the straight plan's
//!   arm runs through the ball [the arm clear of the ball by
//!   [`crate::report::fuzz::START_CLEARANCE_M`] at its start pose and at its target pose
//!   (the last pose of that motion), and the ball's surface at least
//!   [`TIP_PATH_CLEARANCE_M`] from the end effector's straight path: the ball is not on
//!   the tip's way]. When the first ball meets no draw the whole scene is drawn again; a
//!   second ball that meets none is left out.
//!
//! Positions and radii are written to 0.1 mm, as the fuzz writes them, and every check is
//! made on the scene as the reader reads it.
//!
//! # The modes
//!
//! Each scene runs three times ([`RedundancyMode`]):
//!
//! - (T) trajectory redundancy only: the n-link planner's plan (the straight plan when
//!   its predicted arm is clear, else the planner's, else `blocked`: "no route found
//!   within budget"), `joint_task = "none"` (damping only, the null space unused);
//! - (K) kinematic redundancy only: the straight plan (`ν = ν_R*`, eq. 21) whatever its
//!   predicted arm, the planner bypassed, `joint_task = "clearance"`;
//! - (B) both: the planner's plan with `joint_task = "clearance"` (where the clearance
//!   task alone already keeps the straight plan's predicted arm clear, that plan is
//!   kept and (B) runs as (K)).
//!
//! # What is measured
//!
//! Per mode: the outcomes, the runs with a contact, the least whole-arm clearance
//! recomputed from each run's CSV joint angles ([`crate::report::fuzz::chain::csv_clearance`]),
//! the median torque effort `Σ|Γ|²h` and task-space command `∫|ν|² dt` of the reached
//! runs ([`METRICS`]). The table and `compare.csv` are written by
//! [`crate::report::output::compare_redundancy`].

use crate::control::chain::JointTask;
use crate::geometry::chain::ChainClearance;
use crate::geometry::clearance::point_segment_distance;
use crate::geometry::obstacle::Obstacle;
use crate::model::chain::JointVector;
use crate::report::fuzz::chain::{csv_clearance, draw_arm, with_balls};
use crate::report::fuzz::{each, fixed, on_threads, point, scene_seed, Scene, SceneInfo};
use crate::report::fuzz::{MAX_DRAWS, START_CLEARANCE_M};
use crate::report::panics::catch;
use crate::report::stats::quantile;
use crate::report::sweep::SweepOutcome;
use crate::rng::SplitMix64;
use crate::run::{chain_controller, run_chain, run_chain_with, ChainEpisode, ChainPlanKind};
use crate::run::{EpisodeError, Outcome};
use crate::scenario::ChainRun;
use nalgebra::{Point2, Vector2};

/// XORed (with `N`) into a scene's seed to seed its draws ("redund" in ASCII).
pub const REDUNDANCY_SALT: u64 = 0x7265_6475_6e64;

/// The number of scenes unless `--count` says otherwise (about 20 s of wall time on
/// one thread at `N` = 3).
pub const DEFAULT_COUNT: usize = 12;

/// The least distance of a ball's surface from the end effector's straight path, in m.
pub const TIP_PATH_CLEARANCE_M: f64 = 0.02;

/// The three modes, in table order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RedundancyMode {
    /// (T) The planner's plan, `joint_task = "none"`.
    Trajectory,
    /// (K) The straight plan, planner bypassed, `joint_task = "clearance"`.
    Kinematic,
    /// (B) The planner's plan, `joint_task = "clearance"`.
    Both,
}

impl RedundancyMode {
    /// Every mode, in table order.
    pub const ALL: [RedundancyMode; 3] = [
        RedundancyMode::Trajectory,
        RedundancyMode::Kinematic,
        RedundancyMode::Both,
    ];

    /// The name in the table.
    pub fn name(&self) -> &'static str {
        match self {
            RedundancyMode::Trajectory => "(T) trajectory redundancy only",
            RedundancyMode::Kinematic => "(K) kinematic redundancy only",
            RedundancyMode::Both => "(B) both",
        }
    }

    /// The word in `compare.csv`.
    pub fn word(&self) -> &'static str {
        match self {
            RedundancyMode::Trajectory => "trajectory",
            RedundancyMode::Kinematic => "kinematic",
            RedundancyMode::Both => "both",
        }
    }

    /// The joint task of the null space in this mode.
    pub fn joint_task(&self) -> JointTask {
        match self {
            RedundancyMode::Trajectory => JointTask::None,
            RedundancyMode::Kinematic | RedundancyMode::Both => JointTask::Clearance,
        }
    }

    /// Whether a contact in this mode fails the comparison (exit status 1): in (T) and
    /// (B), which plan around the ball; (K)'s straight plan runs through it on purpose,
    /// so its contacts are what the comparison measures.
    pub fn contact_fails(&self) -> bool {
        *self != RedundancyMode::Kinematic
    }

    /// Runs `s` in this mode (module doc).
    pub fn run(&self, s: &ChainRun) -> Result<ChainEpisode, EpisodeError> {
        let mut s = s.clone();
        s.joint_task.task = self.joint_task();
        match self {
            RedundancyMode::Kinematic => run_chain_with(&s, chain_controller(&s)?),
            _ => run_chain(&s),
        }
    }
}

/// How a metric's per-run values add up to the table's cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Summary {
    /// The number of runs whose value is above zero.
    Runs,
    /// The sum over the runs.
    Total,
    /// The least value over the runs.
    Least,
    /// The median over the reached runs.
    MedianReached,
}

/// A measured quantity of a run: a `compare.csv` column and a table column.
#[derive(Clone, Copy, Debug)]
pub struct Metric {
    /// Its `compare.csv` header (SI units).
    pub column: &'static str,
    /// Its table header.
    pub header: &'static str,
    /// Its value for a run.
    pub of: fn(&ChainEpisode) -> f64,
    /// How the table sums it up.
    pub summary: Summary,
    /// The factor from the CSV's unit to the table's (1e3 for m to mm).
    pub scale: f64,
    /// Decimals in the table.
    pub decimals: usize,
}

impl Metric {
    /// A count of the runs with a value above zero.
    pub const fn runs(
        column: &'static str,
        header: &'static str,
        of: fn(&ChainEpisode) -> f64,
    ) -> Self {
        Self {
            column,
            header,
            of,
            summary: Summary::Runs,
            scale: 1.0,
            decimals: 0,
        }
    }

    /// A sum over the runs, written as a whole number.
    pub const fn total(
        column: &'static str,
        header: &'static str,
        of: fn(&ChainEpisode) -> f64,
    ) -> Self {
        Self {
            column,
            header,
            of,
            summary: Summary::Total,
            scale: 1.0,
            decimals: 0,
        }
    }
}

/// The measured quantities, in column order (of `compare.csv` and of the table), the
/// n-link safety filter's interventions last.
pub const METRICS: &[Metric] = &[
    Metric::runs("contact_steps", "contacts", |e| e.contact_steps as f64),
    Metric {
        column: "min_clearance_m",
        header: "least clearance mm",
        of: csv_clearance,
        summary: Summary::Least,
        scale: 1e3,
        decimals: 2,
    },
    Metric {
        column: "effort_nm2s",
        header: "median Σ\\|Γ\\|²h N²·m²·s (reached)",
        of: |e| e.effort,
        summary: Summary::MedianReached,
        scale: 1.0,
        decimals: 3,
    },
    Metric {
        column: "command_effort_m2ps3",
        header: "median ∫\\|ν\\|² dt m²/s³ (reached)",
        of: command_effort,
        summary: Summary::MedianReached,
        scale: 1.0,
        decimals: 3,
    },
    Metric::total("filter_steps", "filter steps", |e| e.filter_steps as f64),
];

/// The executed task-space command `∫|ν|² dt` of a run, in m²/s³.
pub fn command_effort(e: &ChainEpisode) -> f64 {
    let h = e.scenario.arm.dt;
    e.rows.iter().map(|r| r.a_cmd.norm_squared() * h).sum()
}

/// One run of the comparison: a scene in a mode.
#[derive(Clone, Debug, PartialEq)]
pub struct RedundancyRun {
    /// The scene's index.
    pub scene: usize,
    /// Number of links.
    pub links: usize,
    /// Balls in the scene (count).
    pub balls: usize,
    /// The mode.
    pub mode: RedundancyMode,
    /// How it ended (`failed` or `panicked` when it could not run).
    pub outcome: SweepOutcome,
    /// Why it could not run, when it could not (one line; empty otherwise).
    pub reason: String,
    /// Rows in contact with a ball (count; 0 when not run).
    pub contact_steps: usize,
    /// Which plan it followed (`None`: not run).
    pub plan: Option<ChainPlanKind>,
    /// Evaluations the n-link planner spent (count).
    pub plan_evaluations: usize,
    /// The value of each of [`METRICS`], in its order (NaN: not run).
    pub values: Vec<f64>,
}

/// The file name of scene `index`.
fn file_name(links: usize, seed: u64, index: usize) -> String {
    format!("redundancy-links{links}-{seed}-{index}.toml")
}

/// The position of joint `k` (0 the base, `n` the tip) at `q`, in m.
pub fn joint_position(s: &ChainRun, k: usize, q: &JointVector) -> Point2<f64> {
    s.arm.chain.pose(q).points[k]
}

/// One ball across the path of an intermediate joint of `motion` (module doc), with its
/// lines of the file; `None` when no draw met the conditions.
fn draw_ball(
    rng: &mut SplitMix64,
    s: &ChainRun,
    motion: &[JointVector],
) -> Option<(Obstacle, String)> {
    let n = s.arm.chain.n();
    let (start, target) = (s.start_position(), s.target);
    // A sample on either side of the ball's: at least three samples.
    let last = motion.len().checked_sub(1).filter(|l| *l >= 2)?;
    for _ in 0..MAX_DRAWS {
        let k = 1 + (rng.next_u64() % (n as u64 - 1)) as usize;
        let j = ((rng.uniform(0.3, 0.7) * last as f64).round() as usize).clamp(1, last - 1);
        let (radius, rs) = fixed(rng.uniform(0.02, 0.05), 4);
        let o = rng.uniform(-0.5, 0.5) * radius;
        let way = joint_position(s, k, &motion[j + 1]) - joint_position(s, k, &motion[j - 1]);
        if way.norm() == 0.0 {
            continue;
        }
        let across = Vector2::new(-way.y, way.x) / way.norm();
        let (center, ct) = point(joint_position(s, k, &motion[j]) + o * across);
        let ball = Obstacle::Ball { center, radius };
        let off_tip = point_segment_distance(&center, &start, &target) - radius;
        let clear = ChainClearance::new(&s.arm.chain, std::slice::from_ref(&ball))
            .map(|c| {
                [s.arm.start_q, motion[last]]
                    .iter()
                    .all(|q| c.min_distance(q) >= START_CLEARANCE_M)
            })
            .unwrap_or(false);
        if clear && off_tip >= TIP_PATH_CLEARANCE_M {
            return Some((ball, format!("center_m = {ct}\nradius_m = {rs}")));
        }
    }
    None
}

/// Scene `index` of `compare --redundancy --links links --seed seed` (module doc); the
/// same arguments give the same text, byte for byte.
pub fn scene(links: usize, seed: u64, index: usize) -> Scene {
    let mut rng = SplitMix64::new(scene_seed(seed, index) ^ REDUNDANCY_SALT ^ links as u64);
    let info = SceneInfo::unknown(index, scene_seed(seed, index));
    let file = file_name(links, seed, index);
    let header = format!(
        "# trajred compare --redundancy --links {links} --seed {seed} --show {index}\n\
         name = \"redundancy-links{links}-{seed}-{index}\"\n\
         description = \"a ball across an intermediate joint's path, scene {index} of seed {seed}\"\n"
    );
    for _ in 0..MAX_DRAWS {
        let Some((text, s, motion)) = draw_arm(&mut rng, links, (&file, &header), &|_| "clearance")
        else {
            break;
        };
        let Some(first) = draw_ball(&mut rng, &s, &motion) else {
            continue;
        };
        let mut balls = vec![first];
        if rng.unit() < 0.5 {
            balls.extend(draw_ball(&mut rng, &s, &motion));
        }
        // A ball was placed, so the motion has its samples (draw_ball needs three).
        if let Some(end) = motion.last() {
            return with_balls(Scene { info, text }, &s, balls, end);
        }
    }
    Scene {
        info,
        text: format!("# no scene met the conditions in {MAX_DRAWS} draws\n"),
    }
}

/// A run of `mode` that could not run, with `reason`.
fn not_run(
    scene: usize,
    mode: RedundancyMode,
    outcome: SweepOutcome,
    reason: String,
) -> RedundancyRun {
    RedundancyRun {
        scene,
        links: 0,
        balls: 0,
        mode,
        outcome,
        reason,
        contact_steps: 0,
        plan: None,
        plan_evaluations: 0,
        values: vec![f64::NAN; METRICS.len()],
    }
}

/// Scene `index` run in `mode`, a panic in it ending the run as `panicked`.
fn run_mode(s: &ChainRun, index: usize, mode: RedundancyMode) -> RedundancyRun {
    match catch(|| mode.run(s)) {
        Err(p) => not_run(index, mode, SweepOutcome::Panicked, p.message),
        Ok(Err(e)) => not_run(index, mode, SweepOutcome::Failed, e.to_string()),
        Ok(Ok(e)) => RedundancyRun {
            scene: index,
            links: s.arm.chain.n(),
            balls: s.obstacles.len(),
            mode,
            outcome: SweepOutcome::Run(e.outcome),
            reason: String::new(),
            contact_steps: e.contact_steps,
            plan: Some(e.planning.kind),
            plan_evaluations: e.planning.evaluations,
            values: METRICS.iter().map(|m| (m.of)(&e)).collect(),
        },
    }
}

/// Generates, parses and runs scene `index` in every mode, in [`RedundancyMode::ALL`]'s
/// order.
pub fn run_scene(links: usize, seed: u64, index: usize) -> Vec<RedundancyRun> {
    let parsed = catch(|| {
        let scene = scene(links, seed, index);
        ChainRun::from_toml(&file_name(links, seed, index), &scene.text)
    });
    RedundancyMode::ALL
        .iter()
        .map(|&mode| match &parsed {
            Err(p) => not_run(index, mode, SweepOutcome::Panicked, p.message.clone()),
            Ok(Err(e)) => not_run(index, mode, SweepOutcome::Failed, e.to_string()),
            Ok(Ok(s)) => run_mode(s, index, mode),
        })
        .collect()
}

/// Runs `count` scenes in parallel on `threads` workers (`None`: one per core), calling
/// `progress` as each scene ends; the runs in scene order, then mode order. The error
/// says why the pool could not start.
pub fn run_with_threads(
    (links, seed, count): (usize, u64, usize),
    threads: Option<usize>,
    progress: &(dyn Fn(&[RedundancyRun]) + Sync),
) -> Result<Vec<RedundancyRun>, String> {
    let per_scene = on_threads(threads, || {
        each(count, |i| run_scene(links, seed, i), &|r: &Vec<
            RedundancyRun,
        >| {
            progress(r)
        })
    })?;
    Ok(per_scene.into_iter().flatten().collect())
}

/// Per mode, the cells of the table.
#[derive(Clone, Debug, PartialEq)]
pub struct RedundancySummary {
    /// The mode.
    pub mode: RedundancyMode,
    /// Runs (count).
    pub runs: usize,
    /// Reached, blocked, missed (stopped counted here too), diverged (counts).
    pub reached: usize,
    /// See `reached`.
    pub blocked: usize,
    /// See `reached`.
    pub missed: usize,
    /// See `reached`.
    pub diverged: usize,
    /// Runs that could not run (failed or panicked, count).
    pub not_run: usize,
    /// Runs on the planner's plan, from the least-norm plan or from a sampling route
    /// (`planned` or `routed`, count).
    pub planned: usize,
    /// Each of [`METRICS`] summed up as its [`Summary`] says (NaN: no run to sum).
    pub cells: Vec<f64>,
}

/// The summary of `runs` for `mode`.
pub fn summarise(runs: &[RedundancyRun], mode: RedundancyMode) -> RedundancySummary {
    let of: Vec<&RedundancyRun> = runs.iter().filter(|r| r.mode == mode).collect();
    let count = |o: Outcome| {
        of.iter()
            .filter(|r| r.outcome == SweepOutcome::Run(o))
            .count()
    };
    let ran: Vec<&&RedundancyRun> = of
        .iter()
        .filter(|r| matches!(r.outcome, SweepOutcome::Run(_)))
        .collect();
    let cells = METRICS
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let values = ran.iter().map(|r| r.values[i]);
            match m.summary {
                Summary::Runs => values.filter(|v| *v > 0.0).count() as f64,
                Summary::Total => values.sum(),
                Summary::Least => values.fold(f64::INFINITY, f64::min),
                Summary::MedianReached => {
                    let mut v: Vec<f64> = ran
                        .iter()
                        .filter(|r| r.outcome == SweepOutcome::Run(Outcome::Reached))
                        .map(|r| r.values[i])
                        .collect();
                    v.sort_by(f64::total_cmp);
                    quantile(&v, 0.5).unwrap_or(f64::NAN)
                }
            }
        })
        .collect();
    RedundancySummary {
        mode,
        runs: of.len(),
        reached: count(Outcome::Reached),
        blocked: count(Outcome::Blocked),
        missed: count(Outcome::Missed) + count(Outcome::Stopped),
        diverged: count(Outcome::Diverged),
        not_run: of.len() - ran.len(),
        planned: of
            .iter()
            .filter(|r| matches!(r.plan, Some(ChainPlanKind::Planned | ChainPlanKind::Routed)))
            .count(),
        cells,
    }
}
