"""The n-link model of `trajred dynamics` against Pinocchio (issue 19).

Held-out 3-, 4- and 5-link planar chains (links drawn from a seeded generator, never
used elsewhere), at random states, with gravity on and off: M (CRBA), b (RNEA at zero
acceleration, no gravity), g (generalized gravity) and the analytic q̈ (ABA) printed by
``trajred dynamics --scenario FILE --state q1..qn,dq1..dqn --torque t1..tn --json``
equal Pinocchio's to 1e-9 relative, as ‖Δ‖ / max(‖ref‖, 1) (AGREEMENTS, point 10); so do
the built-ins ``three_link`` and ``elbow``, their chain read from the file
``trajred show`` prints. The engine's one-step q̈ is checked beside it, to 0.1 relative.

The chain in Pinocchio: a revolute joint about z per link, the first at the base,
joint i+1 at (l_i, 0, 0) in link i's frame; each link's centre of mass at (com_i, 0, 0)
with the mass and the inertia about z given (the inertias about x and y do not enter a
planar motion). Skips, saying why, without Pinocchio (``pip install pin``) or the binary.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio", reason="Pinocchio is not installed (pip install pin)")

TOLERANCE = 1e-9


def random_chain(rng: np.random.Generator, n: int) -> dict:
    links = []
    for _ in range(n):
        length = rng.uniform(0.3, 1.2)
        links.append(
            {
                "length_m": length,
                "com_m": rng.uniform(0.0, length),
                "mass_kg": rng.uniform(0.2, 2.0),
                "inertia_kgm2": rng.uniform(0.01, 0.2),
            }
        )
    return {"base_m": [rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5)], "links": links}


def toml_of(chain: dict, q0) -> str:
    lines = [f"[robot]\nbase_m = [{chain['base_m'][0]!r}, {chain['base_m'][1]!r}]"]
    lines.append(f"[start]\nq_rad = [{', '.join(repr(float(x)) for x in q0)}]")
    for link in chain["links"]:
        lines.append("[[robot.links]]")
        lines.extend(f"{k} = {v!r}" for k, v in link.items())
    return "\n".join(lines) + "\n"


def pinocchio_model(chain: dict, g: float):
    model = pin.Model()
    parent = 0
    placement = pin.SE3(np.eye(3), np.array([chain["base_m"][0], chain["base_m"][1], 0.0]))
    for i, link in enumerate(chain["links"]):
        joint = model.addJoint(parent, pin.JointModelRZ(), placement, f"joint{i + 1}")
        inertia = np.diag([link["inertia_kgm2"]] * 3)
        model.appendBodyToJoint(
            joint,
            pin.Inertia(link["mass_kg"], np.array([link["com_m"], 0.0, 0.0]), inertia),
            pin.SE3.Identity(),
        )
        parent = joint
        placement = pin.SE3(np.eye(3), np.array([link["length_m"], 0.0, 0.0]))
    model.gravity.linear = np.array([0.0, -g, 0.0])
    return model


def reference(chain: dict, g: float, q, v, tau) -> dict:
    model = pinocchio_model(chain, g)
    data = model.createData()
    m = pin.crba(model, data, q).copy()
    m = np.triu(m) + np.triu(m, 1).T
    still = pinocchio_model(chain, 0.0)
    b = pin.rnea(still, still.createData(), q, v, np.zeros_like(q))
    gravity = pin.computeGeneralizedGravity(model, model.createData(), q)
    qdd = pin.aba(model, model.createData(), q, v, tau)
    return {"M_kgm2": m, "b_nm": b, "g_nm": gravity, "qdd_analytic_radps2": qdd}


def relative(a, ref) -> float:
    a, ref = np.asarray(a, dtype=float), np.asarray(ref, dtype=float)
    return float(np.linalg.norm(a - ref) / max(np.linalg.norm(ref), 1.0))


def csv_of(x) -> str:
    return ",".join(repr(float(v)) for v in x)


def check_states(cli, path: Path, chain: dict, rng: np.random.Generator, states: int, worst: dict, what: str) -> None:
    """``states`` random states of ``chain`` (the file ``path``) with gravity on and off:
    the analytic terms to ``TOLERANCE``; the largest errors go into ``worst``."""
    n = len(chain["links"])
    for g in (9.81, 0.0):
        for _ in range(states):
            q = rng.uniform(-np.pi, np.pi, n)
            v = rng.uniform(-3.0, 3.0, n)
            tau = rng.uniform(-10.0, 10.0, n)
            args = ["dynamics", "--json", "--scenario", str(path), "--gravity", repr(g),
                    "--state", f"{csv_of(q)},{csv_of(v)}", "--torque", csv_of(tau)]
            got = json.loads(cli.run(args, ok=[0]).stdout)
            assert got["links"] == n
            ref = reference(chain, g, q, v, tau)
            for key, value in ref.items():
                e = relative(got[key], value)
                worst[key] = max(worst[key], e)
                assert e <= TOLERANCE, f"{what}, g = {g}, {key}: {e:.3e}"
            # The engine's one-step q̈ has its own, looser bound: O(dt |q̇|).
            worst["qdd_engine_radps2"] = max(
                worst["qdd_engine_radps2"], relative(got["qdd_engine_radps2"], ref["qdd_analytic_radps2"])
            )


def no_errors() -> dict:
    return {k: 0.0 for k in ["M_kgm2", "b_nm", "g_nm", "qdd_analytic_radps2", "qdd_engine_radps2"]}


@pytest.mark.parametrize("n", [3, 4, 5])
def test_the_chain_model_equals_pinocchio(cli, tmp_path: Path, n: int) -> None:
    rng = np.random.default_rng(1900 + n)
    worst = no_errors()
    for robot in range(3):
        chain = random_chain(rng, n)
        path = tmp_path / f"chain{n}_{robot}.toml"
        path.write_text(toml_of(chain, [0.4, 0.9] + [0.3] * (n - 2)))
        check_states(cli, path, chain, rng, 4, worst, f"n = {n}")
    print(f"n = {n}: max relative error vs Pinocchio " + ", ".join(f"{k} {v:.1e}" for k, v in worst.items()))
    assert worst["qdd_engine_radps2"] < 0.1


@pytest.mark.parametrize("name", ["three_link", "elbow"])
def test_the_built_in_chains_equal_pinocchio(cli, tmp_path: Path, name: str) -> None:
    # The built-ins as `trajred show` prints them; Pinocchio's chain is built from the
    # links the scenario file states (parsed here, not taken from trajred's output).
    import tomllib

    text = cli.run(["show", name], ok=[0]).stdout
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    raw = tomllib.loads(text)
    keys = ["length_m", "com_m", "mass_kg", "inertia_kgm2"]
    chain = {
        "base_m": raw.get("robot", {}).get("base_m", [0.0, 0.0]),
        "links": [{k: link[k] for k in keys} for link in raw["robot"]["links"]],
    }
    worst = no_errors()
    check_states(cli, path, chain, np.random.default_rng(1919), 3, worst, name)
    assert worst["qdd_engine_radps2"] < 0.1
