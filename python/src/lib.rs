//! `trajred._trajred`: the native half of the `trajred` Python package (PyO3).
//!
//! Every call into the `trajred` crate is in this file, so a move inside the crate is
//! fixed here alone. The Python half (`trajred/__init__.py`, `trajred/campaign.py`)
//! shapes what this returns into result types, rows and DataFrames.
//!
//! Rules that hold for every function here:
//! - the GIL is released while Rust runs ([`detached`]), so Python threads run beside it;
//! - bad input raises `ValueError` with the one-line message the `trajred` binary
//!   prints after `trajred: error: ` (the binary adds ` (see `trajred help`)` to flag
//!   errors; the messages here name the same flags);
//! - a panic inside Rust raises `RuntimeError` with the panic's message on one line;
//! - every text returned (CSV, JSON) comes from the crate's own writers, so it equals
//!   the file the binary writes byte for byte.

use numpy::ndarray::Array2;
use numpy::IntoPyArray;
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

use trajred::model::chain::{Chain, JointMatrix, JointVector};
use trajred::report::dynamics::{self as dynamics_report, DynamicsError};
use trajred::report::fuzz::{self as fuzzing, FuzzSettings};
use trajred::report::output;
use trajred::report::sweep::{
    self as sweeping, Overrides, StressKind, StressValue, SweepSettings, STRESS_OPTIONS,
};
use trajred::run as episode;
use trajred::scenario::{
    ChainRun, ChainScenario, Scenario as Core, BUILT_IN, CHAIN_BUILT_IN, NEEDS_TWO_LINKS,
};

