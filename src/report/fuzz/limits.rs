//! `trajred fuzz --limits`: the static fuzz's scenes with random torque limits
//! (issue 17), each run end to end.
//!
//! # A scene
//!
//! Scene `i` of `fuzz --limits --seed S` is scene `i` of the static fuzz ([`super`]),
//! the same draws, with per-link torque limits: the scene is first planned without
//! limits ([`crate::run::prepare`], the plan a run would follow), its per-joint peak
//! `|Γᵢ|` along the plan read off ([`crate::run::plan_peak_torque`]), and each joint's
//! `torque_limit_nm` set to `hᵢ + fᵢ · (peakᵢ − hᵢ)` with `fᵢ = U(0.3, 0.8)` drawn from
//! SplitMix64 seeded with `s_i ⊕ `[`LIMITS_SALT`] (`s_i` the scene's seed), written to
//! 1 µN·m ([`LIMIT_DECIMALS`]). `hᵢ` is the larger holding torque `|gᵢ(q)|` of the arm
//! at rest at its start and at its target (0 without gravity, where the limit is
//! `fᵢ · peakᵢ`, the "30 to 80 % of the peaks"): a fraction of a peak is
//! meaningful only above the holding torque, and a limit below the start's would let
//! the arm fall before it moves, below the target's would block every horizon. A joint
//! whose limit would be below 1 µN·m, or a scene that does not parse or plan, keeps no
//! limit on it. `trajred fuzz --limits --show i --seed S` prints the file with its
//! limits, each with the peak, holding torque and fraction it came from.
//!
//! A plan over `T` that breaks a limit is `blocked` with its `least_duration_s`
//! ([`crate::run::least_duration`]; none when gravity along the path, which no horizon
//! changes, needs more); `stretch` is not set.
//!
//! # What is checked
//!
//! Every run that trajred plans within the limits (not blocked) should run with no
//! saturated sample (`saturated_steps` = 0 on both links), no contact and at least
//! 1 mm of clearance; [`crate::report::output::fuzz_limits`] tabulates it.

use super::{guarded, run_text, scene_flagged, scene_seed, FuzzRun, FuzzSettings, Scene};
use crate::model::arm::ElbowBranch;
use crate::rng::SplitMix64;
use crate::run::{plan_peak_torque, prepare, BlockReason, Episode};
use crate::scenario::Scenario;
use std::fmt::Write;

/// XORed into a scene's seed to seed its limits' draws ("limits" in ASCII).
pub const LIMITS_SALT: u64 = 0x6c69_6d69_7473;

/// The least and the largest fraction of the unlimited plan's peak a limit is drawn
/// at (dimensionless).
pub const FRACTIONS: [f64; 2] = [0.3, 0.8];

/// Decimals a limit is written with (N·m: 1 µN·m).
pub const LIMIT_DECIMALS: usize = 6;

/// A limited scene: the static scene with its limits, and where they came from.
#[derive(Clone, Debug, PartialEq)]
pub struct LimitedScene {
    /// The scene, its text with the limits.
    pub scene: Scene,
    /// Per joint, the unlimited plan's peak `|Γᵢ|`, in N·m (NaN: not planned).
    pub peaks: [f64; 2],
    /// Per joint, the fraction drawn (dimensionless).
    pub fractions: [f64; 2],
    /// Per joint, the limit as written, in N·m (`None`: no limit).
    pub limits: [Option<f64>; 2],
}

/// How a limited run was blocked, if it was.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LimitBlock {
    /// Its plan over `T` broke a torque limit (a longer horizon may keep it).
    TorquePlan,
    /// The holding torque at the target is above a limit (every horizon).
    TorqueHolding,
    /// Another limit (joint, speed).
    OtherLimit,
    /// A reason that is not a limit (target, via point, route).
    Other,
}

