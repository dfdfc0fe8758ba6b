//! `trajred fuzz --links N --limits`: the n-link fuzz's scenes ([`super::chain`]) with
//! random torque limits, drawn as `fuzz --limits` draws them for two links
//! ([`super::limits`]), each run end to end.
//!
//! # A scene
//!
//! Scene `i` of `fuzz --links N --limits --seed S` is scene `i` of `fuzz --links N
//! --seed S`, the same draws, with per-link torque limits: the scene is first planned
//! without limits ([`crate::run::prepare_chain`], the plan a run would follow), the
//! per-joint peak `|Γᵢ|` of its plan's predicted motion read off
//! ([`crate::run::planned_limits`]), and each joint's `torque_limit_nm` set to
//! `hᵢ + fᵢ · (peakᵢ − hᵢ)` with `fᵢ = U(0.3, 0.8)` ([`super::limits::FRACTIONS`])
//! drawn from SplitMix64 seeded with `s_i ⊕ `[`LIMITS_SALT`]` ⊕ N`, written to 1 µN·m.
//! `hᵢ` is the larger holding torque of the arm at rest at its start (`|ĝᵢ(q₀)|`) and at
//! the end of the plan's predicted motion (0 without gravity), raised by twice the
//! plan's margin (`hᵢ / (1 − 2·`[`CHAIN_LIMIT_MARGIN`]`)`, so that the arm held at its
//! start or its end has room for its feedback), and a peak below it is raised to it: a
//! joint whose plan needs no more than its holding torque gets that limit. A scene that
//! does not parse or plan keeps no limit.
//!
//! A plan over `T` that breaks a limit is `blocked` with its `least_duration_s`
//! ([`crate::run::chain_least_duration`]); with `stretch` the run uses that horizon.
//!
//! # What is checked
//!
//! Every run that is not blocked should run with no saturated sample, no contact and at
//! least 1 mm of clearance.

use super::chain::{file_name, record, scene as chain_scene, ChainFuzzRun};
use super::limits::{drawn_limit, limit_block, LimitBlock, FRACTIONS, LIMITS_SALT};
use super::{guarded, scene_seed, FuzzRun, Scene};
use crate::report::sweep::{self, SweepOutcome};
use crate::rng::SplitMix64;
use crate::run::{planned_limits, prepare_chain, run_chain, CHAIN_LIMIT_MARGIN};
use crate::scenario::ChainRun;

/// A limited n-link scene: the scene with its limits, and where they came from.
#[derive(Clone, Debug, PartialEq)]
pub struct ChainLimitedScene {
    /// The scene, its text with the limits.
    pub scene: Scene,
    /// Per joint, the unlimited plan's peak `|Γᵢ|`, in N·m (empty: not planned).
    pub peaks: Vec<f64>,
    /// Per joint, the limit as written, in N·m (`None`: no limit).
    pub limits: Vec<Option<f64>>,
}

/// What a limited n-link scene's run showed beyond a [`ChainFuzzRun`].
#[derive(Clone, Debug, PartialEq)]
pub struct ChainLimitedRun {
    /// The run, as the n-link fuzz records it.
    pub run: ChainFuzzRun,
    /// Per joint, the unlimited plan's peak, in N·m.
    pub peaks: Vec<f64>,
    /// Per joint, the limit, in N·m.
    pub limits: Vec<Option<f64>>,
    /// How it was blocked by a limit (`None`: not blocked by one, or not run).
    pub block: Option<LimitBlock>,
    /// The least duration, when searched and found, in s.
    pub least_duration: Option<f64>,
    /// The horizon run instead (`stretch`), in s.
    pub stretched_to: Option<f64>,
    /// Samples the motors saturated, all links (count).
    pub saturated_steps: usize,
    /// Per joint, the largest `|Γᵢ|` of the plan followed (or blocked), in N·m.
    pub plan_peaks: Vec<f64>,
}

impl From<ChainFuzzRun> for ChainLimitedRun {
    fn from(run: ChainFuzzRun) -> Self {
        ChainLimitedRun {
            run,
            peaks: Vec::new(),
            limits: Vec::new(),
            block: None,
            least_duration: None,
            stretched_to: None,
            saturated_steps: 0,
            plan_peaks: Vec::new(),
        }
    }
}

impl From<FuzzRun> for ChainLimitedRun {
    fn from(run: FuzzRun) -> Self {
        ChainFuzzRun::from(run).into()
    }
}

impl AsMut<FuzzRun> for ChainLimitedRun {
    fn as_mut(&mut self) -> &mut FuzzRun {
        &mut self.run.run
    }
}