/// Runs `f` with the GIL released; a panic becomes `RuntimeError` with one line.
fn detached<T: Send>(py: Python<'_>, f: impl FnOnce() -> PyResult<T> + Send) -> PyResult<T> {
    py.detach(|| catch_unwind(AssertUnwindSafe(f)))
        .unwrap_or_else(|payload| {
            let text = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "a panic without a message".to_string());
            let line: Vec<&str> = text.split_whitespace().collect();
            Err(PyRuntimeError::new_err(format!(
                "trajred panicked: {}",
                line.join(" ")
            )))
        })
}

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Runs `f` on a rayon pool of `threads` workers (`None`: rayon's global pool, one
/// worker per core).
fn in_pool<T: Send>(threads: Option<usize>, f: impl FnOnce() -> T + Send) -> PyResult<T> {
    match threads {
        None => Ok(f()),
        Some(0) => Err(PyValueError::new_err(
            "threads: 0 is not a whole number of threads ≥ 1",
        )),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map(|pool| pool.install(f))
            .map_err(|e| PyRuntimeError::new_err(format!("cannot start {n} threads: {e}"))),
    }
}

/// The arm a scenario file describes: two links (the whole pipeline) or 3 to 6 (the
/// n-link runs of issue 19), read as `trajred run` reads them.
#[derive(Clone)]
enum Kind {
    Two(Box<Core>),
    Chain(Box<ChainRun>),
}

/// A validated scenario and the text it was read from.
///
/// The crate has no writer of scenario files, so `to_toml()` returns the source text
/// (built-ins: the text `trajred show NAME` prints).
#[pyclass(module = "trajred", name = "Scenario", frozen)]
#[derive(Clone)]
struct Scenario {
    kind: Kind,
    /// The name errors give the file: the path, `NAME.toml` or `<string>`.
    file: String,
    text: String,
}

impl Scenario {
    /// Reads `text` as `trajred run` does: a file whose arm has more than two links is
    /// an n-link scenario, any other a two-link one (with the two-link reader's errors).
    fn parse(file: &str, text: &str) -> PyResult<Self> {
        let chain = ChainScenario::from_toml(file, text).is_ok_and(|a| a.chain.n() > 2);
        let kind = if chain {
            Kind::Chain(Box::new(
                ChainRun::from_toml(file, text).map_err(value_error)?,
            ))
        } else {
            Kind::Two(Box::new(Core::from_toml(file, text).map_err(value_error)?))
        };
        Ok(Self {
            kind,
            file: file.to_string(),
            text: text.to_string(),
        })
    }

    /// The two-link scenario, or `ValueError` naming `what` for an n-link one (what the
    /// n-link pipeline does not do yet, as the binary refuses it).
    fn two(&self, what: &str) -> PyResult<&Core> {
        match &self.kind {
            Kind::Two(core) => Ok(core),
            Kind::Chain(c) => Err(PyValueError::new_err(format!(
                "{}: {what} of arms with more than two links ({} here) {NEEDS_TWO_LINKS}",
                self.file,
                c.arm.chain.n()
            ))),
        }
    }

    /// `(name, description, T in s, h in s, N, links)`.
    fn facts(&self) -> (&str, &str, f64, f64, usize, usize) {
        match &self.kind {
            Kind::Two(s) => (&s.name, &s.description, s.duration, s.dt, s.samples, 2),
            Kind::Chain(s) => (
                &s.arm.name,
                &s.description,
                s.duration,
                s.arm.dt,
                s.samples,
                s.arm.chain.n(),
            ),
        }
    }
}

#[pymethods]
impl Scenario {
    /// The built-in scenario `name` (`Scenario.builtins()` lists the two-link ones,
    /// `Scenario.chain_builtins()` those of more links).
    #[staticmethod]
    fn builtin(name: &str) -> PyResult<Self> {
        let all = || BUILT_IN.iter().chain(CHAIN_BUILT_IN.iter());
        let (n, text) = all().find(|(n, _)| *n == name).ok_or_else(|| {
            let names: Vec<&str> = all().map(|(n, _)| *n).collect();
            PyValueError::new_err(format!(
                "no built-in scenario `{name}`; the built-ins: {}",
                names.join(", ")
            ))
        })?;
        Self::parse(&format!("{n}.toml"), text)
    }

    /// The names of the built-in scenarios, in `trajred list`'s order.
    #[staticmethod]
    fn builtins() -> Vec<&'static str> {
        BUILT_IN.iter().map(|(n, _)| *n).collect()
    }

    /// The names of the built-in scenarios of more than two links (`trajred list`'s
    /// last ones).
    #[staticmethod]
    fn chain_builtins() -> Vec<&'static str> {
        CHAIN_BUILT_IN.iter().map(|(n, _)| *n).collect()
    }

    /// The scenario file at `path`; errors name it as given, as `trajred run` does.
    #[staticmethod]
    fn from_file(path: PathBuf) -> PyResult<Self> {
        let f = path.to_string_lossy().into_owned();
        let text = Core::read_text(&f).map_err(PyValueError::new_err)?;
        Self::parse(&f, &text)
    }

    /// A scenario from TOML text; errors name the file `<string>`.
    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<Self> {
        Self::parse("<string>", text)
    }

    /// Rebuilds a pickled scenario.
    #[staticmethod]
    fn _restore(file: &str, text: &str) -> PyResult<Self> {
        Self::parse(file, text)
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (String, String))> {
        let me = slf.get();
        Ok((
            slf.get_type().getattr("_restore")?,
            (me.file.clone(), me.text.clone()),
        ))
    }

    /// The TOML text the scenario was read from.
    fn to_toml(&self) -> String {
        self.text.clone()
    }

    /// The scenario's name (it names the output files).
    #[getter]
    fn name(&self) -> String {
        self.facts().0.to_string()
    }

    /// One line on what the scenario shows.
    #[getter]
    fn description(&self) -> String {
        self.facts().1.to_string()
    }

    /// The name errors give the file (a path, `NAME.toml` or `<string>`).
    #[getter]
    fn file(&self) -> String {
        self.file.clone()
    }

    /// `T`, in s.
    #[getter]
    fn duration_s(&self) -> f64 {
        self.facts().2
    }

    /// The control sample `h`, in s.
    #[getter]
    fn dt_s(&self) -> f64 {
        self.facts().3
    }

    /// `N = T/h`.
    #[getter]
    fn samples(&self) -> usize {
        self.facts().4
    }

    /// The arm's links `n` (count): 2, or 3 to 6.
    #[getter]
    fn links(&self) -> usize {
        self.facts().5
    }

    fn __repr__(&self) -> String {
        format!("Scenario(name={:?}, file={:?})", self.facts().0, self.file)
    }
}

