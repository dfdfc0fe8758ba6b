"""trajred from Python: trajectory redundancy on a Rapier-simulated planar arm.

The native module ``trajred._trajred`` (Rust, PyO3) does the work; this module shapes
its answers:

- :class:`Scenario` -- ``Scenario.builtin("fig1c")``, ``Scenario.from_file(path)``,
  ``Scenario.from_toml(text)``; bad input raises ``ValueError`` with the one-line
  message the ``trajred`` binary prints. A file of 3 to 6 ``[[robot.links]]`` is an
  n-link scenario (``Scenario.links``), read and run as ``trajred run`` does.
- :func:`run` -- one closed-loop run: :class:`RunResult` (``outcome``, ``summary``,
  ``samples``, ``csv``).
- :func:`plan` -- the plan learned before motion, without the closed loop.
- :func:`dynamics` -- M, b, g and q̈ at one state.
- :func:`fuzz`, :func:`sweep` -- the rows of ``fuzz.csv`` and ``sweep.csv``.
- :mod:`trajred.campaign` -- the same fuzz and sweep as Ray tasks.

The GIL is released while Rust runs; a panic inside Rust raises ``RuntimeError``.
Units are SI and named in every key (``_m``, ``_s``, ``_rad``, ...); see docs/python.md.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, Dict, Optional, Sequence, Tuple

import numpy as np

from . import _trajred
from ._rows import Rows, parse_rows
from ._trajred import Scenario

__version__: str = _trajred.__version__

__all__ = [
    "Dynamics",
    "Plan",
    "Rows",
    "RunResult",
    "Scenario",
    "dynamics",
    "fuzz",
    "fuzz_scene",
    "plan",
    "run",
    "sweep",
]


@dataclass(frozen=True)
class RunResult:
    """One closed-loop run.

    ``outcome``: ``reached``, ``blocked``, ``stopped`` or ``missed``. ``summary``: the
    run's ``summary.json`` entry (parsed from the crate's own JSON writer). ``samples``:
    one float64 array per column of ``NAME.csv`` (``t``, ``q1``, ... ``filter_dnu``,
    then ``o{i}_x``, ``o{i}_y``, ``o{i}_present`` per obstacle), equal to the CSV's
    values bit for bit (0/1 flags as 0.0/1.0). ``csv``: the CSV text itself.

    An n-link run (3 to 6 links) has the n-link CSV's columns (``t``, ``q1..qn``,
    ``dq1..dqn``, ``tau1..taun``, ``taun1..taunn``, ``x``, ``y``, ...) and summary
    (per-link arrays of length n: ``start_q_rad``, ``final_q_rad``, ``peak_torque_nm``,
    ...), as ``trajred run`` writes them.
    """

    outcome: str
    summary: Dict[str, Any]
    samples: Dict[str, np.ndarray]
    csv: str


@dataclass(frozen=True)
class Plan:
    """The plan learned before motion (what the closed loop starts from).

    ``nu``: the task-space input ν, shape (N, 2), m/s². ``positions`` and
    ``velocities``: the planned end-effector states z_ff(j), j = 0..N, shape (N+1, 2),
    m and m/s. ``effort``: h·Σ|ν|², m²/s³. ``clearance``: the smallest whole-arm
    clearance of the planned samples, m. ``iterations``: learning iterations before
    motion (every plan tried). ``converged``: the plan met the schedule's convergence
    test. ``goal``: where the arm comes to rest at T, m (the stop point when
    blocked). ``blocked``: ``None``, or ``(reason, message)``.
    """

    nu: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    effort: float
    clearance: float
    iterations: int
    converged: bool
    goal: np.ndarray
    blocked: Optional[Tuple[str, str]]


@dataclass(frozen=True)
class Dynamics:
    """The arm's model at one state, as ``trajred dynamics --json --state ...``.

    ``M`` (n, n) kg·m²; ``b``, ``g`` N·m; ``qdd_analytic`` = M⁻¹(τ − b − g),
    ``qdd_engine`` (the engine's q̈ over one step of ``dt_s``) and ``qdd_scheme`` (the
    integrator's prediction of it; ``None`` for more than two links), rad/s², one
    entry per link. ``json``: the binary's JSON text.
    """

    M: np.ndarray
    b: np.ndarray
    g: np.ndarray
    qdd_analytic: np.ndarray
    qdd_engine: np.ndarray
    qdd_scheme: Optional[np.ndarray]
    gravity_mps2: float
    dt_s: float
    json: str


def run(scenario: Scenario, **stress: Any) -> RunResult:
    """Runs ``scenario`` in closed loop.

    ``stress``: the binary's stress flags as keywords -- ``paper`` (bool),
    ``mass_scale``, ``inertia_scale``, ``q_noise`` (rad), ``qd_noise`` (rad/s),
    ``torque_noise`` (N·m), ``no_filter`` (bool), ``hold`` (s).
    """
    r = _trajred.run(scenario, **stress)
    return RunResult(
        outcome=r["outcome"],
        summary=json.loads(r["summary_json"]),
        samples=r["samples"],
        csv=r["csv"],
    )


def plan(scenario: Scenario, **stress: Any) -> Plan:
    """The plan the closed loop would start from, without running it (``stress`` as
    for :func:`run`)."""
    return Plan(**_trajred.plan(scenario, **stress))


def dynamics(
    scenario: Scenario,
    q: Sequence[float],
    dq: Sequence[float],
    tau: Optional[Sequence[float]] = None,
    gravity: Optional[float] = None,
) -> Dynamics:
    """M, b, g and q̈ of ``scenario``'s arm at joint angles ``q`` (rad), speeds ``dq``
    (rad/s) and torques ``tau`` (N·m, default 0), one entry per link; ``gravity``
    (m/s², along −y) defaults to the scenario's."""
    n = scenario.links
    return Dynamics(**_trajred.dynamics(scenario, _joints(q, n), _joints(dq, n), _joints(tau, n), gravity))


def _joints(x: Optional[Sequence[float]], n: int) -> Optional[Tuple[float, ...]]:
    if x is None:
        return None
    v = tuple(float(a) for a in x)
    if len(v) != n:
        raise ValueError(f"the arm has {n} links: {len(v)} numbers given, {n} needed")
    return v


def fuzz(
    count: int = 200,
    seed: int = 0,
    *,
    threads: Optional[int] = None,
    progress: bool = True,
    frame: bool = False,
) -> Rows:
    """The rows of ``fuzz.csv`` of ``trajred fuzz --count COUNT --seed SEED``.

    Runs on ``threads`` workers (default: one per core). ``frame=True`` returns a
    pandas DataFrame (pandas must be installed).
    """
    rows = parse_rows(_trajred.fuzz(count, seed, threads, progress))
    return rows.to_frame() if frame else rows


def fuzz_scene(seed: int, index: int) -> str:
    """The TOML text of fuzz scene ``index`` (``trajred fuzz --show INDEX --seed
    SEED``); ``Scenario.from_toml`` reads it (or says why the fuzz rejected it)."""
    return _trajred.fuzz_scene(seed, index)


def sweep_spec(
    grid: Optional[Tuple[int, int]] = None,
    span: Optional[Tuple[float, float]] = None,
    radii: Optional[Sequence[float]] = None,
    seed: Optional[int] = None,
) -> Dict[str, Any]:
    """The sweep settings as the native module takes them (``None``: the default)."""
    return {
        "grid": None if grid is None else tuple(grid),
        "span": None if span is None else tuple(span),
        "radii": None if radii is None else [float(r) for r in radii],
        "seed": seed,
    }


def sweep(
    scenario: Optional[Scenario] = None,
    *,
    grid: Optional[Tuple[int, int]] = None,
    span: Optional[Tuple[float, float]] = None,
    radii: Optional[Sequence[float]] = None,
    seed: Optional[int] = None,
    threads: Optional[int] = None,
    progress: bool = True,
    frame: bool = False,
    **stress: Any,
) -> Rows:
    """The rows of ``sweep.csv`` of ``trajred sweep``: a ball placed on a ``grid``
    (columns, rows; default 41 x 21) over ``span`` (along, across the path, m; default
    0.45 x 0.30) for each of ``radii`` (m; default [0.05]) around ``scenario``'s path
    (default: the built-in ``free``). ``seed``: the runs' noise seed (0). ``stress`` as
    for :func:`run`; ``hold`` defaults to 0.5 s, 5 s with ``paper=True``."""
    base = scenario if scenario is not None else Scenario.builtin("free")
    spec = sweep_spec(grid, span, radii, seed)
    text = _trajred.sweep(base, spec, None, threads, progress, **stress)
    rows = parse_rows(text)
    return rows.to_frame() if frame else rows
