//! `trajred fuzz --links N` (issue 19): random well-formed scenes of an arm of `N` links
//! (3 to 6) around static balls, each run end to end by [`crate::run::run_chain`].
//!
//! # A scene
//!
//! Scene `i` of `fuzz --links N --seed S` draws every number from SplitMix64 seeded with
//! `s_i ⊕ `[`LINKS_SALT`]` ⊕ N` (`s_i` the static fuzz's scene seed,
//! [`super::scene_seed`]). With `U(a, b)` uniform, each draw redrawn until it meets the
//! conditions in brackets (at most [`super::MAX_DRAWS`] times):
//!
//! - each link: length `l = U(0.3, 0.8)` m, mass `U(0.2, 1.5)` kg, centre of mass
//!   `U(0.3, 0.6)·l` from its joint, inertia `U(0.05, 0.12)·m l²` about it
//!   ([`LENGTHS_M`], [`MASSES_KG`], [`COM_FRACTIONS`], [`INERTIA_FACTORS`]), the
//!   default link radius;
//! - start `q = (U(−π, π), ±U(0.3, 1.2), …)` rad, each sign with equal odds
//!   [`σ_min(J) ≥ 0.1` m there];
//! - an absolute target (`position_m`) at `S + d·(cos θ, sin θ)`, `d = U(0.1, 0.4)` m,
//!   `θ = U(−π, π)` [inside the chain's workspace as the reader checks it, and
//!   `σ_min(J) ≥ 0.05` m all along the least-norm plan's predicted internal motion
//!   without obstacles, so neither the target nor the way to it is near a kinematic
//!   singularity];
//! - `T` a whole number of ms from 600 to 1200 (`dt_s` = 1 ms), gravity 9.81 m/s² or 0
//!   with equal odds, the joint task `clearance` (odds 1/2), `posture` or `none`
//!   (1/4 each);
//! - 0 to 3 balls (equal odds), radius `U(0.02, 0.06)` m, centred at path fraction
//!   `U(0.2, 0.8)` and `U(−0.1, 0.1)` m to the path's left [clear by
//!   [`super::START_CLEARANCE_M`] of the arm at its start pose and at its target pose:
//!   the last pose of the obstacle-free least-norm plan's predicted internal motion,
//!   under the scene's joint task].
//!
//! Angles are written to 0.1 mrad, lengths and positions to 0.1 mm, masses and
//! inertias to 6 decimals; every check is made on the scene as the reader reads it.
//!
//! # What is checked
//!
//! Each run's least whole-arm clearance is recomputed from its CSV's `q1..qn` alone
//! ([`csv_clearance`]); the issue asks for at most 1 % of the started runs missed or
//! stopped, no contact and at least 1 mm of clearance. `blocked` is the planner's "no
//! route found within budget" ([`crate::run::NO_ROUTE_WITHIN_BUDGET`]).

use super::{fixed, guarded, point, scene_seed, FuzzRun, Scene, SceneInfo, MAX_DRAWS};
use crate::geometry::chain::ChainClearance;
use crate::geometry::obstacle::Obstacle;
use crate::model::chain::{Chain, JointVector};
use crate::report::output::chain::csv;
use crate::report::sweep::{self, SweepOutcome};
use crate::rng::SplitMix64;
use crate::run::{chain_controller, run_chain, ChainEpisode, ChainPlanKind, Outcome};
use crate::scenario::ChainRun;
use nalgebra::Vector2;
use std::f64::consts::PI;
use std::fmt::Write;

/// XORed (with `N`) into a scene's seed to seed its draws ("chain" in ASCII).
pub const LINKS_SALT: u64 = 0x63_6861_696e;

/// The fewest and the most links of `fuzz --links`.
pub const LINKS: [usize; 2] = [3, 6];

/// Range of a link's length, in m.
pub const LENGTHS_M: [f64; 2] = [0.3, 0.8];

/// Range of a link's mass, in kg.
pub const MASSES_KG: [f64; 2] = [0.2, 1.5];

/// Range of a link's centre of mass, as a fraction of its length.
pub const COM_FRACTIONS: [f64; 2] = [0.3, 0.6];

/// Range of a link's inertia about its centre of mass, as a fraction of `m l²`.
pub const INERTIA_FACTORS: [f64; 2] = [0.05, 0.12];