/// The stress keywords ([`STRESS_OPTIONS`]: `paper`, `mass_scale`, `inertia_scale`,
/// `q_noise`, `qd_noise`, `torque_noise`, `no_filter`, `hold`), set as the binary's
/// stress flags set them ([`Overrides::set`]).
fn overrides(stress: Option<&Bound<'_, PyDict>>) -> PyResult<Overrides> {
    let mut o = Overrides::default();
    let Some(stress) = stress else {
        return Ok(o);
    };
    for (key, value) in stress.iter() {
        let key: String = key.extract()?;
        let kind = STRESS_OPTIONS
            .iter()
            .find(|(name, _)| *name == key)
            .map(|(_, kind)| *kind)
            .ok_or_else(|| {
                let names: Vec<&str> = STRESS_OPTIONS.iter().map(|(n, _)| *n).collect();
                PyTypeError::new_err(format!(
                    "unknown stress keyword `{key}`; the keywords: {}",
                    names.join(", ")
                ))
            })?;
        let v =
            match kind {
                StressKind::Number => {
                    StressValue::Number(value.extract::<Option<f64>>().map_err(|_| {
                        PyTypeError::new_err(format!("{key}: a number (or None), got {value}"))
                    })?)
                }
                StressKind::Flag => StressValue::Flag(value.extract::<bool>().map_err(|_| {
                    PyTypeError::new_err(format!("{key}: True or False, got {value}"))
                })?),
            };
        o.set(&key, v);
    }
    Ok(o)
}

/// `scenario` with the stress applied (errors as `trajred run FILE --FLAG`'s); `what`
/// names the call for an n-link scenario, which it does not take.
fn stressed(scenario: &Scenario, stress: Option<&Bound<'_, PyDict>>, what: &str) -> PyResult<Core> {
    let mut s = scenario.two(what)?.clone();
    overrides(stress)?
        .apply(&mut s)
        .map_err(|e| PyValueError::new_err(format!("{}: {e}", scenario.file)))?;
    Ok(s)
}

/// The columns of a per-scenario CSV text, each parsed with Rust's exact `f64` parse
/// (the writer prints shortest round-trip decimals, so the values are the run's, bit for
/// bit).
fn columns(csv: &str) -> Result<Vec<(String, Vec<f64>)>, String> {
    let mut lines = csv.lines();
    let header = lines.next().ok_or("the CSV has no header")?;
    let mut cols: Vec<(String, Vec<f64>)> = header
        .split(',')
        .map(|h| (h.to_string(), Vec::new()))
        .collect();
    for (k, line) in lines.enumerate() {
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != cols.len() {
            return Err(format!("CSV row {k} has {} fields", fields.len()));
        }
        for (field, (name, col)) in fields.iter().zip(cols.iter_mut()) {
            col.push(
                field
                    .parse::<f64>()
                    .map_err(|_| format!("CSV row {k}, {name}: `{field}` is not a number"))?,
            );
        }
    }
    Ok(cols)
}

/// One closed-loop run: `{"outcome", "summary_json", "csv", "samples"}`; `summary_json`
/// is the run's `summary.json` entry, `csv` its `NAME.csv`, `samples` one array a
/// column.
#[pyfunction]
#[pyo3(signature = (scenario, **stress))]
fn run<'py>(
    py: Python<'py>,
    scenario: &Scenario,
    stress: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    if let Kind::Chain(c) = &scenario.kind {
        let s = chain_stressed(c, stress)?;
        return samples_dict(py, detached(py, || run_chain(&s))?);
    }
    let s = stressed(scenario, stress, "runs")?;
    let done = detached(py, || {
        let e =
            episode::run(&s).map_err(|e| PyRuntimeError::new_err(format!("{}: {e}", s.name)))?;
        let csv_name = format!("{}.csv", s.name);
        let summary = output::json::to_text(&output::json::episode(&e, &csv_name));
        let csv = output::csv::render(&e);
        let cols = columns(&csv).map_err(PyRuntimeError::new_err)?;
        Ok((e.outcome.name(), summary, csv, cols))
    })?;
    samples_dict(py, done)
}

