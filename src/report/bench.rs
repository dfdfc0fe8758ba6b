//! `trajred bench`: the project's speed, measured in one run, side by side with a dense
//! implementation of the same algorithm.
//!
//! Everything is measured on the `fig1c` geometry (the paper's arm, one 5 cm ball dead
//! centre of the path, whole-arm clearance), release build, one thread:
//!
//! * **One learning iteration** (eq. 24: forward pass, whole-arm clearance and gradient
//!   at every sample, adjoint, projection, update) for `N` = 150 … 9600 samples with the
//!   duration fixed at `T` = 0.6 s (`h = T/N`). The structured code ([`Planner`]) is
//!   timed at every iteration of a run of the paper's schedule (one iteration per sample,
//!   `N` iterations from the least-norm plan); the median is reported. The dense code
//!   ([`crate::plan::DensePlanner`]: `G`, `H`, `Φ`, `(ΦG)†` and `Ξ` as full nalgebra
//!   matrices, the same cost and step) is timed on copies of the structured run's states at evenly
//!   spaced iterations, and its update is compared with the structured one (the
//!   *agreement* column: largest difference of `ν_N` after the iteration, relative to
//!   the largest entry, see [`SizeResult::agreement`]). Dense sizes whose `G` and `Ξ`
//!   would need more than the memory budget are skipped, and the table says so. The
//!   structured timings of all sizes are taken in three rounds, so that a burst of load
//!   on a shared machine touches every size alike.
//! * **Growth exponents** `k` of `time ∝ N^k`, least squares on `ln t` against `ln N`.
//! * **Obstacles**: one structured iteration at `N = 600` with 1, 10, 30, 100, 300 and
//!   1000 obstacles ([`crate::scenario::presets::fig1c_with_obstacles`]: the extra ones
//!   clear of the arm, so only the culling grows; above
//!   [`crate::geometry::clearance::BVH_MIN_OBSTACLES`] it runs through a bounding-volume
//!   hierarchy).
//! * **Controller step** ([`crate::control::controller::Controller::step`] with `r = 1`, no
//!   iterations before motion, the clear objective) at `N = 600`, in closed loop with
//!   the engine: median and 99th percentile over every step of several runs. The engine
//!   step per control sample of the same runs, median and p99, with the scenario's
//!   substep count ([`crate::sim::engine::DEFAULT_SUBSTEPS`]) and, for comparison, with
//!   one substep (a second engine in the same loop, fed the same torques).
//! * **Converged least-effort plans** of `fig1b`–`fig1e` ([`EffortPlan`]): set-up plus
//!   iterations of the effort objective until its KKT test passes, against the least
//!   effort IPOPT finds ([`REFERENCE_EFFORT`]).
//! * **Converged plan before motion**: set-up of the planner plus iterations until the
//!   update and the cost stall (no planned position moves by more than
//!   [`STALL_UPDATE`] and `J₂` falls by less than [`STALL_COST`] in one iteration).
//! * **n-link controller step** ([`crate::control::chain::ChainController::step`], issue
//!   19) in closed loop with the n-link engine at `n` = 3 (`elbow`) and `n` = 6
//!   ([`six_link_scene`]), both with the clearance joint task near a ball: median and
//!   99th percentile over every step of several runs, and the engine step beside it.
//! * **n-link planner** ([`crate::run::planned_controller`], issue 19) on
//!   [`three_link_ball`]: the wall time of the plan's choice over its evaluations (each
//!   a rollout of the predicted arm, an accepted step also its adjoint gradient), beside
//!   one two-link learning iteration at the same `N` (the ratio).
//! * **Closed loop**: the real-time factor (simulated time / wall time of
//!   [`crate::run::run`], set-up included) of every built-in scenario with the
//!   paper's schedule (`r = 1`, no iterations before motion) and with the default
//!   settings (`r = 1` after up to 5000 iterations before motion).
//!
//! The dense matrices live in [`crate::plan::DensePlanner`] only: nothing on the
//! controller's path uses them. The table and the JSON of a [`Report`] are written by
//! [`crate::report::output::bench`].

