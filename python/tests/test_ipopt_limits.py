"""trajred's least-effort plans against the independent CasADi/IPOPT oracle (issue 17).

The oracle (``python/oracles/least_effort.py``) shares no code with trajred: it reads the
scenario TOML and takes trajred's plan only as IPOPT's warm start. The module skips,
saying why, when casadi is not importable.

fig1c with torque limits at 50 % of its unlimited plan's peaks has no plan at its own
T = 0.6 s: IPOPT's phase-1 problem finds that the least peak max_i |Γᵢ|/limitᵢ any plan
(in the warm start's homotopy class) reaches is 1.08, i.e. no plan keeps both joints
below 54 % of those peaks. So the "plan keeps the limits" check runs those limits over
0.7 s, and the 0.6 s run must be blocked by `torque limit` with IPOPT's shortest
horizon (docs/limits.md).
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import pytest

pytest.importorskip("casadi", reason="casadi is not importable (pip install casadi): the IPOPT oracle tests skip")

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "oracles"))
import least_effort as le  # noqa: E402

REFERENCE = json.loads((Path(le.__file__).parent / "limited_reference.json").read_text())
# Far enough from the shortest horizon (0.624 s) that a plan kept a little inside the
# limits (AGREEMENTS 5) stays within 1 % of the exact optimum: at 0.7 s a 1 % torque
# margin cost 0.43 % of effort, at 0.65 s 1.55 %; trajred's 0.25 % costs 0.10 % at 0.7 s
# (docs/limits.md).
FEASIBLE_T_S = 0.7


def reference_row(name: str, fraction: float) -> dict:
    row = next(r for r in REFERENCE["rows"] if r["scenario"] == name)
    return next(e for e in row["limited"] if e["fraction"] == fraction and "duration_s" not in e)


def with_limits(text: str, limits, duration: float) -> str:
    text = le.scenario_toml_with_limits(text, limits)
    return re.sub(r"(?m)^duration_s = [0-9.]+", f"duration_s = {duration!r}", text, count=1)


def run(cli, tmp_path: Path, text: str) -> dict:
    f = tmp_path / "fig1c.toml"
    f.write_text(text)
    cli.run(["run", "--out", str(tmp_path / "out"), str(f)], ok=[0])
    return json.loads((tmp_path / "out" / "summary.json").read_text())["scenarios"][0]


@pytest.fixture(scope="module")
def fig1c(cli, tmp_path_factory):
    """fig1c's TOML, trajred's unlimited plan (warm start) and IPOPT's unlimited optimum."""
    text = cli.run(["show", "fig1c", "--full"], ok=[0]).stdout
    tmp = tmp_path_factory.mktemp("fig1c")
    summary = run(cli, tmp, text)
    warm = le.path_from_csv(str(tmp / "out" / summary["csv"]), summary["dt_s"])
    sc = le.parse_scenario(text, "fig1c")
    return text, sc, warm, summary, le.solve(sc, warm, mx=True)


@pytest.fixture(scope="module")
def half(fig1c):
    """Limits at 50 % of IPOPT's unlimited peaks, and IPOPT's phase-1 solve at 0.6 s."""
    _, sc, _, _, free = fig1c
    limits = [0.5 * p for p in free.peak_torque]
    return limits, le.feasible(sc.with_limits(torque=limits), free.path, mx=True)


@pytest.fixture(scope="module")
def half_optimum(fig1c, half):
    """IPOPT's least-effort plan within those limits over FEASIBLE_T_S."""
    _, sc, _, _, _ = fig1c
    limits, ph = half
    opt = le.solve(sc.with_limits(torque=limits).with_duration(FEASIBLE_T_S), ph.path, mx=True)
    assert opt.success, opt.status
    return opt


def test_oracle_reproduces_fig1c_unlimited(fig1c) -> None:
    _, sc, _, summary, free = fig1c
    assert free.success, free.status
    assert abs(free.effort - 8.47) <= 0.01 * 8.47, free.effort
    assert abs(free.effort - summary["plan_effort_m2ps3"]) <= 0.01 * free.effort
    assert free.min_clearance >= sc.margin - 1e-6


def test_half_peaks_have_no_plan_at_0_6_s(half) -> None:
    _, ph = half
    assert ph.slack > 0.05, f"least peak ratio {1 + ph.slack}"
    assert reference_row("fig1c", 0.5)["feasible"] is False


def test_reference_shortest_horizon_holds(fig1c, half) -> None:
    """Feasible at the table's shortest horizon, not 1 ms shorter (warm-started from the
    least-peak plan at 0.6 s, which slowed to that horizon nearly keeps the limits)."""
    _, sc, _, _, _ = fig1c
    limits, ph = half
    least = reference_row("fig1c", 0.5)["least_duration_s"]
    limited = sc.with_limits(torque=limits)
    assert le.feasible(limited.with_duration(least), ph.path, mx=True).slack <= le.FEASIBLE_TOL
    assert le.feasible(limited.with_duration(least - sc.dt), ph.path, mx=True).slack > le.FEASIBLE_TOL


def test_trajred_plans_within_half_peaks(cli, tmp_path, fig1c, half, half_optimum) -> None:
    text, _, _, _, _ = fig1c
    limits, opt = half[0], half_optimum
    s = run(cli, tmp_path, with_limits(text, limits, FEASIBLE_T_S))
    assert s["blocked"] is None, s["blocked"]
    for link, limit in zip(s["link_torques"], limits):
        assert link["plan_peak_torque_nm"] <= limit, (link, limit)
        assert link["saturated_steps"] == 0, link
    assert s["contact_steps"] == 0
    assert abs(s["plan_effort_m2ps3"] - opt.effort) <= 0.01 * opt.effort, (s["plan_effort_m2ps3"], opt.effort)


def test_trajred_blocks_half_peaks_at_0_6_s(cli, tmp_path, fig1c, half) -> None:
    text, _, _, _, _ = fig1c
    limits, _ = half
    s = run(cli, tmp_path, with_limits(text, limits, 0.6))
    assert s["blocked"] is not None and s["blocked"]["reason"] == "torque limit", s["blocked"]
    least = reference_row("fig1c", 0.5)["least_duration_s"]
    assert s["blocked"]["least_duration_s"] is not None, s["blocked"]
    assert abs(s["blocked"]["least_duration_s"] - least) <= 0.002 + 1e-9, (s["blocked"], least)