/// A run's outcome, its `summary.json` entry, its CSV text and the CSV's columns.
type RunText = (&'static str, String, String, Vec<(String, Vec<f64>)>);

/// `(outcome, summary.json entry, CSV text, the CSV's columns)` of a run as the dict
/// [`run`] returns.
fn samples_dict<'py>(
    py: Python<'py>,
    (outcome, summary, csv, cols): RunText,
) -> PyResult<Bound<'py, PyDict>> {
    let samples = PyDict::new(py);
    for (name, values) in cols {
        samples.set_item(name, values.into_pyarray(py))?;
    }
    let out = PyDict::new(py);
    out.set_item("outcome", outcome)?;
    out.set_item("summary_json", summary)?;
    out.set_item("csv", csv)?;
    out.set_item("samples", samples)?;
    Ok(out)
}

/// The n-link scenario `c` with the stress applied: `mass_scale`, `inertia_scale` and
/// `no_filter` act, as `trajred run`'s flags do for n-link files; any other keyword set is refused
/// as the binary refuses its flag.
fn chain_stressed(c: &ChainRun, stress: Option<&Bound<'_, PyDict>>) -> PyResult<ChainRun> {
    let o = overrides(stress)?;
    let given = [
        ("paper", o.paper),
        ("q_noise", o.q_noise.is_some()),
        ("qd_noise", o.qd_noise.is_some()),
        ("torque_noise", o.torque_noise.is_some()),
        ("hold", o.hold.is_some()),
    ];
    if let Some((key, _)) = given.iter().find(|(_, g)| *g) {
        return Err(PyValueError::new_err(format!(
            "{key}: runs of arms with more than two links {NEEDS_TWO_LINKS}"
        )));
    }
    let mut s = c.clone();
    if let Some(on) = o.filter {
        s.controller.safety.enabled = on;
    }
    for (key, x, slot) in [
        ("mass_scale", o.mass_scale, &mut s.mass_scale),
        ("inertia_scale", o.inertia_scale, &mut s.inertia_scale),
    ] {
        match x {
            Some(x) if !(x.is_finite() && x > 0.0) => {
                return Err(PyValueError::new_err(format!("{key}: must be > 0")))
            }
            Some(x) => *slot = x,
            None => {}
        }
    }
    Ok(s)
}

/// One n-link run: its outcome, its `summary.json` entry, its CSV and the CSV's
/// columns (the crate's own writers, as `trajred run` writes them).
fn run_chain(s: &ChainRun) -> PyResult<RunText> {
    let e = episode::run_chain(s)
        .map_err(|e| PyRuntimeError::new_err(format!("{}: {e}", s.arm.name)))?;
    let csv_name = format!("{}.csv", s.arm.name);
    let summary = output::json::to_text(&output::chain::episode(&e, &csv_name));
    let csv = output::chain::csv(&e);
    let cols = columns(&csv).map_err(PyRuntimeError::new_err)?;
    Ok((e.outcome.name(), summary, csv, cols))
}