use crate::model::task::Task;
use crate::plan::planner::Planner;
use crate::report::stats::{growth_exponent, quantile};
use crate::run::{self as episode, EpisodeError};
use crate::scenario::presets::{built_in, clear_objective, paper_schedule};
use crate::scenario::{Scenario, ScenarioError, BUILT_IN};
use measure::{
    measure_converged, measure_effort, measure_hold, measure_loop, measure_moving_steps,
    measure_obstacles, measure_replan_steps, measure_route, measure_sizes, measure_steps,
};

mod chain;
mod measure;

pub use chain::{
    chain_scenes, six_link_scene, three_link_ball, ChainPlannerTiming, ChainStepTiming,
};

/// A plan has stalled when no planned position moves by more than this in one
/// iteration, in m (the controller's default convergence tolerance).
pub const STALL_UPDATE: f64 = 1e-7;

/// … and `J₂` falls by less than this in one iteration, in m².
pub const STALL_COST: f64 = 1e-12;

/// What `trajred bench` measures, and how much.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchSettings {
    /// Horizons `N` to time one learning iteration at (count, each ≥ 2).
    pub sizes: Vec<usize>,
    /// Duration `T` of the `fig1c` motion for every `N`, in s.
    pub duration: f64,
    /// Largest memory the dense `G` and `Ξ` may take, in bytes; larger sizes are skipped.
    pub dense_budget: usize,
    /// States of the structured run at which the dense iteration is timed (count).
    pub dense_samples: usize,
    /// The structured runs at one size are repeated until they took this long, in s
    /// (spread over three rounds through all sizes).
    pub structured_time: f64,
    /// Closed-loop runs of `fig1c` whose controller steps are timed (count).
    pub step_runs: usize,
    /// Runs per scenario and schedule for the real-time factor; the median is kept.
    pub loop_runs: usize,
}

impl Default for BenchSettings {
    /// `N` = 150 … 9600 (doubling), `T` = 0.6 s, a 1 GiB budget for the dense matrices,
    /// 8 dense samples, 0.3 s of structured runs per size, 5 timed closed-loop runs and
    /// 3 runs per scenario.
    fn default() -> Self {
        Self {
            sizes: vec![150, 300, 600, 1200, 2400, 4800, 9600],
            duration: 0.6,
            dense_budget: 1 << 30,
            dense_samples: 8,
            structured_time: 0.3,
            step_runs: 5,
            loop_runs: 3,
        }
    }
}

