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
//!   ([`DensePlanner`]: `G`, `H`, `Φ`, `(ΦG)†` and `Ξ` as full nalgebra matrices, the
//!   same cost and step) is timed on copies of the structured run's states at evenly
//!   spaced iterations, and its update is compared with the structured one (the
//!   *agreement* column: largest difference of `ν_N` after the iteration, relative to
//!   the largest entry, see [`SizeResult::agreement`]). Dense sizes whose `G` and `Ξ`
//!   would need more than the memory budget are skipped, and the table says so. The
//!   structured timings of all sizes are taken in three rounds, so that a burst of load
//!   on a shared machine touches every size alike.
//! * **Growth exponents** `k` of `time ∝ N^k`, least squares on `ln t` against `ln N`.
//! * **Obstacles**: one structured iteration at `N = 600` with 1, 10, 30, 100, 300 and
//!   1000 obstacles ([`fig1c_with_obstacles`]: the extra ones clear of the arm, so only
//!   the culling grows; above [`crate::geometry::clearance::BVH_MIN_OBSTACLES`] it runs
//!   through a bounding-volume hierarchy).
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
//! * **Closed loop**: the real-time factor (simulated time / wall time of
//!   [`crate::sim::episode::run`], set-up included) of every built-in scenario with the
//!   paper's schedule (`r = 1`, no iterations before motion) and with the default
//!   settings (`r = 1` after up to 5000 iterations before motion).
//!
//! The dense matrices live in [`DensePlanner`] only: nothing on the controller's path
//! uses them.

use crate::control::controller::REPLAN_ITERATIONS_PER_SAMPLE;
use crate::geometry::clearance::ArmClearance;
use crate::model::task::Task;
use crate::plan::planner::Planner;
use crate::plan::route::{RouteGrid, RouteSettings, Waypoint};
use crate::plan::DensePlanner;
use crate::report::output::json::{extend, to_text};
use crate::report::stats::{growth_exponent, median, quantile};
use crate::scenario::presets::{
    built_in, clear_objective, fig1c, fig1c_with_obstacles, paper_schedule,
};
use crate::scenario::{Scenario, ScenarioError, BUILT_IN};
use crate::sim::episode::{self, EpisodeError};
use serde_json::{json, Value};
use std::fmt::Write;
use std::time::Instant;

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
}

/// Obstacle counts at which one iteration is timed ([`fig1c_with_obstacles`]).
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
    /// ([`fig1c_with_obstacles`]): `(count, s)`.
    pub obstacles: Vec<(usize, f64)>,
    /// Horizon of the controller-step timing (count).
    pub step_samples: usize,
    /// One controller step (`r = 1`, no iterations before motion).
    pub step: Timing,
    /// One controller step with one moving obstacle: the built-in `cross` (default
    /// schedule, `r = 1`, the plan converged before motion), the measurement of the
    /// ball (planner and filter) included.
    pub moving_step: Timing,
    /// One sample that holds the arm still while a new motion is planned (its start
    /// moved, [`REPLAN_ITERATIONS_PER_SAMPLE`] iterations, the hold command).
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
    /// The cells' Lipschitz bound over half a cell ([`RouteGrid::resolution_m`]), in m.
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