/// `rows` 2-vectors as an `(rows, 2)` array.
fn pairs(py: Python<'_>, v: Vec<[f64; 2]>) -> PyResult<Bound<'_, PyAny>> {
    let n = v.len();
    let flat: Vec<f64> = v.into_iter().flatten().collect();
    Array2::from_shape_vec((n, 2), flat)
        .map(|a| a.into_pyarray(py).into_any())
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// The plan learned before motion (what the closed loop starts from), without the
/// closed loop.
#[pyfunction]
#[pyo3(signature = (scenario, **stress))]
fn plan<'py>(
    py: Python<'py>,
    scenario: &Scenario,
    stress: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let s = stressed(scenario, stress, "plans")?;
    let out = detached(py, || {
        let p = episode::prepare(&s)
            .map_err(|e| PyRuntimeError::new_err(format!("{}: {e}", s.name)))?;
        let planner = p.controller.planner();
        let n = planner.model().samples();
        let nu: Vec<[f64; 2]> = (0..n).map(|j| planner.input(j).into()).collect();
        let states: Vec<_> = (0..=n).map(|j| planner.state(j)).collect();
        let blocked = p
            .blocked
            .as_ref()
            .map(|b| (b.reason.name(), b.describe(s.margin, &s.target)));
        Ok((
            nu,
            states.iter().map(|(x, _)| [x.x, x.y]).collect::<Vec<_>>(),
            states.iter().map(|(_, v)| [v.x, v.y]).collect::<Vec<_>>(),
            planner.effort(),
            episode::plan_clearance(planner),
            p.pre_iterations,
            planner.is_converged(p.controller.settings().convergence),
            [p.goal.x, p.goal.y],
            blocked,
        ))
    })?;
    let (nu, positions, velocities, effort, clearance, iterations, converged, goal, blocked) = out;
    let d = PyDict::new(py);
    d.set_item("nu", pairs(py, nu)?)?;
    d.set_item("positions", pairs(py, positions)?)?;
    d.set_item("velocities", pairs(py, velocities)?)?;
    d.set_item("effort", effort)?;
    d.set_item("clearance", clearance)?;
    d.set_item("iterations", iterations)?;
    d.set_item("converged", converged)?;
    d.set_item("goal", goal.to_vec().into_pyarray(py))?;
    d.set_item("blocked", blocked)?;
    Ok(d)
}

/// The two entries of `x`, the argument `name` of a two-link [`dynamics`].
fn pair(x: &[f64], name: &str) -> PyResult<nalgebra::Vector2<f64>> {
    match x {
        [a, b] => Ok(nalgebra::Vector2::new(*a, *b)),
        _ => Err(PyValueError::new_err(format!(
            "{name}: the arm has 2 links, {} numbers given",
            x.len()
        ))),
    }
}

/// `M`, `b`, `g`, analytic and engine `q̈` of one state, in the n-link sizes.
type Terms = (
    JointMatrix,
    JointVector,
    JointVector,
    JointVector,
    JointVector,
);

/// The terms of a two-link state in the n-link sizes (zeros past the second entry).
fn lifted(one: &dynamics_report::SingleState) -> Terms {
    let mut mass = JointMatrix::zeros();
    mass.fixed_view_mut::<2, 2>(0, 0)
        .copy_from(&one.mass_matrix);
    let lift = |x: &nalgebra::Vector2<f64>| Chain::joint_vector(x.as_slice());
    (
        mass,
        lift(&one.bias),
        lift(&one.gravity_torque),
        lift(&one.qdd_analytic),
        lift(&one.qdd_engine),
    )
}

/// M, b, g and q̈ at one state of the scenario's arm, as `trajred dynamics --json
/// --state q1..qn,dq1..dqn --torque t1..tn [--scenario FILE] [--gravity G]`; each
/// joint vector has one entry per link (an n-link arm has no `qdd_scheme`: `None`).
#[pyfunction]
#[pyo3(signature = (scenario, q, dq, tau=None, gravity=None))]
fn dynamics<'py>(
    py: Python<'py>,
    scenario: &Scenario,
    q: Vec<f64>,
    dq: Vec<f64>,
    tau: Option<Vec<f64>>,
    gravity: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let (.., dt, _, n) = scenario.facts();
    let g = gravity.unwrap_or(match &scenario.kind {
        Kind::Two(s) => s.gravity,
        Kind::Chain(s) => s.arm.gravity,
    });
    if !(g.is_finite() && g >= 0.0) {
        return Err(PyValueError::new_err(format!(
            "--gravity: needs a finite number ≥ 0 (m/s², acting along −y), got `{g}`"
        )));
    }
    let tau = tau.unwrap_or_else(|| vec![0.0; n]);
    let as_py = |e: DynamicsError| match e {
        DynamicsError::Setting { .. } => value_error(e),
        _ => PyRuntimeError::new_err(e.to_string()),
    };
    let d = PyDict::new(py);
    let v = |x: &[f64]| x[..n].to_vec().into_pyarray(py);
    let one: Terms = match &scenario.kind {
        Kind::Chain(s) => {
            let one = detached(py, || {
                dynamics_report::chain_state(&s.arm.chain, (&q, &dq, &tau), g, dt).map_err(as_py)
            })?;
            d.set_item("qdd_scheme", py.None())?;
            d.set_item("json", output::dynamics::json::chain_state(&one))?;
            (
                one.mass_matrix,
                one.bias,
                one.gravity_torque,
                one.qdd_analytic,
                one.qdd_engine,
            )
        }
        Kind::Two(s) => {
            let state = dynamics_report::State {
                q: pair(&q, "q")?,
                qd: pair(&dq, "dq")?,
                tau: pair(&tau, "tau")?,
            };
            let one = detached(py, || {
                dynamics_report::single_state(&s.robot, &state, g, s.dt).map_err(as_py)
            })?;
            d.set_item("qdd_scheme", v(one.qdd_scheme.as_slice()))?;
            d.set_item("json", output::dynamics::json::single_state(&one))?;
            lifted(&one)
        }
    };
    let (m, b, gt, qdd, qdd_engine) = one;
    let mass = Array2::from_shape_fn((n, n), |(i, j)| m[(i, j)]);
    d.set_item("M", mass.into_pyarray(py))?;
    d.set_item("b", v(b.as_slice()))?;
    d.set_item("g", v(gt.as_slice()))?;
    d.set_item("qdd_analytic", v(qdd.as_slice()))?;
    d.set_item("qdd_engine", v(qdd_engine.as_slice()))?;
    d.set_item("gravity_mps2", g)?;
    d.set_item("dt_s", dt)?;
    Ok(d)
}