impl LimitBlock {
    /// The word in `fuzz.csv`.
    pub fn name(&self) -> &'static str {
        match self {
            LimitBlock::TorquePlan => "torque limit (plan)",
            LimitBlock::TorqueHolding => "torque limit (holding)",
            LimitBlock::OtherLimit => "other limit",
            LimitBlock::Other => "not a limit",
        }
    }
}

/// What a limited scene's run showed beyond a [`FuzzRun`].
#[derive(Clone, Debug, PartialEq)]
pub struct LimitedRun {
    /// The run, as the static fuzz records it.
    pub run: FuzzRun,
    /// Per joint, the unlimited plan's peak, in N·m (NaN: not planned).
    pub peaks: [f64; 2],
    /// Per joint, the limit, in N·m (`None`: none).
    pub limits: [Option<f64>; 2],
    /// How it was blocked (`None`: not blocked, or not run).
    pub block: Option<LimitBlock>,
    /// The least duration of a `torque limit (plan)` block, in s.
    pub least_duration: Option<f64>,
    /// Samples the motors saturated, both links (count).
    pub saturated_steps: usize,
    /// Per joint, the largest `|Γᵢ|` of the plan followed, in N·m (NaN: not run).
    pub plan_peaks: [f64; 2],
}

impl From<FuzzRun> for LimitedRun {
    fn from(run: FuzzRun) -> Self {
        Self {
            run,
            peaks: [f64::NAN; 2],
            limits: [None; 2],
            block: None,
            least_duration: None,
            saturated_steps: 0,
            plan_peaks: [f64::NAN; 2],
        }
    }
}

impl AsMut<FuzzRun> for LimitedRun {
    fn as_mut(&mut self) -> &mut FuzzRun {
        &mut self.run
    }
}

/// The unlimited plan's per-joint peak `|Γᵢ|` of the scene `text` (file `file`), and
/// per joint the larger holding torque `|gᵢ(q)|` of the start and the target poses (on
/// the start's elbow branch; 0 without gravity), in N·m.
fn unlimited_peaks(file: &str, text: &str) -> Option<([f64; 2], [f64; 2])> {
    let s = Scenario::from_toml(file, text).ok()?;
    let p = prepare(&s).ok()?;
    let estimate = s.estimate();
    let peaks = plan_peak_torque(p.controller.planner(), &estimate, s.gravity);
    let branch = ElbowBranch::of(&s.start_q);
    let target = estimate.inverse_kinematics(&s.target, branch, s.start_q[0])?;
    let hold = |q| estimate.gravity(q, s.gravity).abs();
    let (at_start, at_target) = (hold(&s.start_q), hold(&target));
    Some((peaks, [0, 1].map(|i| at_start[i].max(at_target[i]))))
}

/// Scene `index` of `trajred fuzz --limits --seed seed` (module doc); the same
/// arguments give the same text, byte for byte.
pub fn scene(seed: u64, index: usize) -> LimitedScene {
    let mut scene = scene_flagged(seed, index, " --limits");
    let mut rng = SplitMix64::new(scene_seed(seed, index) ^ LIMITS_SALT);
    let fractions = [0, 1].map(|_| rng.uniform(FRACTIONS[0], FRACTIONS[1]));
    let file = format!("fuzz-limits-{seed}-{index}.toml");
    let (peaks, holding) = unlimited_peaks(&file, &scene.text).unwrap_or(([f64::NAN; 2], [0.0; 2]));
    let mut limits = [None; 2];
    let mut tables = String::new();
    for i in 0..2 {
        let _ = writeln!(tables, "[[robot.links]]");
        if let Some((limit, lines)) = drawn_limit(i, peaks[i], holding[i], fractions[i]) {
            limits[i] = Some(limit);
            tables.push_str(&lines);
        }
        tables.push('\n');
    }
    if limits.iter().any(Option::is_some) {
        if let Some(at) = scene.text.find("[start]") {
            scene.text.insert_str(at, &tables);
        }
    }
    LimitedScene {
        scene,
        peaks,
        fractions,
        limits,
    }
}