/// Why the benchmark cannot run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BenchError {
    /// A setting is out of range: which one and what is allowed.
    #[error("{0}")]
    Setting(String),
    /// A built-in scenario could not be read.
    #[error("{0}")]
    Scenario(#[from] ScenarioError),
    /// A scenario could not be set up.
    #[error("{0}")]
    Episode(#[from] EpisodeError),
    /// A measurement could not be set up as it needs (e.g. no new motion to time).
    #[error("{0}")]
    Measurement(String),
}

/// Obstacle counts at which one iteration is timed
/// ([`crate::scenario::presets::fig1c_with_obstacles`]).
pub const OBSTACLE_COUNTS: [usize; 6] = [1, 10, 30, 100, 300, 1000];

/// Least effort `h·Σ|ν|²` (m²/s³) of `fig1b`–`fig1e` at the 1 cm margin, from issue 10:
/// IPOPT (CasADi) on a direct transcription of the same problem (the exact ZOH double
/// integrator, whole-arm clearance ≥ 1 cm at every sample through the same closed-form
/// IK), started from trajred's own path so that both sit in the same homotopy class.
pub const REFERENCE_EFFORT: [(&str, f64); 4] = [
    ("fig1b", 6.57),
    ("fig1c", 8.47),
    ("fig1d", 6.16),
    ("fig1e", 13.70),
];

/// The limited plan's reference ([`crate::scenario::presets::fig1c_limited`]): IPOPT's
/// least effort within the same torque limits, in m²/s³ (issue 17, `docs/limits.md`).
pub const LIMITED_REFERENCE_EFFORT: (&str, f64) = ("fig1c-50%", 5.5918);

/// IPOPT's least effort for the converged plan named `scenario`, in m²/s³, when there
/// is one ([`REFERENCE_EFFORT`], [`LIMITED_REFERENCE_EFFORT`]).
pub fn reference_effort(scenario: &str) -> Option<f64> {
    REFERENCE_EFFORT
        .iter()
        .chain(std::iter::once(&LIMITED_REFERENCE_EFFORT))
        .find(|(n, _)| *n == scenario)
        .map(|(_, v)| *v)
}

/// Largest horizon the benchmark accepts (count).
pub const MAX_SAMPLES: usize = 100_000;

impl BenchSettings {
    /// Checks every setting; the message names the setting and what is allowed.
    pub fn validate(&self) -> Result<(), BenchError> {
        let bad = |s: String| Err(BenchError::Setting(s));
        if self.sizes.is_empty() {
            return bad("sizes: at least one horizon N is needed".into());
        }
        if let Some(n) = self.sizes.iter().find(|n| !(2..=MAX_SAMPLES).contains(*n)) {
            return bad(format!(
                "sizes: N = {n} is outside 2..={MAX_SAMPLES} (a task needs two samples)"
            ));
        }
        if !(self.duration.is_finite() && self.duration > 0.0) {
            return bad(format!(
                "duration: {} s must be finite and positive",
                self.duration
            ));
        }
        if !(self.structured_time.is_finite() && self.structured_time >= 0.0) {
            return bad(format!(
                "structured_time: {} s must be finite and not negative",
                self.structured_time
            ));
        }
        if self.step_runs == 0 || self.loop_runs == 0 {
            return bad("step_runs and loop_runs must be at least 1".into());
        }
        Ok(())
    }
}

/// One learning iteration at one horizon.
#[derive(Clone, Debug, PartialEq)]
pub struct SizeResult {
    /// The horizon `N` (count).
    pub samples: usize,
    /// The sample time `h = T/N`, in s.
    pub sample_time: f64,
    /// Median time of one structured iteration, in s.
    pub structured: f64,
    /// Structured iterations timed (count).
    pub structured_count: usize,
    /// Median time of one dense iteration, in s; `None` when skipped.
    pub dense: Option<f64>,
    /// Dense iterations timed (count).
    pub dense_count: usize,
    /// Memory of the dense `G` and `Ξ`, in bytes.
    pub dense_bytes: usize,
    /// Largest difference between the dense and the structured `ν_N` after the same
    /// iteration, relative to the largest entry of the structured one, over the timed
    /// states but the first, and between the two `ν_R*`. (The first state, `fig1c`'s
    /// least-norm plan, has its tip exactly at the ball's centre at `N/2`: the
    /// clearance normal is undefined there and rounding picks it.)
    pub agreement: Option<f64>,
}

/// Median and tail of a timed quantity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    /// Median (nearest rank, [`quantile`] at 0.5), in s.
    pub median: f64,
    /// 99th percentile (nearest rank), in s.
    pub p99: f64,
    /// Largest, in s.
    pub max: f64,
    /// Number of timings (count).
    pub count: usize,
}

impl Timing {
    /// The statistics of `times` (s); all zero for none.
    pub fn of(times: &[f64]) -> Self {
        let mut t = times.to_vec();
        t.sort_by(f64::total_cmp);
        Self {
            median: quantile(&t, 0.5).unwrap_or(0.0),
            p99: quantile(&t, 0.99).unwrap_or(0.0),
            max: t.last().copied().unwrap_or(0.0),
            count: t.len(),
        }
    }
}

