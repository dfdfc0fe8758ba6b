"""`dynamics` equals `trajred dynamics --json --state ... --torque ...`."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import trajred
from trajred import Scenario

STATES = [
    ((0.7853981633974483, 1.5707963267948966), (0.0, 0.0), (0.0, 0.0)),
    ((0.3, -1.1), (2.5, -0.75), (1.25, -0.5)),
    ((-2.9, 0.01), (-7.0, 11.0), (-30.0, 12.5)),
]


def csv_of(x) -> str:
    return ",".join(repr(float(v)) for v in x)


@pytest.mark.parametrize("q,dq,tau", STATES)
def test_dynamics_equals_cli(cli, q, dq, tau) -> None:
    p = cli.run(["dynamics", "--json", "--state", f"{csv_of(q)},{csv_of(dq)}", "--torque", csv_of(tau)], ok=[0])
    d = trajred.dynamics(Scenario.builtin("free"), q, dq, tau)
    assert d.json == p.stdout
    ref = json.loads(p.stdout)
    assert np.array_equal(d.M, np.array(ref["M_kgm2"]))
    assert np.array_equal(d.b, np.array(ref["b_nm"]))
    assert np.array_equal(d.g, np.array(ref["g_nm"]))
    assert np.array_equal(d.qdd_analytic, np.array(ref["qdd_analytic_radps2"]))
    assert np.array_equal(d.qdd_engine, np.array(ref["qdd_engine_radps2"]))
    assert np.array_equal(d.qdd_scheme, np.array(ref["qdd_scheme_radps2"]))


def test_dynamics_with_a_scenario_file_and_gravity(cli, tmp_path: Path) -> None:
    path = tmp_path / "arm.toml"
    path.write_text(Scenario.builtin("fig1c").to_toml())
    p = cli.run(["dynamics", "--json", "--scenario", str(path), "--gravity", "9.81", "--state", "0.1,0.2,0.3,0.4", "--torque", "1,2"], ok=[0])
    d = trajred.dynamics(Scenario.from_file(path), [0.1, 0.2], np.array([0.3, 0.4]), (1, 2), gravity=9.81)
    assert d.json == p.stdout
    assert d.gravity_mps2 == 9.81 and d.M.shape == (2, 2)
    # M q̈ = τ − b − g, analytically.
    assert np.allclose(d.M @ d.qdd_analytic, np.array([1.0, 2.0]) - d.b - d.g, atol=1e-12)