/// The torque limit of joint `joint` (0 at the base) drawn at the fraction `f` between
/// its holding torque `h` and the unlimited plan's `peak` (N·m): `h + f (peak − h)`
/// written to [`LIMIT_DECIMALS`], and its lines of a `[[robot.links]]` table (a comment
/// saying where it came from, then `torque_limit_nm = …`); `None` when it is not
/// positive (module doc).
pub(super) fn drawn_limit(joint: usize, peak: f64, h: f64, f: f64) -> Option<(f64, String)> {
    let (limit, text) = super::fixed(h + f * (peak - h), LIMIT_DECIMALS);
    if !(limit.is_finite() && limit > 0.0) {
        return None;
    }
    let from = if h > 0.0 {
        format!(
            "h + {f:.3} (peak − h): the unlimited plan's peak |Γ{}| = {peak:.6} N·m, the \
             holding torque h = {h:.6} N·m",
            joint + 1
        )
    } else {
        format!(
            "{f:.3} of the unlimited plan's peak |Γ{}| = {peak:.6} N·m",
            joint + 1
        )
    };
    Some((limit, format!("# {from}\ntorque_limit_nm = {text}\n")))
}

/// How `e` was blocked (module doc), if it was.
fn block_of(e: &Episode) -> Option<LimitBlock> {
    e.blocked.as_ref().map(|b| limit_block(&b.reason))
}

/// The [`LimitBlock`] of a block `reason`.
pub(super) fn limit_block(reason: &BlockReason) -> LimitBlock {
    match reason {
        BlockReason::TorqueLimit { in_plan: true, .. } => LimitBlock::TorquePlan,
        BlockReason::TorqueLimit { .. } => LimitBlock::TorqueHolding,
        BlockReason::JointLimit { .. } | BlockReason::SpeedLimit { .. } => LimitBlock::OtherLimit,
        _ => LimitBlock::Other,
    }
}

/// Generates, plans, limits and runs scene `index` of `trajred fuzz --limits --seed
/// seed` with the safety filter on or off (`filter`); a panic in any of it ends the
/// scene as `panicked`.
pub fn run_scene(seed: u64, index: usize, filter: bool) -> LimitedRun {
    let settings = FuzzSettings {
        seed,
        filter,
        ..FuzzSettings::default()
    };
    guarded(
        seed,
        index,
        || {
            let limited = scene(seed, index);
            let file = format!("fuzz-limits-{seed}-{index}.toml");
            let (run, seen) = run_text(
                limited.scene.info,
                &limited.scene.text,
                &file,
                &settings,
                index,
                |_, e| {
                    let least = e.stretch.least_duration;
                    (block_of(e), least, e.limit_steps, e.plan_peak_torque)
                },
            );
            let mut out = LimitedRun::from(run);
            out.peaks = limited.peaks;
            out.limits = limited.limits;
            if let Some((block, least, steps, plan_peaks)) = seen {
                out.block = block;
                out.least_duration = least;
                out.saturated_steps = steps.iter().map(|l| l.saturated).sum();
                out.plan_peaks = plan_peaks;
            }
            out
        },
        || scene_flagged(seed, index, " --limits").info,
    )
}

/// Runs every scene of a limited fuzz in parallel on `threads` workers (`None`: one
/// per core), calling `progress` as each ends; the runs in scene order. The error says
/// why the pool could not start.
pub fn run_with_threads(
    settings: &FuzzSettings,
    threads: Option<usize>,
    progress: &(dyn Fn(&LimitedRun) + Sync),
) -> Result<Vec<LimitedRun>, String> {
    let (seed, filter) = (settings.seed, settings.filter);
    super::on_threads(threads, || {
        super::each(settings.count, |i| run_scene(seed, i, filter), progress)
    })
}