/// The scenes of [`Report::replan_step`], one moving ball each: `cross` (its motion
/// is what the constant-velocity prediction assumes) and `orbit` (a sinusoid, which
/// it does not).
pub const REPLAN_SCENES: [&str; 2] = ["cross", "orbit"];

/// The controller steps of a converged re-plan every sample ([`Report::replan_step`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ReplanTiming {
    /// The step's time (observation, re-plan, filter and torque), in s.
    pub timing: Timing,
    /// Learning iterations per motion sample, mean (count).
    pub iterations_mean: f64,
    /// … and largest (count).
    pub iterations_max: usize,
    /// Share of motion samples whose re-plan converged (its KKT test held).
    pub converged_share: f64,
}

/// The closed loop of one built-in scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct LoopResult {
    /// Scenario name.
    pub scenario: String,
    /// Simulated time `T`, in s.
    pub simulated: f64,
    /// Median wall time of a run with the paper's schedule, in s.
    pub paper_wall: f64,
    /// Median wall time of a run with the default settings, in s.
    pub default_wall: f64,
    /// Iterations before motion with the default settings (count).
    pub default_pre_iterations: usize,
}

impl LoopResult {
    /// Real-time factor with the paper's schedule (simulated / wall time).
    pub fn paper_factor(&self) -> f64 {
        self.simulated / self.paper_wall
    }

    /// Real-time factor with the default settings (simulated / wall time).
    pub fn default_factor(&self) -> f64 {
        self.simulated / self.default_wall
    }
}

/// Time to a converged `fig1c` plan before motion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConvergedPlan {
    /// Median wall time of set-up plus iterations, in s.
    pub wall: f64,
    /// Median wall time of the set-up alone (Gram matrix, `ν_R*`, step size), in s.
    pub set_up: f64,
    /// Iterations until the plan stalled (count).
    pub iterations: usize,
}

/// A converged least-effort plan ([`crate::plan::cost::Objective::Effort`]) of one
/// built-in scenario, set-up included.
#[derive(Clone, Debug, PartialEq)]
pub struct EffortPlan {
    /// Scenario name.
    pub scenario: String,
    /// Median wall time of set-up plus iterations until the KKT test passes, in s.
    pub wall: f64,
    /// Iterations until converged (count).
    pub iterations: usize,
    /// Whether the KKT test passed within the iterations allowed.
    pub converged: bool,
    /// Effort `h·Σ|ν|²` of the plan, in m²/s³.
    pub effort: f64,
    /// Smallest whole-arm clearance over the planned samples, in m.
    pub min_clearance: f64,
}

/// Everything `trajred bench` measured in one run.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// The settings used.
    pub settings: BenchSettings,
    /// One learning iteration per horizon.
    pub sizes: Vec<SizeResult>,
    /// Growth exponent of the structured iteration over all sizes.
    pub structured_exponent: Option<f64>,
    /// Growth exponent of the dense iteration over the sizes it ran at.
    pub dense_exponent: Option<f64>,
    /// Median structured iteration at `N = 600` against the number of obstacles
    /// ([`crate::scenario::presets::fig1c_with_obstacles`]): `(count, s)`.
    pub obstacles: Vec<(usize, f64)>,
    /// Horizon of the controller-step timing (count).
    pub step_samples: usize,
    /// One controller step (`r = 1`, no iterations before motion).
    pub step: Timing,
    /// One controller step with one moving obstacle: the built-in `cross` (default
    /// schedule, `r = 1`, the plan converged before motion), the measurement of the
    /// ball (planner and filter) included.
    pub moving_step: Timing,
    /// The same steps with a converged re-plan every sample (`replan_step`,
    /// [`crate::control::controller::Online::Replan`]), on [`REPLAN_SCENES`] in turn.
    pub replan_step: Vec<(&'static str, ReplanTiming)>,
    /// One sample that holds the arm still while a new motion is planned (its start
    /// moved, [`crate::control::controller::REPLAN_ITERATIONS_PER_SAMPLE`] iterations, the
    /// hold command).
    pub hold_step: Timing,
    /// One engine step per control sample with `engine_substeps` substeps, from the
    /// same runs.
    pub engine_step: Timing,
    /// Engine substeps per control sample of `engine_step` (count).
    pub engine_substeps: usize,
    /// One engine step with a single substep, fed the same torques in the same runs.
    pub engine_step_one_substep: Timing,
    /// Time to a converged `fig1c` plan.
    pub converged: ConvergedPlan,
    /// Converged least-effort plans of `fig1b`–`fig1e`.
    pub converged_plans: Vec<EffortPlan>,
    /// The closed loop of every built-in scenario.
    pub loops: Vec<LoopResult>,
    /// The global route's search on `fig1c`, per grid resolution.
    pub route: Vec<RouteTiming>,
    /// The n-link controller step at `n` = 3 and 6 ([`chain_scenes`]).
    pub chain_steps: Vec<ChainStepTiming>,
    /// The n-link planner at `n` = 3 ([`three_link_ball`]).
    pub chain_planner: ChainPlannerTiming,
    /// `/proc/loadavg` (1, 5, 15 min) at the start and the end, where readable.
    pub load: [Option<[f64; 3]>; 2],
    /// Logical processors seen (count).
    pub processors: usize,
    /// Whether the code ran with optimisations (a release build, no debug assertions).
    pub optimized: bool,
}

