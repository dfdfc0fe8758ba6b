"""The Python binding for arms of 3 to 6 links (issue 19): ``Scenario`` reads an n-link
file as ``trajred run`` does, ``run`` returns the n-link CSV's columns and a summary with
per-link arrays of length n, equal to the binary's files bit for bit, and ``dynamics``
gives n × n and length-n answers equal to ``trajred dynamics --json``'s."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import trajred
from trajred import Scenario

CHAINS = Scenario.chain_builtins()


def test_the_chain_built_ins_are_known() -> None:
    assert CHAINS == ["three_link", "elbow"]
    s = Scenario.builtin("three_link")
    assert (s.name, s.file, s.links, s.samples) == ("three_link", "three_link.toml", 3, 600)
    assert Scenario.from_toml(s.to_toml()).links == 3
    assert Scenario.builtin("fig1c").links == 2
    assert "three_link" not in Scenario.builtins()


@pytest.mark.parametrize("name", CHAINS)
def test_an_n_link_run_equals_the_binary(cli, tmp_path: Path, name: str) -> None:
    s = Scenario.builtin(name)
    path = tmp_path / f"{name}.toml"
    path.write_text(s.to_toml())
    cli.run(["run", str(path), "--out", str(tmp_path)], ok=[0])
    r = trajred.run(s)
    assert r.outcome == "reached"
    assert r.csv == (tmp_path / f"{name}.csv").read_text()
    assert r.summary == json.loads((tmp_path / "summary.json").read_text())["scenarios"][0]
    n = s.links
    assert r.summary["links"] == n
    for key in ["start_q_rad", "final_q_rad", "peak_torque_nm", "peak_null_torque_nm", "posture_q_rad"]:
        assert len(r.summary[key]) == n, key
    assert len(r.summary["robot"]["links"]) == n
    rows = len(r.csv.splitlines()) - 1
    for prefix in ["q", "dq", "tau", "taun"]:
        for i in range(1, n + 1):
            column = r.samples[f"{prefix}{i}"]
            assert column.dtype == np.float64 and column.shape == (rows,)
        assert f"{prefix}{n + 1}" not in r.samples


def test_an_n_link_run_takes_the_model_scales_and_refuses_the_rest(cli, tmp_path: Path) -> None:
    s = Scenario.builtin("three_link")
    path = tmp_path / "three_link.toml"
    path.write_text(s.to_toml())
    cli.run(["run", str(path), "--mass-scale", "1.2", "--out", str(tmp_path)], ok=[0])
    r = trajred.run(s, mass_scale=1.2)
    assert r.csv == (tmp_path / "three_link.csv").read_text()
    assert r.summary["mass_scale"] == 1.2
    with pytest.raises(ValueError, match="q_noise: runs of arms with more than two links need n = 2"):
        trajred.run(s, q_noise=1e-4)
    with pytest.raises(ValueError, match="plans of arms with more than two links"):
        trajred.plan(s)


def test_n_link_dynamics_equal_the_binary(cli, tmp_path: Path) -> None:
    s = Scenario.builtin("elbow")
    path = tmp_path / "elbow.toml"
    path.write_text(s.to_toml())
    q, dq, tau = [0.3, 1.1, -0.4], [0.5, -0.7, 0.2], [1.0, 0.5, -0.2]
    d = trajred.dynamics(s, q, dq, tau, gravity=9.81)
    csv = lambda x: ",".join(repr(v) for v in x)
    text = cli.run(["dynamics", "--json", "--scenario", str(path), "--gravity", "9.81",
                    "--state", f"{csv(q)},{csv(dq)}", "--torque", csv(tau)], ok=[0]).stdout
    assert d.json == text
    want = json.loads(text)
    assert d.M.shape == (3, 3) and d.b.shape == (3,) and d.qdd_scheme is None
    assert np.array_equal(d.M, np.array(want["M_kgm2"]))
    for key, got in [("b_nm", d.b), ("g_nm", d.g), ("qdd_analytic_radps2", d.qdd_analytic),
                     ("qdd_engine_radps2", d.qdd_engine)]:
        assert np.array_equal(got, np.array(want[key])), key
    with pytest.raises(ValueError, match="the arm has 3 links"):
        trajred.dynamics(s, [0.1, 0.2], [0.0, 0.0])