/// What an n-link scene's run showed beyond a [`FuzzRun`].
#[derive(Clone, Debug, PartialEq)]
pub struct ChainFuzzRun {
    /// The run, in the static fuzz's terms (`min_clearance` recomputed from the CSV's
    /// joint angles).
    pub run: FuzzRun,
    /// Number of links.
    pub links: usize,
    /// The joint task (`clearance`, `posture`, `none`; empty when not parsed).
    pub joint_task: &'static str,
    /// Which plan the run followed (`None`: not run).
    pub plan: Option<ChainPlanKind>,
    /// Evaluations the n-link planner spent (count).
    pub plan_evaluations: usize,
    /// Smallest singular value of `J` over the run, in m (NaN: not run).
    pub min_singular_value: f64,
}

impl From<FuzzRun> for ChainFuzzRun {
    fn from(run: FuzzRun) -> Self {
        ChainFuzzRun {
            run,
            links: 0,
            joint_task: "",
            plan: None,
            plan_evaluations: 0,
            min_singular_value: f64::NAN,
        }
    }
}

impl AsMut<FuzzRun> for ChainFuzzRun {
    fn as_mut(&mut self) -> &mut FuzzRun {
        &mut self.run
    }
}

/// The file name of scene `index` of `fuzz --links links --seed seed`.
pub(super) fn file_name(links: usize, seed: u64, index: usize) -> String {
    format!("fuzz-links{links}-{seed}-{index}.toml")
}

/// The `[[robot.links]]` tables of `n` drawn links (module doc).
fn draw_links(rng: &mut SplitMix64, n: usize) -> String {
    let mut t = String::new();
    for _ in 0..n {
        let (l, ls) = fixed(rng.uniform(LENGTHS_M[0], LENGTHS_M[1]), 4);
        let (m, ms) = fixed(rng.uniform(MASSES_KG[0], MASSES_KG[1]), 6);
        let (_, cs) = fixed(rng.uniform(COM_FRACTIONS[0], COM_FRACTIONS[1]) * l, 4);
        let (_, is) = fixed(
            rng.uniform(INERTIA_FACTORS[0], INERTIA_FACTORS[1]) * m * l * l,
            6,
        );
        let _ = writeln!(
            t,
            "[[robot.links]]\nlength_m = {ls}\ncom_m = {cs}\nmass_kg = {ms}\ninertia_kgm2 = {is}\n"
        );
    }
    t
}

/// The head of a scene (everything but its obstacles) and the scenario it reads as,
/// with the arm's target pose (module doc); `None` when no draw met the conditions.
fn draw_head(
    rng: &mut SplitMix64,
    (links, seed, index): (usize, u64, usize),
) -> Option<(String, ChainRun, JointVector)> {
    let file = file_name(links, seed, index);
    let header = format!(
        "# trajred fuzz --links {links} --seed {seed} --show {index}\n\
         name = \"fuzz-links{links}-{seed}-{index}\"\n\
         description = \"random {links}-link scene {index} of seed {seed}\"\n"
    );
    let (text, s, motion) = draw_arm(rng, links, (&file, &header), &draw_task)?;
    let end = *motion.last()?;
    Some((text, s, end))
}

/// The joint task (module doc): `clearance` with odds 1/2, `posture` or `none`.
pub(super) fn draw_task(rng: &mut SplitMix64) -> &'static str {
    match rng.next_u64() % 4 {
        0 | 1 => "clearance",
        2 => "posture",
        _ => "none",
    }
}