/// One global route search ([`crate::plan::route`]) on `fig1c`: grid, bound, cost.
#[derive(Clone, Debug, PartialEq)]
pub struct RouteTiming {
    /// Cells along `q1` and `q2` (count).
    pub cells: (usize, usize),
    /// The cells' Lipschitz bound over half a cell
    /// ([`crate::plan::RouteGrid::resolution_m`]), in m.
    pub resolution: f64,
    /// Clearance queries of one search (count).
    pub queries: usize,
    /// Median wall time of classifying the grid and searching the route, in s.
    pub median: f64,
    /// Searches timed (count).
    pub count: usize,
}

/// Grids timed for the route search: `(cells along q1, cells along q2)`.
pub const ROUTE_GRIDS: [(usize, usize); 3] = [(512, 256), (1024, 512), (2048, 1024)];

/// The planner of a scenario as [`crate::run::run`] builds it (set up, not iterated),
/// and the task it plans for.
pub fn planner_for(s: &Scenario) -> Result<(Planner, Task), BenchError> {
    let (controller, _, goal) = episode::build_controller(s)?;
    let task = s.task_to(&goal).map_err(EpisodeError::from)?;
    Ok((controller.planner().clone(), task))
}

fn load_average() -> Option<[f64; 3]> {
    let text = std::fs::read_to_string("/proc/loadavg").ok()?;
    let mut it = text.split_whitespace().map(|w| w.parse::<f64>().ok());
    Some([it.next()??, it.next()??, it.next()??])
}

/// Runs of each converged least-effort plan (at least; a few ms each), so that the
/// median holds up on a loaded machine.
pub const EFFORT_RUNS: usize = 25;

/// The growth exponents of the structured iteration over all sizes and of the dense
/// one over the sizes it ran at.
fn exponents(sizes: &[SizeResult]) -> (Option<f64>, Option<f64>) {
    let structured = growth_exponent(
        &sizes
            .iter()
            .map(|s| (s.samples as f64, s.structured))
            .collect::<Vec<_>>(),
    );
    let dense = growth_exponent(
        &sizes
            .iter()
            .filter_map(|s| s.dense.map(|d| (s.samples as f64, d)))
            .collect::<Vec<_>>(),
    );
    (structured, dense)
}