/// `fuzz.csv` of scenes `0..count` of a fuzz seeded with `seed`, on `threads` workers.
#[pyfunction]
#[pyo3(signature = (count, seed, threads=None, progress=true))]
fn fuzz(
    py: Python<'_>,
    count: usize,
    seed: u64,
    threads: Option<usize>,
    progress: bool,
) -> PyResult<String> {
    let settings = FuzzSettings {
        count,
        seed,
        ..FuzzSettings::default()
    };
    settings.check().map_err(value_error)?;
    detached(py, || {
        let bar = progress.then(|| trajred::report::progress_bar(count as u64));
        let tick = |_: &fuzzing::FuzzRun| {
            if let Some(b) = &bar {
                b.inc(1);
            }
        };
        let runs = in_pool(threads, || fuzzing::run(&settings, &tick))?;
        if let Some(b) = &bar {
            b.finish_and_clear();
        }
        Ok(output::fuzz::csv(&runs))
    })
}

/// Checks a fuzz's count and seed; the error names the setting (`count`, `seed`), as
/// the keyword arguments do (the command line names its flag instead).
#[pyfunction]
fn fuzz_check(count: usize, seed: u64) -> PyResult<()> {
    FuzzSettings {
        count,
        seed,
        ..FuzzSettings::default()
    }
    .check()
    .map_err(value_error)
}

/// `fuzz.csv` (header and rows) of scenes `start..stop` of a fuzz seeded with `seed`,
/// one after the other on this thread: a chunk of a campaign.
#[pyfunction]
fn fuzz_range(py: Python<'_>, seed: u64, start: usize, stop: usize) -> PyResult<String> {
    FuzzSettings {
        count: stop.max(1),
        seed,
        ..FuzzSettings::default()
    }
    .check()
    .map_err(value_error)?;
    detached(py, || {
        let runs: Vec<_> = (start..stop).map(|i| fuzzing::run_scene(seed, i)).collect();
        Ok(output::fuzz::csv(&runs))
    })
}

/// The TOML text of scene `index` of a fuzz seeded with `seed` (`trajred fuzz --show`).
#[pyfunction]
fn fuzz_scene(seed: u64, index: usize) -> String {
    fuzzing::scene(seed, index).text
}