/// An obstacle-free scene of `links` links drawn as the module doc says (links, start,
/// absolute target, `T`, gravity, then the joint task `task` draws), its text starting
/// with `header` (its comment, `name` and `description` lines) and read as file
/// `file`; with the scenario it reads as and the predicted internal motion of its
/// least-norm plan (one pose a sample, under the drawn joint task without obstacles).
/// `None` when no draw met the conditions in [`MAX_DRAWS`] draws.
pub(crate) fn draw_arm(
    rng: &mut SplitMix64,
    links: usize,
    (file, header): (&str, &str),
    task: &dyn Fn(&mut SplitMix64) -> &'static str,
) -> Option<(String, ChainRun, Vec<JointVector>)> {
    for _ in 0..MAX_DRAWS {
        let robot = draw_links(rng, links);
        let q: Vec<String> = (0..links)
            .map(|i| {
                let x = match i {
                    0 => rng.uniform(-PI, PI),
                    _ => rng.uniform(0.3, 1.2) * if rng.unit() < 0.5 { -1.0 } else { 1.0 },
                };
                fixed(x, 4).1
            })
            .collect();
        let (d, a) = (rng.uniform(0.1, 0.4), rng.uniform(-PI, PI));
        let ms = 600 + rng.next_u64() % 601;
        let gravity = if rng.unit() < 0.5 { "9.81" } else { "0.0" };
        let task = task(rng);
        let mut text = format!(
            "{header}duration_s = {}\ndt_s = 0.001\ngravity_mps2 = {gravity}\n\n{robot}",
            fixed(ms as f64 / 1000.0, 3).1
        );
        let _ = writeln!(text, "[start]\nq_rad = [{}]\n", q.join(", "));
        let probe = format!("{text}[target]\noffset_m = [0.0, 0.0]\n");
        let Ok(Some(start)) = ChainRun::from_toml(file, &probe).map(|s| {
            let q0 = s.arm.start_q;
            (s.arm.chain.smallest_singular_value(&q0) >= 0.1).then(|| s.start_position())
        }) else {
            continue;
        };
        let (_, at) = point(start + d * Vector2::new(a.cos(), a.sin()));
        let _ = writeln!(
            text,
            "[target]\nposition_m = {at}\n\n[controller]\njoint_task = \"{task}\""
        );
        if let Some((s, motion)) = well_posed(file, &text) {
            return Some((text, s, motion));
        }
    }
    None
}

/// The scene `text` as read, and the predicted internal motion of its obstacle-free
/// least-norm plan, when it reads and that motion keeps `σ_min(J) ≥ 0.05` m.
fn well_posed(file: &str, text: &str) -> Option<(ChainRun, Vec<JointVector>)> {
    let s = ChainRun::from_toml(file, text).ok()?;
    let c = chain_controller(&s).ok()?;
    let motion = c.predicted_motion(&s.arm.start_q);
    let chain = &s.arm.chain;
    let ok = motion.len() == s.samples + 1
        && motion
            .iter()
            .all(|q| chain.smallest_singular_value(q) >= 0.05);
    ok.then_some((s, motion))
}

/// Up to three balls near the straight path, clear of the start and target poses.
fn draw_balls(rng: &mut SplitMix64, s: &ChainRun, end: &JointVector) -> Vec<(Obstacle, String)> {
    let count = (rng.next_u64() % 4) as usize;
    let (start, target) = (s.start_position(), s.target);
    let e = (target - start).normalize();
    let left = Vector2::new(-e.y, e.x);
    let mut out = Vec::with_capacity(count);
    for _ in 0..count {
        for _ in 0..MAX_DRAWS {
            let f = rng.uniform(0.2, 0.8);
            let o = rng.uniform(-0.1, 0.1);
            let (center, ct) = point(start + f * (target - start) + o * left);
            let (radius, rs) = fixed(rng.uniform(0.02, 0.06), 4);
            let ball = Obstacle::Ball { center, radius };
            let clear = ChainClearance::new(&s.arm.chain, std::slice::from_ref(&ball))
                .map(|c| {
                    [s.arm.start_q, *end]
                        .iter()
                        .all(|q| c.min_distance(q) >= super::START_CLEARANCE_M)
                })
                .unwrap_or(false);
            if clear {
                let lines = format!("center_m = {ct}\nradius_m = {rs}");
                out.push((ball, lines));
                break;
            }
        }
    }
    out
}

/// Scene `index` of `trajred fuzz --links links --seed seed` (module doc); the same
/// arguments give the same text, byte for byte.
pub fn scene(links: usize, seed: u64, index: usize) -> Scene {
    let mut rng = SplitMix64::new(scene_seed(seed, index) ^ LINKS_SALT ^ links as u64);
    let info = SceneInfo::unknown(index, scene_seed(seed, index));
    let Some((text, s, end)) = draw_head(&mut rng, (links, seed, index)) else {
        return Scene {
            info,
            text: format!("# no scene met the conditions in {MAX_DRAWS} draws\n"),
        };
    };
    let balls = draw_balls(&mut rng, &s, &end);
    with_balls(Scene { info, text }, &s, balls, &end)
}