/// The re-plan step's timing on each of [`REPLAN_SCENES`], by name.
type ReplanRows = Vec<(&'static str, ReplanTiming)>;

/// The controller step with one moving obstacle (`cross`) and with a converged re-plan
/// every sample ([`REPLAN_SCENES`]), for [`run`].
fn measure_moving(
    settings: &BenchSettings,
    progress: &mut dyn FnMut(&str),
) -> Result<(Timing, ReplanRows), BenchError> {
    progress("controller step with one moving obstacle (cross, N = 600, r = 1)");
    let moving_step = measure_moving_steps(&built_in("cross")?, settings.step_runs)?;
    let mut replan_step = Vec::new();
    for name in REPLAN_SCENES {
        progress(&format!(
            "controller step with a converged re-plan every sample ({name})"
        ));
        replan_step.push((
            name,
            measure_replan_steps(&built_in(name)?, settings.step_runs)?,
        ));
    }
    Ok((moving_step, replan_step))
}

/// Runs every measurement; `progress` hears one line per phase.
pub fn run(settings: &BenchSettings, progress: &mut dyn FnMut(&str)) -> Result<Report, BenchError> {
    settings.validate()?;
    let load_start = load_average();
    let sizes = measure_sizes(settings, progress)?;
    let (structured_exponent, dense_exponent) = exponents(&sizes);

    progress("one learning iteration against the number of obstacles");
    let obstacles = measure_obstacles(settings)?;

    progress("controller and engine steps (fig1c, N = 600, r = 1)");
    let fig1c_default = clear_objective(&built_in("fig1c")?);
    let paper = paper_schedule(&fig1c_default);
    let (step, engine_step, engine_step_one_substep) = measure_steps(&paper, settings.step_runs)?;

    let (moving_step, replan_step) = measure_moving(settings, progress)?;

    progress("holding still while a new motion is planned (fig1c, N = 600)");
    let hold_step = measure_hold(&paper, settings.step_runs)?;

    progress("converged fig1c plan before motion");
    let converged = measure_converged(&fig1c_default, settings.loop_runs)?;

    let mut converged_plans = Vec::new();
    for (name, _) in REFERENCE_EFFORT {
        progress(&format!("converged least-effort plan: {name}"));
        converged_plans.push(measure_effort(&built_in(name)?, settings.loop_runs)?);
    }
    progress("converged least-effort plan within torque limits: fig1c-50%");
    converged_plans.push(measure_effort(
        &crate::scenario::presets::fig1c_limited()?,
        settings.loop_runs,
    )?);

    let mut loops = Vec::new();
    for (name, _) in BUILT_IN {
        progress(&format!("closed loop: {name}"));
        loops.push(measure_loop(name, settings.loop_runs)?);
    }
    progress("global route search (fig1c)");
    let route = measure_route(settings.step_runs.min(9))?;
    let mut chain_steps = Vec::new();
    for s in chain_scenes()? {
        progress(&format!(
            "n-link controller step: {} ({} links)",
            s.arm.name,
            s.arm.chain.n()
        ));
        chain_steps.push(chain::measure_chain_steps(&s, settings.step_runs)?);
    }
    progress("n-link planner: three_link with fig1c's ball");
    let chain_planner = chain::measure_chain_planner(&three_link_ball()?, 3)?;
    Ok(Report {
        route,
        chain_steps,
        chain_planner,
        settings: settings.clone(),
        sizes,
        structured_exponent,
        dense_exponent,
        obstacles,
        step_samples: paper.samples,
        step,
        moving_step,
        replan_step,
        hold_step,
        engine_step,
        engine_substeps: paper.engine_substeps,
        engine_step_one_substep,
        converged,
        converged_plans,
        loops,
        load: [load_start, load_average()],
        processors: std::thread::available_parallelism().map_or(1, |n| n.get()),
        optimized: !cfg!(debug_assertions),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_settings_name_the_setting() {
        let mut s = BenchSettings {
            sizes: vec![1],
            ..BenchSettings::default()
        };
        assert!(s.validate().unwrap_err().to_string().starts_with("sizes:"));
        s.sizes = vec![600];
        s.duration = 0.0;
        assert!(s
            .validate()
            .unwrap_err()
            .to_string()
            .starts_with("duration:"));
    }
}