/// The sweep's settings from `spec` (`grid`, `span`, `radii`, `seed`, each optional,
/// defaults of [`SweepSettings`]) and the stress; the hold as the binary's sweep takes
/// it ([`SweepSettings::take_hold`]).
fn sweep_settings(
    spec: &Bound<'_, PyDict>,
    stress: Option<&Bound<'_, PyDict>>,
) -> PyResult<(SweepSettings, Overrides)> {
    let mut s = SweepSettings::default();
    for (key, value) in spec.iter() {
        let key: String = key.extract()?;
        if value.is_none() {
            continue;
        }
        let bad = |what: &str| PyTypeError::new_err(format!("{key}: {what}, got {value}"));
        match key.as_str() {
            "grid" => {
                (s.columns, s.rows) = value
                    .extract::<(usize, usize)>()
                    .map_err(|_| bad("(columns, rows), whole numbers"))?
            }
            "span" => {
                (s.along, s.across) = value
                    .extract::<(f64, f64)>()
                    .map_err(|_| bad("(along, across) in m"))?
            }
            "radii" => s.radii = value.extract().map_err(|_| bad("a list of radii in m"))?,
            "seed" => s.seed = value.extract().map_err(|_| bad("a whole number ≥ 0"))?,
            _ => {
                return Err(PyTypeError::new_err(format!(
                    "unknown sweep setting `{key}`; the settings: grid, span, radii, seed"
                )))
            }
        }
    }
    let mut o = overrides(stress)?;
    s.take_hold(&mut o);
    Ok((s, o))
}

/// The number of placements of a sweep with `spec`.
#[pyfunction]
#[pyo3(signature = (spec, **stress))]
fn sweep_size(spec: &Bound<'_, PyDict>, stress: Option<&Bound<'_, PyDict>>) -> PyResult<usize> {
    let (settings, _) = sweep_settings(spec, stress)?;
    settings.check().map_err(value_error)?;
    Ok(settings.len())
}

/// `sweep.csv` of a sweep over `scenario`: every placement on `threads` workers, or,
/// with `range = (start, stop)`, placements `start..stop` one after the other (a chunk
/// of a campaign).
#[pyfunction]
#[pyo3(signature = (scenario, spec, range=None, threads=None, progress=true, **stress))]
fn sweep(
    py: Python<'_>,
    scenario: &Scenario,
    spec: &Bound<'_, PyDict>,
    range: Option<(usize, usize)>,
    threads: Option<usize>,
    progress: bool,
    stress: Option<&Bound<'_, PyDict>>,
) -> PyResult<String> {
    let (settings, o) = sweep_settings(spec, stress)?;
    let base = sweeping::base(scenario.two("sweeps")?, &settings, &o).map_err(value_error)?;
    detached(py, || {
        let runs = match range {
            Some((start, stop)) => {
                let all = sweeping::placements(&base, &settings);
                let part = all.get(start..stop).ok_or_else(|| {
                    PyValueError::new_err(format!(
                        "range: {start}..{stop} is not within the {} placements",
                        all.len()
                    ))
                })?;
                part.iter()
                    .map(|p| sweeping::run_placement(&base, &settings, p))
                    .collect()
            }
            None => {
                let bar = progress.then(|| trajred::report::progress_bar(settings.len() as u64));
                let tick = |_: &sweeping::SweepRun| {
                    if let Some(b) = &bar {
                        b.inc(1);
                    }
                };
                let runs = in_pool(threads, || sweeping::run(&base, &settings, &tick))?;
                if let Some(b) = &bar {
                    b.finish_and_clear();
                }
                runs
            }
        };
        Ok(output::sweep::csv(&runs))
    })
}

/// Panics with `message`: the test of how a panic reaches Python.
#[pyfunction]
fn _panic(py: Python<'_>, message: String) -> PyResult<()> {
    detached(py, || panic!("{message}"))
}

/// The native module.
#[pymodule]
fn _trajred(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<Scenario>()?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(plan, m)?)?;
    m.add_function(wrap_pyfunction!(dynamics, m)?)?;
    m.add_function(wrap_pyfunction!(fuzz, m)?)?;
    m.add_function(wrap_pyfunction!(fuzz_check, m)?)?;
    m.add_function(wrap_pyfunction!(fuzz_range, m)?)?;
    m.add_function(wrap_pyfunction!(fuzz_scene, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_size, m)?)?;
    m.add_function(wrap_pyfunction!(_panic, m)?)?;
    Ok(())
}