/// Times the route search from `fig1c`'s start to its target, `runs` times per grid of
/// [`ROUTE_GRIDS`].
fn measure_route(runs: usize) -> Result<Vec<RouteTiming>, BenchError> {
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

/// The planner of a scenario as [`crate::sim::episode::run`] builds it (set up, not iterated),
/// and the task it plans for.
pub fn planner_for(s: &Scenario) -> Result<(Planner, Task), BenchError> {
    let (controller, _, goal) = episode::build_controller(s)?;
    let task = s
        .task_to(&goal)
        .map_err(|e| BenchError::Episode(EpisodeError::Setup(e.to_string())))?;
    Ok((controller.planner().clone(), task))
}

fn load_average() -> Option<[f64; 3]> {
    let text = std::fs::read_to_string("/proc/loadavg").ok()?;
    let mut it = text.split_whitespace().map(|w| w.parse::<f64>().ok());
    Some([it.next()??, it.next()??, it.next()??])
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
fn measure_sizes(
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
fn measure_steps(scenario: &Scenario, runs: usize) -> Result<(Timing, Timing, Timing), BenchError> {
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
fn measure_moving_steps(scenario: &Scenario, runs: usize) -> Result<Timing, BenchError> {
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
            let t = Instant::now();
            controller.observe(t_j, 0.0, &states);
            let cmd = controller.step(j, &q, &qd);
            times.push(t.elapsed().as_secs_f64());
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
fn measure_hold(scenario: &Scenario, runs: usize) -> Result<Timing, BenchError> {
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
            return Err(BenchError::Episode(EpisodeError::Setup(
                "no new motion from half-way along fig1c".into(),
            )));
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
fn measure_converged(scenario: &Scenario, runs: usize) -> Result<ConvergedPlan, BenchError> {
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

/// Runs of each converged least-effort plan (at least; a few ms each), so that the
/// median holds up on a loaded machine.
pub const EFFORT_RUNS: usize = 25;

/// The planner's set-up ([`episode::planner_from`]: Gram matrix, `ν_R*`, step size,
/// the objective's working memory) plus its iterations until the KKT test passes (at
/// most `pre_iterations_max`), `runs` times (at least [`EFFORT_RUNS`]): the median wall
/// time, and the plan. The scene's geometry and the task are built before the clock
/// starts, as the controller builds them once per run.
fn measure_effort(scenario: &Scenario, runs: usize) -> Result<EffortPlan, BenchError> {
    let mut s = scenario.clone();
    s.objective = crate::plan::cost::Objective::Effort;
    let (_, task) = planner_for(&s)?;
    let estimate = s.estimate();
    let clearance = s
        .clearance_at(&estimate, 0.0)
        .map_err(|e| BenchError::Episode(EpisodeError::Setup(e.to_string())))?;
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

/// Runs every measurement; `progress` hears one line per phase.
pub fn run(settings: &BenchSettings, progress: &mut dyn FnMut(&str)) -> Result<Report, BenchError> {
    settings.validate()?;
    let load_start = load_average();
    let sizes = measure_sizes(settings, progress)?;
    let structured_exponent = growth_exponent(
        &sizes
            .iter()
            .map(|s| (s.samples as f64, s.structured))
            .collect::<Vec<_>>(),
    );
    let dense_exponent = growth_exponent(
        &sizes
            .iter()
            .filter_map(|s| s.dense.map(|d| (s.samples as f64, d)))
            .collect::<Vec<_>>(),
    );

    progress("one learning iteration against the number of obstacles");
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
    let obstacles: Vec<(usize, f64)> = OBSTACLE_COUNTS
        .iter()
        .zip(&pooled)
        .map(|(&count, t)| (count, median(t)))
        .collect();

    progress("controller and engine steps (fig1c, N = 600, r = 1)");
    let fig1c_default = clear_objective(&built_in("fig1c")?);
    let paper = paper_schedule(&fig1c_default);
    let (step, engine_step, engine_step_one_substep) = measure_steps(&paper, settings.step_runs)?;

    progress("controller step with one moving obstacle (cross, N = 600, r = 1)");
    let moving_step = measure_moving_steps(&built_in("cross")?, settings.step_runs)?;

    progress("holding still while a new motion is planned (fig1c, N = 600)");
    let hold_step = measure_hold(&paper, settings.step_runs)?;

    progress("converged fig1c plan before motion");
    let converged = measure_converged(&fig1c_default, settings.loop_runs)?;

    let mut converged_plans = Vec::new();
    for (name, _) in REFERENCE_EFFORT {
        progress(&format!("converged least-effort plan: {name}"));
        converged_plans.push(measure_effort(&built_in(name)?, settings.loop_runs)?);
    }

    let mut loops = Vec::new();
    for (name, _) in BUILT_IN {
        progress(&format!("closed loop: {name}"));
        let default = built_in(name)?;
        let paper = paper_schedule(&default);
        let mut paper_walls = Vec::new();
        let mut default_walls = Vec::new();
        let mut pre = 0;
        for _ in 0..settings.loop_runs {
            let t = Instant::now();
            episode::run(&paper)?;
            paper_walls.push(t.elapsed().as_secs_f64());
            let t = Instant::now();
            let e = episode::run(&default)?;
            default_walls.push(t.elapsed().as_secs_f64());
            pre = e.pre_iterations;
        }
        loops.push(LoopResult {
            scenario: name.to_string(),
            simulated: default.duration,
            paper_wall: median(&paper_walls),
            default_wall: median(&default_walls),
            default_pre_iterations: pre,
        });
    }
    progress("global route search (fig1c)");
    let route = measure_route(settings.step_runs.min(9))?;
    Ok(Report {
        route,
        settings: settings.clone(),
        sizes,
        structured_exponent,
        dense_exponent,
        obstacles,
        step_samples: paper.samples,
        step,
        moving_step,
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

fn mib(bytes: usize) -> String {
    let m = bytes as f64 / (1u64 << 20) as f64;
    if m >= 1024.0 {
        format!("{:.1} GiB", m / 1024.0)
    } else {
        format!("{m:.0} MiB")
    }
}

fn us(s: f64) -> String {
    format!("{:.1}", s * 1e6)
}

fn load_text(l: &Option<[f64; 3]>) -> String {
    l.map_or("unknown".into(), |[a, b, c]| {
        format!("{a:.2} {b:.2} {c:.2}")
    })
}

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
pub fn render_table(r: &Report) -> String {
    let mut out = String::new();
    render_header(&mut out, r);
    render_iterations(&mut out, r);
    render_steps(&mut out, r);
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
        "controller step, N = {}, r = 1, no iterations before motion ({} steps): median {} µs, p99 {} µs, max {} µs",
        r.step_samples,
        r.step.count,
        us(r.step.median),
        us(r.step.p99),
        us(r.step.max)
    );
    let _ = writeln!(
        out,
        "controller step with one moving obstacle (cross, N = {}, r = 1, plan converged before motion, {} steps): median {} µs, p99 {} µs, max {} µs",
        r.step_samples,
        r.moving_step.count,
        us(r.moving_step.median),
        us(r.moving_step.p99),
        us(r.moving_step.max)
    );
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
        "holding still while a new motion is planned ({REPLAN_ITERATIONS_PER_SAMPLE} iterations per sample, {} samples): median {} µs, p99 {} µs, max {} µs",
        r.hold_step.count,
        us(r.hold_step.median),
        us(r.hold_step.p99),
        us(r.hold_step.max)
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
        let reference = REFERENCE_EFFORT
            .iter()
            .find(|(n, _)| *n == e.scenario)
            .map(|(_, v)| *v);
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

fn timing_json(t: &Timing) -> Value {
    json!({
        "median_s": t.median,
        "p99_s": t.p99,
        "max_s": t.max,
        "count": t.count,
    })
}

/// The same numbers as [`render_table`], as JSON (SI units in every key's name).
pub fn render_json(r: &Report) -> String {
    let sizes: Vec<Value> = r
        .sizes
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
        .collect();
    let loops: Vec<Value> = r
        .loops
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
        .collect();
    let obstacles: Vec<Value> = r
        .obstacles
        .iter()
        .map(|(k, t)| json!({ "count": k, "iteration_median_s": t }))
        .collect();
    let mut step = timing_json(&r.step);
    extend(&mut step, json!({ "samples": r.step_samples }));
    let mut engine = timing_json(&r.engine_step);
    extend(&mut engine, json!({ "substeps": r.engine_substeps }));
    let mut engine_one = timing_json(&r.engine_step_one_substep);
    extend(&mut engine_one, json!({ "substeps": 1 }));
    let converged_plans: Vec<Value> = r
        .converged_plans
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
        .collect();
    let route: Vec<Value> = r
        .route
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
        .collect();
    let mut hold = timing_json(&r.hold_step);
    extend(
        &mut hold,
        json!({ "iterations": REPLAN_ITERATIONS_PER_SAMPLE }),
    );
    to_text(&json!({
        "geometry": "fig1c",
        "duration_s": r.settings.duration,
        "dense_budget_bytes": r.settings.dense_budget,
        "iteration": sizes,
        "structured_growth_exponent": r.structured_exponent,
        "dense_growth_exponent": r.dense_exponent,
        "obstacles": obstacles,
        "controller_step": step,
        "moving_controller_step": timing_json(&r.moving_step),
        "engine_step": engine,
        "engine_step_one_substep": engine_one,
        "hold_step": hold,
        "converged_plan": {
            "wall_s": r.converged.wall,
            "set_up_s": r.converged.set_up,
            "iterations": r.converged.iterations,
            "stall_update_m": STALL_UPDATE,
            "stall_cost_m2": STALL_COST,
        },
        "converged_plans": converged_plans,
        "closed_loop": loops,
        "route_search": route,
        "load_average_start": r.load[0],
        "load_average_end": r.load[1],
        "processors": r.processors,
        "optimized": r.optimized,
    }))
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
