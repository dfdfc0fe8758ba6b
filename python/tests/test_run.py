"""`run(Scenario.builtin(name))` equals the binary's outputs for every built-in."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

import trajred
from trajred import Scenario

NAMES = Scenario.builtins()


@pytest.fixture(scope="module")
def built_in_run(cli, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("builtin")
    cli.run(["--out", str(out)], ok=[0])
    return out


def bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


@pytest.mark.parametrize("name", NAMES)
def test_run_equals_cli(name: str, built_in_run: Path) -> None:
    r = trajred.run(Scenario.builtin(name))
    entry = {e["name"]: e for e in json.loads((built_in_run / "summary.json").read_text())["scenarios"]}[name]
    assert r.outcome == entry["outcome"]
    assert r.summary == entry
    text = (built_in_run / f"{name}.csv").read_text()
    assert r.csv == text, "the CSV text differs from the binary's file"
    rows = list(csv.reader(text.splitlines()))
    header, body = rows[0], rows[1:]
    assert list(r.samples) == header
    for k, column in enumerate(header):
        expected = np.array([float(row[k]) for row in body])
        got = r.samples[column]
        assert got.dtype == np.float64 and got.shape == (len(body),)
        assert np.array_equal(bits(got), bits(expected)), f"{name}: column {column} differs"


def test_builtin_names() -> None:
    assert NAMES[:2] == ["free", "fig1a"] and "fig1c" in NAMES
    s = Scenario.builtin("fig1c")
    assert s.name == "fig1c" and s.file == "fig1c.toml" and s.samples == 600
    assert Scenario.from_toml(s.to_toml()).name == "fig1c"


def test_stress_changes_the_run_as_the_flag_does(cli, tmp_path: Path) -> None:
    s = Scenario.builtin("fig1d")
    path = tmp_path / "fig1d.toml"
    path.write_text(s.to_toml())
    cli.run(["run", str(path), "--mass-scale", "1.2", "--q-noise", "0.0001", "--hold", "0.1", "--out", str(tmp_path)], ok=[0, 1])
    r = trajred.run(Scenario.from_file(path), mass_scale=1.2, q_noise=0.0001, hold=0.1)
    assert r.csv == (tmp_path / "fig1d.csv").read_text()
    assert r.summary == json.loads((tmp_path / "summary.json").read_text())["scenarios"][0]


def test_pickle_round_trip() -> None:
    import pickle

    s = Scenario.builtin("orbit")
    t = pickle.loads(pickle.dumps(s))
    assert (t.name, t.file, t.to_toml()) == (s.name, s.file, s.to_toml())


def test_plan_is_the_plan_the_run_starts_from() -> None:
    s = Scenario.builtin("fig1c")
    p = trajred.plan(s)
    n = s.samples
    assert p.nu.shape == (n, 2) and p.positions.shape == (n + 1, 2) and p.velocities.shape == (n + 1, 2)
    r = trajred.run(s)
    assert p.effort == r.summary["plan_effort_m2ps3"]
    assert p.iterations == r.summary["pre_iterations"]
    assert p.blocked is None and p.converged
    assert p.clearance >= 0.0099
    assert np.allclose(p.positions[0], r.summary["start_m"], atol=1e-12)
    assert np.allclose(p.positions[-1], r.summary["target_m"], atol=1e-9)
    # The effort is h·Σ|ν|².
    assert abs(p.effort - s.dt_s * float(np.sum(p.nu**2))) <= 1e-12 * p.effort


def test_plan_of_a_blocked_target() -> None:
    p = trajred.plan(Scenario.builtin("fig1f"))
    assert p.blocked is not None and p.blocked[0] == "target in obstacle"