/// `scene` (its head drawn, `s` read from it) with the balls `balls` (each an obstacle
/// and its lines of the file) written into its file and its information filled: the
/// duration, the start–target distance, gravity, the shapes and the clearance of the
/// arm at the target pose `end` (rad).
pub(crate) fn with_balls(
    mut scene: Scene,
    s: &ChainRun,
    balls: Vec<(Obstacle, String)>,
    end: &JointVector,
) -> Scene {
    for (_, lines) in &balls {
        let _ = writeln!(scene.text, "\n[[obstacles]]\nshape = \"ball\"\n{lines}");
    }
    let all: Vec<Obstacle> = balls.into_iter().map(|(b, _)| b).collect();
    let info = &mut scene.info;
    info.duration = s.duration;
    info.distance = (s.target - s.start_position()).norm();
    info.gravity = s.arm.gravity;
    info.shapes = vec!["ball"; all.len()];
    info.target_clearance =
        ChainClearance::new(&s.arm.chain, &all).map_or(f64::NAN, |c| c.min_distance(end));
    scene
}

/// The least whole-arm clearance (m, `+∞` without obstacles) of the run `e`
/// recomputed from its CSV's joint angles `q1..qn` alone (and each row's time `t`,
/// for obstacles on known paths), on the true chain.
pub fn csv_clearance(e: &ChainEpisode) -> f64 {
    let s = &e.scenario;
    let n = s.arm.chain.n();
    let Ok(geometry) = ChainClearance::new(&s.arm.chain, &s.obstacles) else {
        return f64::NAN;
    };
    // Moving obstacles where their known paths put them at the row's time `t`.
    let geometry = geometry.with_motions(&s.motions);
    let text = csv(e);
    let mut least = f64::INFINITY;
    for line in text.lines().skip(1) {
        let mut cells = line.split(',').map(|x| x.parse().unwrap_or(f64::NAN));
        let t = cells.next().unwrap_or(f64::NAN);
        let q: Vec<f64> = cells.take(n).collect();
        least = least.min(geometry.min_distance_at(&Chain::joint_vector(&q), t));
    }
    least
}

/// The run of a parsed scene in the static fuzz's terms, and what it adds.
pub(super) fn record(info: SceneInfo, s: &ChainRun, e: &ChainEpisode) -> ChainFuzzRun {
    let mut run = FuzzRun::not_run(info, SweepOutcome::Run(e.outcome), String::new());
    run.reason = match e.outcome {
        Outcome::Blocked => crate::run::NO_ROUTE_WITHIN_BUDGET.to_string(),
        Outcome::Missed => format!(
            "missed: {:.2} mm from the target at {:.1} mm/s",
            e.final_error * 1e3,
            e.final_speed * 1e3
        ),
        _ => String::new(),
    };
    run.final_error = e.final_error;
    run.final_speed = e.final_speed;
    run.min_clearance = csv_clearance(e);
    run.plan_min_clearance = e.plan_min_clearance;
    run.contact_steps = e.contact_steps;
    run.filter_interventions = e.filter_steps;
    run.peak_torque = e.rows.iter().map(|r| r.tau.amax()).fold(0.0, f64::max);
    run.peak_tracking_error = e.max_tracking_error;
    ChainFuzzRun {
        run,
        links: s.arm.chain.n(),
        joint_task: s.joint_task.task.name(),
        plan: Some(e.planning.kind),
        plan_evaluations: e.planning.evaluations,
        min_singular_value: e.min_singular_value,
    }
}

/// Generates, parses and runs scene `index` of `trajred fuzz --links links --seed
/// seed`; a panic in any of it ends the scene as `panicked`.
pub fn run_scene(links: usize, seed: u64, index: usize) -> ChainFuzzRun {
    guarded(
        seed,
        index,
        || {
            let scene = scene(links, seed, index);
            let file = file_name(links, seed, index);
            let info = scene.info.clone();
            match ChainRun::from_toml(&file, &scene.text) {
                Err(e) => {
                    FuzzRun::not_run(info, SweepOutcome::Rejected, sweep::rejection(&e)).into()
                }
                Ok(s) => match run_chain(&s) {
                    Err(e) => FuzzRun::not_run(info, SweepOutcome::Failed, e.to_string()).into(),
                    Ok(e) => record(info, &s, &e),
                },
            }
        },
        || scene(links, seed, index).info,
    )
}

/// Runs `count` scenes of `fuzz --links links --seed seed` in parallel on `threads`
/// workers (`None`: one per core), calling `progress` as each ends; the runs in scene
/// order. The error says why the pool could not start.
pub fn run_with_threads(
    (links, seed, count): (usize, u64, usize),
    threads: Option<usize>,
    progress: &(dyn Fn(&ChainFuzzRun) + Sync),
) -> Result<Vec<ChainFuzzRun>, String> {
    super::on_threads(threads, || {
        super::each(count, |i| run_scene(links, seed, i), progress)
    })
}