/// Per joint, the unlimited plan's peak `|Γᵢ|` and the larger holding torque of the
/// start and of the plan's end (N·m), of the n-link scene `text`.
fn unlimited_peaks(file: &str, text: &str) -> Option<(Vec<f64>, Vec<f64>)> {
    let s = ChainRun::from_toml(file, text).ok()?;
    let ((s, c, _), _) = prepare_chain(&s).ok()?;
    let f = planned_limits(&s, &c);
    let start = s.estimate().gravity(&s.arm.start_q, s.arm.gravity);
    let holding = (0..s.arm.chain.n())
        .map(|i| start[i].abs().max(f.holding[i]))
        .collect();
    Some((f.peak_torque, holding))
}

/// Scene `index` of `trajred fuzz --links links --limits --seed seed` (module doc);
/// the same arguments give the same text, byte for byte.
pub fn scene(links: usize, seed: u64, index: usize) -> ChainLimitedScene {
    let mut scene = chain_scene(links, seed, index);
    let mut rng = SplitMix64::new(scene_seed(seed, index) ^ LIMITS_SALT ^ links as u64);
    let fractions: Vec<f64> = (0..links)
        .map(|_| rng.uniform(FRACTIONS[0], FRACTIONS[1]))
        .collect();
    let file = file_name(links, seed, index);
    let mut limits = vec![None; links];
    let Some((peaks, holding)) = unlimited_peaks(&file, &scene.text) else {
        return ChainLimitedScene {
            scene,
            peaks: Vec::new(),
            limits,
        };
    };
    let table = "[[robot.links]]\n";
    let mut at = 0;
    for i in 0..links {
        let Some(found) = scene.text[at..].find(table) else {
            break;
        };
        at += found + table.len();
        let floor = holding[i] / (1.0 - 2.0 * CHAIN_LIMIT_MARGIN);
        let peak = peaks[i].max(floor);
        if let Some((limit, lines)) = drawn_limit(i, peak, floor, fractions[i]) {
            limits[i] = Some(limit);
            scene.text.insert_str(at, &lines);
            at += lines.len();
        }
    }
    ChainLimitedScene {
        scene,
        peaks,
        limits,
    }
}

/// Generates, plans, limits and runs scene `index` of `trajred fuzz --links links
/// --limits --seed seed` (with `stretch` when asked); a panic in any of it ends the
/// scene as `panicked`.
pub fn run_scene(links: usize, seed: u64, index: usize, stretch: bool) -> ChainLimitedRun {
    guarded(
        seed,
        index,
        || {
            let limited = scene(links, seed, index);
            let file = file_name(links, seed, index);
            let info = limited.scene.info.clone();
            let mut out: ChainLimitedRun = match ChainRun::from_toml(&file, &limited.scene.text) {
                Err(e) => {
                    FuzzRun::not_run(info, SweepOutcome::Rejected, sweep::rejection(&e)).into()
                }
                Ok(mut s) => {
                    s.stretch = stretch;
                    match run_chain(&s) {
                        Err(e) => {
                            FuzzRun::not_run(info, SweepOutcome::Failed, e.to_string()).into()
                        }
                        Ok(e) => {
                            let mut out = ChainLimitedRun::from(record(info, &s, &e));
                            if let Some(b) = &e.limits.blocked {
                                out.run.run.reason = b.name().to_string();
                                out.block = Some(limit_block(b));
                            }
                            out.least_duration = e.limits.stretch.least_duration;
                            out.stretched_to = e.limits.stretch.stretched_to;
                            out.saturated_steps = e.limits.steps.iter().map(|l| l.saturated).sum();
                            out.plan_peaks = e.limits.plan_peak_torque.clone();
                            out
                        }
                    }
                }
            };
            out.peaks = limited.peaks;
            out.limits = limited.limits;
            out
        },
        || chain_scene(links, seed, index).info,
    )
}

/// Runs `count` scenes of `fuzz --links links --limits --seed seed` in parallel on
/// `threads` workers (`None`: one per core), calling `progress` as each ends; the runs
/// in scene order. The error says why the pool could not start.
pub fn run_with_threads(
    (links, seed, count): (usize, u64, usize),
    (threads, stretch): (Option<usize>, bool),
    progress: &(dyn Fn(&ChainLimitedRun) + Sync),
) -> Result<Vec<ChainLimitedRun>, String> {
    super::on_threads(threads, || {
        super::each(count, |i| run_scene(links, seed, i, stretch), progress)
    })
}
