"""An independent CasADi/IPOPT oracle for trajred's least-effort plans, with limits.

This module re-states trajred's effort objective as a direct transcription and solves
it with IPOPT, so that trajred's planner can be checked against a general NLP solver
(issue 17). It shares no code with trajred: it reads the scenario TOML itself
(``tomllib``), and calls the ``trajred`` binary only to print a built-in's complete TOML
(``trajred show NAME --full``) and, optionally, to get a warm-start path (a
``trajred run`` CSV's planned samples, so that both solvers sit in the same homotopy
class; nothing else of the run enters the problem).

The problem, for a scenario with sample time ``h`` and ``N = T/h`` samples::

    min   E = h · Σ_{j<N} |ν(j)|²                                    (m²/s³)
    s.t.  x(j+1) = x(j) + h v(j) + h²/2 ν(j),  v(j+1) = v(j) + h ν(j)  (exact ZOH)
          x(0), v(0) = the start's tip position, 0
          x(w), v(w) = each via point's position and velocity at its sample w = t/h
          x(N), v(N) = the target, 0
          d_ik(x(j)) ≥ δ        j = 1..N, link i, obstacle k (whole-arm clearance)
          |l₁ − l₂| + 1 mm ≤ |x(j) − base| ≤ l₁ + l₂ − 1 mm    (trajred's reach margin)
    and, per link i, when the limits are given:
          |Γᵢ(j)| ≤ Lᵢ          j = 0..N (j = N: at rest at the target, Γ = g(q_T))
          |q̇ᵢ(j)| ≤ Vᵢ,  loᵢ ≤ qᵢ(j) ≤ hiᵢ    j = 1..N

``d_ik`` is the signed distance between link ``i``'s capsule (its axis, joint to next
joint or tip, and the link's ``radius_m``) and obstacle ``k`` (a ball; the built-ins
``fig1b``–``fig1e`` use nothing else), written as ``|c − p|² ≥ (δ + r_i + R)²`` with
``p`` the closest point of the axis to the ball's centre ``c``. The arm's pose at
``x(j)`` is the closed-form inverse kinematics on the start's elbow branch (the sign of
``sin q₂`` at the start). The torque is the operational-space controller's at the
sample instant, with the controller's model (the scenario's robot, masses and inertias
times ``[estimate]``'s scales)::

    Γ = M(q) q̈ + b(q, q̇) + g(q),   q̇ = J⁻¹ ẋ,   q̈ = J⁻¹ (ν − J̇ q̇)

with the two-link closed form of the paper's Table I arm (each link's centre of mass on
the link at ``com_m`` from its joint, inertia about it; ``q₂`` relative to link 1;
gravity along −y)::

    M₁₁ = I₁ + I₂ + m₁c₁² + m₂(l₁² + c₂² + 2 l₁c₂ cos q₂)
    M₁₂ = I₂ + m₂(c₂² + l₁c₂ cos q₂),   M₂₂ = I₂ + m₂c₂²
    b   = η (−(2 q̇₁q̇₂ + q̇₂²), q̇₁²),     η = m₂ l₁ c₂ sin q₂
    g   = G ((m₁c₁ + m₂l₁) cos q₁ + m₂c₂ cos(q₁+q₂), m₂c₂ cos(q₁+q₂))

``validate_dynamics`` checks it against Pinocchio's CRBA/RNEA.

**Feasibility and the shortest horizon.** Whether a horizon admits a plan within the
torque limits is decided by a phase-1 problem: ``min W·s + E/E_warm`` (``W = 10⁴``, an
exact penalty) over the same constraints with ``|Γᵢ(j)| ≤ Lᵢ (1 + s)``, ``s ≥ 0``, so that
``1 + s*`` is the least achievable peak of ``|Γᵢ|/Lᵢ`` when it exceeds 1, and the
horizon is feasible when ``s* = 0`` (to ``FEASIBLE_TOL``). (A pure ``min s`` stalls
where ``s`` reaches its bound: the objective is then flat.) It converges in tens of
iterations where IPOPT on the limited problem itself takes hundreds to report
``Infeasible_Problem_Detected``. ``least_duration`` bisects the sample count (1 ms at h = 1 ms) on that sign,
the targets' times scaled with the horizon, each solve warm-started from the nearest
feasible horizon's solution, time-scaled. IPOPT is a local solver: "infeasible" means
locally, from the warm start's homotopy class.

Command line (``python python/oracles/least_effort.py --help``)::

    least_effort.py solve fig1c --warm-run            # unlimited least effort
    least_effort.py solve fig1c --warm-run --torque-fraction 0.5
    least_effort.py validate-dynamics                 # against Pinocchio
    least_effort.py reference --out python/oracles/limited_reference.json
    least_effort.py table python/oracles/limited_reference.json   # docs/limits.md's table
    least_effort.py bench fig1c --warm-run --torque-fraction 0.5 --duration 0.65 --repeat 5

The binary is ``--trajred BIN`` or the environment's ``TRAJRED_BIN`` (default
``trajred`` on the ``PATH``).
"""

from __future__ import annotations

import argparse
import csv
import datetime
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

try:  # casadi is optional for the parsing and the dynamics (tests skip without it)
    import casadi as ca
except ImportError:  # pragma: no cover - reported by callers
    ca = None

#: The paper's Table I arm, as trajred's defaults: (length m, com m, mass kg, inertia kg·m²).
TABLE_I = ((1.93, 0.165, 0.31, 0.0141), (1.52, 0.19, 0.34, 0.0188))
#: trajred's default link capsule radius, m.
DEFAULT_RADIUS_M = 0.015
#: trajred keeps every planned tip this far inside the annulus of reach, m.
REACH_MARGIN_M = 1e-3
#: Phase-1 threshold: a horizon is feasible when the least peak torque ratio is ≤ 1 + this.
FEASIBLE_TOL = 1e-7
#: Phase-1 weight of the excess ratio s against the effort relative to the warm start's
#: (an exact penalty: s* = 0 whenever the limits' multipliers stay below it).
PHASE1_WEIGHT = 1e4


# --------------------------------------------------------------------------- scenario


@dataclass(frozen=True)
class Link:
    """One link: length, centre of mass from its joint (m), mass (kg), inertia (kg·m²),
    capsule radius (m) and its joint's optional limits (N·m, [rad, rad], rad/s)."""

    length: float
    com: float
    mass: float
    inertia: float
    radius: float = DEFAULT_RADIUS_M
    torque_limit: Optional[float] = None
    joint_limits: Optional[Tuple[float, float]] = None
    velocity_limit: Optional[float] = None


@dataclass(frozen=True)
class Ball:
    """A static ball obstacle: centre (m) and radius (m)."""

    center: Tuple[float, float]
    radius: float


@dataclass(frozen=True)
class Convex:
    """A static convex obstacle other than a ball: its core (the corners of a cuboid or
    a polygon, the two ends of a capsule's axis; absolute, m) grown by ``radius`` (m, a
    capsule's; 0 for cuboids and polygons)."""

    core: Tuple[Tuple[float, float], ...]
    radius: float


def convex_from(o: dict, c: Tuple[float, float]) -> Convex:
    """The core and radius of a cuboid, capsule or polygon entry centred at ``c``
    (trajred's keys: ``half_extents_m`` and ``angle_rad``; ``half_length_m``,
    ``radius_m`` and ``angle_rad``; ``vertices_m``, offsets from the centre)."""
    shape = o.get("shape")
    a = float(o.get("angle_rad", 0.0))
    ca_, sa = math.cos(a), math.sin(a)
    rot = lambda u, v: (c[0] + ca_ * u - sa * v, c[1] + sa * u + ca_ * v)
    if shape == "cuboid":
        hx, hy = (float(t) for t in o["half_extents_m"])
        return Convex(tuple(rot(u, v) for u, v in ((hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy))), 0.0)
    if shape == "capsule":
        hl = float(o["half_length_m"])
        return Convex((rot(-hl, 0.0), rot(hl, 0.0)), float(o["radius_m"]))
    if shape == "polygon":
        return Convex(tuple((c[0] + float(u), c[1] + float(v)) for u, v in o["vertices_m"]), 0.0)
    raise ValueError(f"shape {shape!r}: the oracle handles ball, cuboid, capsule and polygon")


@dataclass(frozen=True)
class Via:
    """A via point: sample time (s), position (m), velocity (m/s)."""

    time: float
    position: Tuple[float, float]
    velocity: Tuple[float, float]


@dataclass(frozen=True)
class Scenario:
    """What the transcription needs of a trajred scenario file (SI units)."""

    name: str
    duration: float
    dt: float
    gravity: float
    base: Tuple[float, float]
    links: Tuple[Link, Link]
    q0: Tuple[float, float]
    target: Tuple[float, float]
    vias: Tuple[Via, ...]
    balls: Tuple[Ball, ...]
    margin: float
    convex: Tuple[Convex, ...] = ()
    mass_scale: float = 1.0
    inertia_scale: float = 1.0

    @property
    def samples(self) -> int:
        """N = T/h."""
        return int(round(self.duration / self.dt))

    def start_tip(self) -> Tuple[float, float]:
        """Forward kinematics of the start pose, m."""
        return fk(self, self.q0)[1]

    def with_duration(self, duration: float) -> "Scenario":
        """The same task over another horizon, via points' times scaled with it
        (AGREEMENTS 6), rounded to whole samples."""
        k = duration / self.duration
        vias = tuple(
            replace(v, time=round(v.time * k / self.dt) * self.dt,
                    velocity=(v.velocity[0] / k, v.velocity[1] / k))
            for v in self.vias
        )
        return replace(self, duration=duration, vias=vias)

    def with_limits(self, torque: Optional[Sequence[Optional[float]]] = None,
                    joints: Optional[Sequence[Optional[Tuple[float, float]]]] = None,
                    speeds: Optional[Sequence[Optional[float]]] = None) -> "Scenario":
        """The scenario with these per-link limits (None keeps a link's own)."""
        links = []
        for i, link in enumerate(self.links):
            kw = {}
            if torque is not None and torque[i] is not None:
                kw["torque_limit"] = float(torque[i])
            if joints is not None and joints[i] is not None:
                kw["joint_limits"] = tuple(joints[i])
            if speeds is not None and speeds[i] is not None:
                kw["velocity_limit"] = float(speeds[i])
            links.append(replace(link, **kw))
        return replace(self, links=tuple(links))


def trajred_bin(explicit: Optional[str] = None) -> str:
    """The trajred binary: ``explicit``, else ``$TRAJRED_BIN``, else ``trajred``."""
    return explicit or os.environ.get("TRAJRED_BIN") or "trajred"


def scenario_text(name_or_path: str, binary: Optional[str] = None) -> str:
    """A scenario file's TOML: the file itself, or a built-in's ``show NAME --full``."""
    p = Path(name_or_path)
    if p.is_file():
        return p.read_text()
    out = subprocess.run([trajred_bin(binary), "show", name_or_path, "--full"],
                         capture_output=True, text=True, check=True)
    return out.stdout


def parse_scenario(text: str, name: str = "scenario") -> Scenario:
    """Reads the keys the transcription needs from a trajred scenario's TOML.

    Raises ``ValueError`` for what it does not support (moving obstacles, other shapes).
    """
    d = tomllib.loads(text)
    robot = d.get("robot", {})
    raw_links = robot.get("links", [{}, {}])
    if len(raw_links) != 2:
        raise ValueError("the oracle handles two-link arms only")
    links = []
    for (l, c, m, i), raw in zip(TABLE_I, raw_links):
        jl = raw.get("joint_limits_rad")
        links.append(Link(
            length=float(raw.get("length_m", l)), com=float(raw.get("com_m", c)),
            mass=float(raw.get("mass_kg", m)), inertia=float(raw.get("inertia_kgm2", i)),
            radius=float(raw.get("radius_m", DEFAULT_RADIUS_M)),
            torque_limit=raw.get("torque_limit_nm"),
            joint_limits=tuple(jl) if jl is not None else None,
            velocity_limit=raw.get("velocity_limit_radps"),
        ))
    est = d.get("estimate", {})
    ctrl = d.get("controller", {})
    if ctrl.get("objective", "effort") != "effort" or ctrl.get("preset", "default") != "default":
        print(f"note: {name} does not use the effort objective; the oracle solves it anyway",
              file=sys.stderr)
    sc = Scenario(
        name=d.get("name", name), duration=float(d.get("duration_s", 0.6)),
        dt=float(d.get("dt_s", 0.001)), gravity=float(d.get("gravity_mps2", 0.0)),
        base=tuple(robot.get("base_m", (0.0, 0.0))), links=tuple(links),
        q0=tuple(d.get("start", {}).get("q_rad", (math.pi / 4, math.pi / 2))),
        target=(0.0, 0.0), vias=(), balls=(),
        margin=float(ctrl.get("margin_m", 0.01)),
        mass_scale=float(est.get("mass_scale", 1.0)),
        inertia_scale=float(est.get("inertia_scale", 1.0)),
    )
    s = sc.start_tip()
    tgt = d["target"]
    if "position_m" in tgt:
        target = tuple(tgt["position_m"])
    else:
        off = tgt["offset_m"]
        target = (s[0] + off[0], s[1] + off[1])
    vias = tuple(Via(float(v["time_s"]), tuple(v["position_m"]),
                     tuple(v.get("velocity_mps", (0.0, 0.0)))) for v in d.get("via", []))
    balls, convex = [], []
    for k, o in enumerate(d.get("obstacles", [])):
        if o.get("shape") not in ("ball", "cuboid", "capsule", "polygon"):
            raise ValueError(f"obstacle {k}: shape {o.get('shape')!r}: the oracle handles "
                             "ball, cuboid, capsule and polygon")
        if o.get("motion", "static") != "static" or o.get("appear_s", 0) or "vanish_s" in o:
            raise ValueError(f"obstacle {k}: the oracle handles static obstacles only")
        if "center_m" in o:
            c = tuple(o["center_m"])
        else:
            # S + s·(T − S) + o·n, n the unit normal 90° left of the start–target path.
            dx, dy = target[0] - s[0], target[1] - s[1]
            n = math.hypot(dx, dy)
            f, off = float(o["path_fraction"]), float(o.get("path_offset_m", 0.0))
            c = (s[0] + f * dx - off * dy / n, s[1] + f * dy + off * dx / n)
        if o["shape"] == "ball":
            balls.append(Ball(c, float(o["radius_m"])))
        else:
            convex.append(convex_from(o, c))
    return replace(sc, target=target, vias=vias, balls=tuple(balls), convex=tuple(convex))


def load_scenario(name_or_path: str, binary: Optional[str] = None) -> Scenario:
    """A built-in's name or a scenario file, parsed."""
    return parse_scenario(scenario_text(name_or_path, binary), Path(name_or_path).stem)


def scenario_toml_with_limits(text: str, torque: Sequence[float]) -> str:
    """A complete scenario TOML (``show --full``'s or one with a ``[robot]`` table and
    no ``[[robot.links]]``) with two ``[[robot.links]]`` tables carrying torque limits
    (N·m), the other link keys left at their defaults. For tests and the reference."""
    if "\n[[robot.links]]" in text:
        raise ValueError("the scenario already has [[robot.links]] tables")
    links = "".join(f"\n[[robot.links]]\ntorque_limit_nm = {float(t)!r}\n" for t in torque)
    head, sep, rest = text.partition("\n[start]")
    if not sep:
        raise ValueError("no [start] table to put the links before")
    if "\n[robot]" not in head and not head.startswith("[robot]"):
        head += "\n[robot]\n"
    return head + links + sep + rest


# --------------------------------------------------------------------------- model


def fk(sc: Scenario, q: Sequence[float]):
    """Elbow and tip of the arm at joint angles ``q`` (rad), m."""
    (l1, l2) = (sc.links[0].length, sc.links[1].length)
    e = (sc.base[0] + l1 * math.cos(q[0]), sc.base[1] + l1 * math.sin(q[0]))
    t = (e[0] + l2 * math.cos(q[0] + q[1]), e[1] + l2 * math.sin(q[0] + q[1]))
    return e, t


def model_params(sc: Scenario):
    """The controller's model: (l₁, l₂, c₁, c₂, m₁, m₂, I₁, I₂) with ``[estimate]``'s scales."""
    a, b = sc.links
    ms, js = sc.mass_scale, sc.inertia_scale
    return (a.length, b.length, a.com, b.com, a.mass * ms, b.mass * ms,
            a.inertia * js, b.inertia * js)


def dynamics_terms(sc: Scenario, c1, s1, c12, s12, c2, s2, qd1, qd2, lib=None):
    """M, b, g of the Table I closed form from the joint angles' cosines and sines
    (``c1 = cos q₁``, ``c12 = cos(q₁+q₂)``, ``c2 = cos q₂`` …), as nested lists of ``lib``
    (numpy floats or casadi expressions)."""
    l1, l2, lc1, lc2, m1, m2, i1, i2 = model_params(sc)
    m11 = i1 + i2 + m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2)
    m12 = i2 + m2 * (lc2**2 + l1 * lc2 * c2)
    m22 = i2 + m2 * lc2**2
    eta = m2 * l1 * lc2 * s2
    b = (-eta * (2 * qd1 * qd2 + qd2 * qd2), eta * qd1 * qd1)
    G = sc.gravity
    g = (G * ((m1 * lc1 + m2 * l1) * c1 + m2 * lc2 * c12), G * m2 * lc2 * c12)
    return ((m11, m12), (m12, m22)), b, g


def dynamics_at(sc: Scenario, q, qd):
    """M (kg·m²), b, g (N·m) at a joint state, numerically (numpy)."""
    c1, s1 = math.cos(q[0]), math.sin(q[0])
    c12, s12 = math.cos(q[0] + q[1]), math.sin(q[0] + q[1])
    M, b, g = dynamics_terms(sc, c1, s1, c12, s12, math.cos(q[1]), math.sin(q[1]), qd[0], qd[1])
    return np.array(M, float), np.array(b, float), np.array(g, float)


def sample_map(sc: Scenario, x, v, nu, branch: float):
    """Per-sample quantities of a tip state (casadi SX, or floats through casadi):
    joint cosines/sines, elbow, q̇, Γ. Closed-form IK on ``branch`` (±1, sign of sin q₂).

    Returns a dict with ``elbow``, ``c2``, ``s2``, ``q2``, ``qd`` (2), ``tau`` (2), ``r2``.
    """
    l1, l2 = sc.links[0].length, sc.links[1].length
    rx, ry = x[0] - sc.base[0], x[1] - sc.base[1]
    r2 = rx * rx + ry * ry
    c2 = (r2 - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    # (the floor only keeps IPOPT's trial points out of reach finite: the reach rows
    # keep every accepted point 1 mm inside the annulus, where 1 − c₂² ≫ 1e-12)
    s2 = branch * ca.sqrt(ca.fmax(1 - c2 * c2, 1e-12))
    # elbow = base + l₁/|r|² ((l₁ + l₂c₂) r − l₂s₂ r⊥), r⊥ = (−r_y, r_x)
    k, a, bb = l1 / r2, l1 + l2 * c2, l2 * s2
    ex, ey = k * (a * rx + bb * ry), k * (a * ry - bb * rx)
    c1, s1 = ex / l1, ey / l1
    c12, s12 = (rx - ex) / l2, (ry - ey) / l2
    # J = [perp(tip − base), perp(tip − elbow)], perp(u) = (−u_y, u_x)
    j11, j12 = -ry, -(ry - ey)
    j21, j22 = rx, rx - ex
    det = j11 * j22 - j12 * j21  # = l₁ l₂ sin q₂
    qd1 = (j22 * v[0] - j12 * v[1]) / det
    qd2 = (-j21 * v[0] + j11 * v[1]) / det
    w12 = qd1 + qd2
    # J̇q̇ = −l₁(c₁, s₁) q̇₁² − l₂(c₁₂, s₁₂)(q̇₁ + q̇₂)²
    jdx = -ex * qd1 * qd1 - (rx - ex) * w12 * w12
    jdy = -ey * qd1 * qd1 - (ry - ey) * w12 * w12
    ax, ay = nu[0] - jdx, nu[1] - jdy
    qdd1 = (j22 * ax - j12 * ay) / det
    qdd2 = (-j21 * ax + j11 * ay) / det
    M, b, g = dynamics_terms(sc, c1, s1, c12, s12, c2, s2, qd1, qd2)
    tau = [M[i][0] * qdd1 + M[i][1] * qdd2 + b[i] + g[i] for i in range(2)]
    return {"elbow": (ex + sc.base[0], ey + sc.base[1]), "c1": c1, "s1": s1, "c2": c2,
            "s2": s2, "qd": (qd1, qd2), "tau": tau, "r2": r2}


def validate_dynamics(sc: Scenario, states: int = 5, seed: int = 1) -> Dict[str, float]:
    """Largest relative error ‖Δ‖/max(‖ref‖, 1) of M, b, g (Table I closed form)
    against Pinocchio (CRBA, RNEA, generalized gravity) at random states, and of the
    transcription's Γ (through the tip state) against Pinocchio's RNEA."""
    import pinocchio as pin

    l1, l2, lc1, lc2, m1, m2, i1, i2 = model_params(sc)
    model = pin.Model()
    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3(np.eye(3), np.array([*sc.base, 0.0])), "q1")
    model.appendBodyToJoint(j1, pin.Inertia(m1, np.array([lc1, 0, 0]), np.diag([i1, i1, i1])),
                            pin.SE3.Identity())
    j2 = model.addJoint(j1, pin.JointModelRZ(), pin.SE3(np.eye(3), np.array([l1, 0, 0])), "q2")
    model.appendBodyToJoint(j2, pin.Inertia(m2, np.array([lc2, 0, 0]), np.diag([i2, i2, i2])),
                            pin.SE3.Identity())
    model.gravity.linear = np.array([0.0, -sc.gravity, 0.0])
    tip_id = model.addFrame(pin.Frame("tip", j2, 0, pin.SE3(np.eye(3), np.array([l2, 0, 0])),
                                      pin.FrameType.OP_FRAME))
    data = model.createData()
    rng = np.random.default_rng(seed)
    rel = lambda a, r: float(np.linalg.norm(a - r) / max(np.linalg.norm(r), 1.0))
    worst = {"M": 0.0, "b": 0.0, "g": 0.0, "tau": 0.0}
    branch = 1.0
    for _ in range(states):
        q = np.array([rng.uniform(-math.pi, math.pi), rng.uniform(0.2, math.pi - 0.2)])
        qd = rng.uniform(-10, 10, 2)
        qdd = rng.uniform(-50, 50, 2)
        M, b, g = dynamics_at(sc, q, qd)
        Mp = pin.crba(model, data, q).copy()
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        gp = pin.computeGeneralizedGravity(model, data, q).copy()
        bp = pin.rnea(model, data, q, qd, np.zeros(2)).copy() - gp
        worst["M"] = max(worst["M"], rel(M, Mp))
        worst["b"] = max(worst["b"], rel(b, bp))
        worst["g"] = max(worst["g"], rel(g, gp))
        # Γ through the tip state: x, ẋ = J q̇, ν = J q̈ + J̇ q̇ from Pinocchio's frame
        # kinematics at the tip.
        pin.forwardKinematics(model, data, q, qd, qdd)
        pin.updateFramePlacements(model, data)
        x = data.oMf[tip_id].translation[:2]
        vel = pin.getFrameVelocity(model, data, tip_id, pin.LOCAL_WORLD_ALIGNED).linear[:2]
        acc = pin.getFrameClassicalAcceleration(model, data, tip_id, pin.LOCAL_WORLD_ALIGNED).linear[:2]
        got = sample_map(sc, [float(x[0]), float(x[1])], vel.tolist(), acc.tolist(), branch)
        tau = np.array([float(t) for t in got["tau"]])
        taup = pin.rnea(model, data, q, qd, qdd).copy()
        worst["tau"] = max(worst["tau"], rel(tau, taup))
    return worst


# --------------------------------------------------------------------------- warm start


@dataclass
class Path2:
    """A planned tip path: positions x (N+1, 2) m, velocities v (N+1, 2) m/s, inputs
    ν (N, 2) m/s² at sample time h (s)."""

    h: float
    x: np.ndarray
    v: np.ndarray
    nu: np.ndarray

    @property
    def samples(self) -> int:
        return len(self.nu)

    def resampled(self, samples: int) -> "Path2":
        """The same path in normalised time over ``samples`` samples of the same h:
        positions interpolated, velocities ×T/T', inputs ×(T/T')² (an initial guess)."""
        n0 = self.samples
        s0 = np.linspace(0.0, 1.0, n0 + 1)
        s1 = np.linspace(0.0, 1.0, samples + 1)
        k = n0 / samples
        x = np.column_stack([np.interp(s1, s0, self.x[:, i]) for i in range(2)])
        v = np.column_stack([np.interp(s1, s0, self.v[:, i]) for i in range(2)]) * k
        sm0 = (np.arange(n0) + 0.5) / n0
        sm1 = (np.arange(samples) + 0.5) / samples
        nu = np.column_stack([np.interp(sm1, sm0, self.nu[:, i]) for i in range(2)]) * k * k
        return Path2(self.h, x, v, nu)


def path_from_csv(path: str, h: float) -> Path2:
    """The planned samples of a trajred CSV (``x_plan, y_plan, vx_plan, vy_plan`` of rows
    j = 0..N); ν(j) = (v(j+1) − v(j))/h, exact for the plan's zero-order hold."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    x = np.array([[float(r["x_plan"]), float(r["y_plan"])] for r in rows])
    v = np.array([[float(r["vx_plan"]), float(r["vy_plan"])] for r in rows])
    return Path2(h, x, v, np.diff(v, axis=0) / h)


def run_trajred_for_warm_start(scenario_toml: str, name: str, binary: Optional[str] = None) -> Tuple[str, dict]:
    """Runs ``trajred run`` on a scenario's TOML in a scratch folder; returns the CSV
    text and the scenario's summary.json object."""
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / f"{name}.toml"
        f.write_text(scenario_toml)
        out = Path(tmp) / "out"
        subprocess.run([trajred_bin(binary), "run", "--out", str(out), str(f)],
                       capture_output=True, text=True, check=True)
        summary = json.loads((out / "summary.json").read_text())["scenarios"][0]
        return (out / summary["csv"]).read_text(), summary


def straight_path(sc: Scenario) -> Path2:
    """A minimum-jerk straight line from the start to the target (ignores via points and
    obstacles): a warm start only when no trajred path is at hand."""
    n, h = sc.samples, sc.dt
    s0, s1 = np.array(sc.start_tip()), np.array(sc.target)
    t = np.linspace(0.0, 1.0, n + 1)
    p = 10 * t**3 - 15 * t**4 + 6 * t**5
    dp = (30 * t**2 - 60 * t**3 + 30 * t**4) / sc.duration
    x = s0 + np.outer(p, s1 - s0)
    v = np.outer(dp, s1 - s0)
    return Path2(h, x, v, np.diff(v, axis=0) / h)


# --------------------------------------------------------------------------- transcription


@dataclass
class Solution:
    """One IPOPT solve: status, effort (m²/s³), the plan and what it does."""

    status: str
    success: bool
    effort: float
    path: Path2
    iterations: int
    solve_s: float
    peak_torque: List[float]
    min_clearance: float
    peak_speed: List[float]
    q_range: List[List[float]]
    slack: Optional[float] = None
    extra: Dict[str, float] = field(default_factory=dict)

    def summary(self) -> dict:
        """JSON-ready fields."""
        out = {"status": self.status, "success": self.success,
               "effort_m2ps3": self.effort, "iterations": self.iterations,
               "solve_s": self.solve_s, "peak_torque_nm": self.peak_torque,
               "min_clearance_m": self.min_clearance, "peak_speed_radps": self.peak_speed,
               "q_range_rad": self.q_range, "samples": self.path.samples}
        if self.slack is not None:
            out["least_peak_torque_ratio"] = 1.0 + self.slack
        return out


def _sample_function(sc: Scenario, branch: float):
    """casadi Function of one sample (x, v, ν, q₁ offset) → constraint rows."""
    x, v, nu = ca.SX.sym("x", 2), ca.SX.sym("v", 2), ca.SX.sym("nu", 2)
    off = ca.SX.sym("off")
    m = sample_map(sc, x, v, nu, branch)
    ex, ey = m["elbow"]
    clear = []
    for link_i, (a, b) in enumerate((((sc.base[0], sc.base[1]), (ex, ey)), ((ex, ey), (x[0], x[1])))):
        r = sc.links[link_i].radius
        for ball in sc.balls:
            dx, dy = b[0] - a[0], b[1] - a[1]
            cx, cy = ball.center[0] - a[0], ball.center[1] - a[1]
            t = ca.fmin(1, ca.fmax(0, (cx * dx + cy * dy) / (dx * dx + dy * dy)))
            px, py = cx - t * dx, cy - t * dy
            rho = sc.margin + r + ball.radius
            clear.append((px * px + py * py) / (rho * rho) - 1)
    # cuboids, capsules, polygons: a separating line (n, c) per link and obstacle, its
    # own variables: |n| ≤ 1, n·a − c ≥ ρ at both ends of the link's axis, n·p ≤ c at
    # every corner p of the obstacle's core. Such a line exists iff the axis is at least
    # ρ from the core (both convex; a line with |n| < 1 can be scaled up to |n| = 1).
    pairs = 2 * len(sc.convex)
    sep = ca.SX.sym("sep", 3 * pairs)
    seprows = []
    for link_i, (a, b) in enumerate((((sc.base[0], sc.base[1]), (ex, ey)), ((ex, ey), (x[0], x[1])))):
        for k, ob in enumerate(sc.convex):
            o = 3 * (link_i * len(sc.convex) + k)
            nx, ny, c = sep[o], sep[o + 1], sep[o + 2]
            rho = sc.margin + sc.links[link_i].radius + ob.radius
            seprows += [nx * a[0] + ny * a[1] - c - rho, nx * b[0] + ny * b[1] - c - rho]
            seprows += [c - nx * p[0] - ny * p[1] for p in ob.core]
            seprows.append(1 - nx * nx - ny * ny)
    q1 = ca.atan2(m["s1"], m["c1"]) + off
    q2 = ca.atan2(m["s2"], m["c2"])
    rows = {
        "clear": ca.vertcat(*clear) if clear else ca.SX(0, 1),
        "apart": ca.vertcat(*seprows) if seprows else ca.SX(0, 1),
        "r2": m["r2"],
        "tau": ca.vertcat(*m["tau"]),
        "qd": ca.vertcat(*m["qd"]),
        "q": ca.vertcat(q1, q2),
        "elbow": ca.vertcat(ex, ey),
    }
    names = list(rows)
    return ca.Function("sample", [x, v, nu, off, sep], [rows[k] for k in names],
                       ["x", "v", "nu", "off", "sep"], names)


def _q1_offsets(sc: Scenario, path: Path2, branch: float) -> np.ndarray:
    """2π multiples that make q₁ continuous along the warm start from the start's q₁."""
    offs = np.zeros(path.samples + 1)
    prev = sc.q0[0]
    for j in range(path.samples + 1):
        rx, ry = path.x[j, 0] - sc.base[0], path.x[j, 1] - sc.base[1]
        l1, l2 = sc.links[0].length, sc.links[1].length
        c2 = np.clip((rx * rx + ry * ry - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1, 1)
        s2 = branch * math.sqrt(1 - c2 * c2)
        q1 = math.atan2(ry, rx) - math.atan2(l2 * s2, l1 + l2 * c2)
        q1 = math.atan2(math.sin(q1), math.cos(q1))
        offs[j] = 2 * math.pi * round((prev - q1) / (2 * math.pi))
        prev = q1 + offs[j]
    return offs


def solve(sc: Scenario, warm: Path2, *, torque_limits: bool = True, phase1: bool = False,
          ipopt: Optional[dict] = None, mx: bool = False) -> Solution:
    """Solves the least-effort problem of ``sc`` (its links' limits apply; ``torque_limits
    = False`` drops the torque rows), IPOPT warm-started from ``warm`` (resampled to the
    scenario's horizon when its length differs).

    ``phase1``: minimise ``W·s + E/E_warm`` over ``s ≥ 0`` with ``|Γᵢ| ≤ Lᵢ(1 + s)``
    instead (``W = PHASE1_WEIGHT``): ``Solution.slack = s*``; the horizon admits a plan
    within the torque limits when ``s* ≤ FEASIBLE_TOL`` (the solution is then the limited
    least-effort plan), else ``1 + s*`` is, to ~1/W, the least peak ``|Γᵢ|/Lᵢ`` any plan
    (near the warm start) reaches.

    ``mx``: build the NLP over casadi's MX with the per-sample function mapped, not
    expanded: about a tenth of the set-up (0.12 s instead of 1.2 s CPU for fig1c) for
    about twice IPOPT's time (1.0 s instead of 0.5 s CPU): for tests. The timings in the
    docs are of the default (SX, expanded).
    """
    if ca is None:
        raise RuntimeError("casadi is not importable: pip install casadi")
    N, h = sc.samples, sc.dt
    if warm.samples != N:
        warm = warm.resampled(N)
    branch = 1.0 if math.sin(sc.q0[1]) > 0 else -1.0
    offs = _q1_offsets(sc, warm, branch)
    f = _sample_function(sc, branch)
    Sym = ca.MX if mx else ca.SX
    X = Sym.sym("X", 4, N + 1)  # rows x, y, vx, vy
    U = Sym.sym("U", 2, N)
    s = Sym.sym("s") if phase1 else None
    dyn = X[:, 1:] - ca.vertcat(X[0:2, :-1] + h * X[2:4, :-1] + 0.5 * h * h * U,
                                X[2:4, :-1] + h * U)
    # samples 1..N: clearance, reach, speed, angle; torque at 0..N−1 (ν) and N (at rest).
    nsep = 6 * len(sc.convex)
    S = Sym.sym("S", nsep, N)  # separating lines at samples 1..N (see _sample_function)
    Fm = f.map(N)
    out_next = Fm(X[0:2, 1:], X[2:4, 1:], ca.horzcat(U[:, 1:], ca.DM.zeros(2, 1)), ca.DM(offs[1:]).T, S)
    out_now = f(X[0:2, 0], X[2:4, 0], U[:, 0], offs[0], ca.DM.zeros(nsep, 1))
    res = dict(zip(f.name_out(), out_next))
    res0 = dict(zip(f.name_out(), out_now))
    taus = ca.horzcat(res0["tau"], res["tau"])  # Γ(0..N): Γ(j) with ν(j), Γ(N) with ν = 0
    g_parts, lbg, ubg = [ca.vec(dyn)], [np.zeros(4 * N)], [np.zeros(4 * N)]

    def add(expr, lo, hi):
        expr = ca.vec(expr)
        g_parts.append(expr)
        lbg.append(np.broadcast_to(lo, expr.shape[0]).astype(float))
        ubg.append(np.broadcast_to(hi, expr.shape[0]).astype(float))

    if sc.balls:
        add(res["clear"], 0.0, np.inf)
    if nsep:
        add(res["apart"], 0.0, np.inf)
    l1, l2 = sc.links[0].length, sc.links[1].length
    add(res["r2"], (abs(l1 - l2) + REACH_MARGIN_M) ** 2, (l1 + l2 - REACH_MARGIN_M) ** 2)
    for i, link in enumerate(sc.links):
        if link.torque_limit is not None and torque_limits:
            row = taus[i, :] / link.torque_limit
            if phase1:
                add(row.T - s, -np.inf, 1.0)
                add(row.T + s, -1.0, np.inf)
            else:
                add(row.T, -1.0, 1.0)
        if link.velocity_limit is not None:
            add(res["qd"][i, :] / link.velocity_limit, -1.0, 1.0)
        if link.joint_limits is not None:
            add(res["q"][i, :], link.joint_limits[0], link.joint_limits[1])
    effort = h * ca.sumsqr(U)
    warm_effort = max(h * float(np.sum(warm.nu**2)), 1e-9)
    w = ca.vertcat(ca.vec(X), ca.vec(U), ca.vec(S), *([s] if phase1 else []))
    obj = (PHASE1_WEIGHT * s + effort / warm_effort) if phase1 else effort
    # bounds: start state, via points, target on X
    lbx = np.full(w.shape[0], -np.inf)
    ubx = np.full(w.shape[0], np.inf)

    def fix(j, vals):
        lbx[4 * j:4 * j + 4] = vals
        ubx[4 * j:4 * j + 4] = vals

    s0 = sc.start_tip()
    fix(0, [s0[0], s0[1], 0.0, 0.0])
    for via in sc.vias:
        fix(int(round(via.time / h)), [*via.position, *via.velocity])
    fix(N, [sc.target[0], sc.target[1], 0.0, 0.0])
    x0 = np.concatenate([np.column_stack([warm.x, warm.v]).ravel(), warm.nu.ravel(),
                         _separating_lines(sc, warm, branch, offs).ravel(order="F")])
    if phase1:
        # s ≥ 0: below the limits there is nothing to learn, and an unbounded s runs
        # into degenerate directions (one joint unlimited: the other's torque → 0).
        lbx[-1] = 0.0
        tau0 = np.abs(evaluate(sc, warm, branch, offs)["tau"])
        t0 = [tau0[:, i].max() / sc.links[i].torque_limit - 1.0
              for i in range(2) if sc.links[i].torque_limit is not None]
        x0 = np.append(x0, max(max(t0) if t0 else 0.0, 0.0))
    opts = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False, "ipopt.tol": 1e-10,
            "ipopt.acceptable_tol": 1e-8, "ipopt.max_iter": 1000, "ipopt.mu_strategy": "adaptive"}
    if ipopt:
        opts.update(ipopt)
    nlp = {"x": w, "f": obj, "g": ca.vertcat(*g_parts)}
    solver = ca.nlpsol("least_effort", "ipopt", nlp, opts)
    t, c = time.perf_counter(), time.process_time()
    r = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=np.concatenate(lbg), ubg=np.concatenate(ubg))
    solve_s = time.perf_counter() - t
    cpu_s = time.process_time() - c
    stats = solver.stats()
    wopt = np.asarray(r["x"]).ravel()
    Z = wopt[:4 * (N + 1)].reshape(N + 1, 4)
    nu = wopt[4 * (N + 1):4 * (N + 1) + 2 * N].reshape(N, 2)
    plan = Path2(h, Z[:, :2].copy(), Z[:, 2:].copy(), nu)
    out = _describe(sc, plan, branch, offs, stats, solve_s, wopt[-1] if phase1 else None)
    out.extra["cpu_s"] = cpu_s
    return out


def evaluate(sc: Scenario, plan: Path2, branch: Optional[float] = None,
             offs: Optional[np.ndarray] = None) -> dict:
    """Γ (N+1, 2) N·m, q̇ and q (N+1, 2), and the whole-arm clearance per sample (m) of a
    plan, numerically."""
    if branch is None:
        branch = 1.0 if math.sin(sc.q0[1]) > 0 else -1.0
    if offs is None:
        offs = _q1_offsets(sc, plan, branch)
    f = _sample_function(sc, branch)
    N = plan.samples
    nu = np.vstack([plan.nu, np.zeros((1, 2))])
    out = f.map(N + 1)(plan.x.T, plan.v.T, nu.T, offs[None, :], np.zeros((6 * len(sc.convex), N + 1)))
    res = {k: np.asarray(v) for k, v in zip(f.name_out(), out)}
    # whole-arm clearance in metres, j = 1..N: the capsules' signed distances to the balls
    elbow = res["elbow"].T[1:]
    tip = plan.x[1:]
    base = np.broadcast_to(np.asarray(sc.base, float), tip.shape)
    clear = np.full(N, math.inf)
    for i, (a, b) in enumerate(((base, elbow), (elbow, tip))):
        for ball in sc.balls:
            d = _seg_dist(a, b, np.asarray(ball.center)) - sc.links[i].radius - ball.radius
            clear = np.minimum(clear, d)
        for ob in sc.convex:
            d = np.array([_closest(a[j], b[j], ob.core)[2] for j in range(N)])
            clear = np.minimum(clear, d - sc.links[i].radius - ob.radius)
    return {"tau": res["tau"].T, "qd": res["qd"].T, "q": res["q"].T, "clearance": clear}


def _seg_dist(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Distance of the point c from each segment a[k]–b[k] (rows), m."""
    d, w = b - a, c - a
    t = np.clip(np.sum(w * d, axis=1) / np.sum(d * d, axis=1), 0.0, 1.0)
    return np.linalg.norm(w - t[:, None] * d, axis=1)


def _point_segment(p, a, b):
    """The point of segment a–b closest to p, and its distance (m)."""
    d = (b[0] - a[0], b[1] - a[1])
    dd = d[0] * d[0] + d[1] * d[1]
    t = 0.0 if dd == 0 else min(1.0, max(0.0, ((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / dd))
    q = (a[0] + t * d[0], a[1] + t * d[1])
    return q, math.hypot(p[0] - q[0], p[1] - q[1])


def _cross(o, a, b) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _closest(a, b, core):
    """Closest points of segment a–b and a convex core (two points: a segment; more:
    a counter-clockwise polygon) and their distance, m (0 when they meet)."""
    core = [tuple(p) for p in core]
    a, b = (float(a[0]), float(a[1])), (float(b[0]), float(b[1]))
    edges = [(core[0], core[1])] if len(core) == 2 else list(zip(core, core[1:] + core[:1]))
    if len(core) > 2 and any(all(_cross(e0, e1, p) >= 0 for e0, e1 in edges) for p in (a, b)):
        return a, a, 0.0
    for e0, e1 in edges:
        if (_cross(a, b, e0) * _cross(a, b, e1) < 0) and (_cross(e0, e1, a) * _cross(e0, e1, b) < 0):
            return a, a, 0.0
    best = None
    for e0, e1 in edges:
        for p, (s0, s1), on_link in ((a, (e0, e1), True), (b, (e0, e1), True),
                                     (e0, (a, b), False), (e1, (a, b), False)):
            q, dist = _point_segment(p, s0, s1)
            if best is None or dist < best[2]:
                best = (p, q, dist) if on_link else (q, p, dist)
    return best


def _separating_lines(sc: Scenario, path: Path2, branch: float, offs: np.ndarray) -> np.ndarray:
    """Warm start of the separating lines (6·K, N) at samples 1..N: for each link and
    convex obstacle the unit normal from the obstacle's closest point to the link's and
    the offset halfway across the gap left beyond ρ."""
    K, N = len(sc.convex), path.samples
    out = np.zeros((6 * K, N))
    if K == 0:
        return out
    f = _sample_function(replace(sc, convex=()), branch)
    nu = np.vstack([path.nu, np.zeros((1, 2))])
    res = dict(zip(f.name_out(), f.map(N + 1)(path.x.T, path.v.T, nu.T, offs[None, :],
                                               np.zeros((0, N + 1)))))
    elbow = np.asarray(res["elbow"]).T
    for j in range(1, N + 1):
        ends = ((sc.base, elbow[j]), (elbow[j], path.x[j]))
        for i, (a, b) in enumerate(ends):
            for k, ob in enumerate(sc.convex):
                pa, pb, dist = _closest(a, b, ob.core)
                if dist > 1e-12:
                    n = ((pa[0] - pb[0]) / dist, (pa[1] - pb[1]) / dist)
                else:  # they meet: away from the core's centroid
                    cx = sum(p[0] for p in ob.core) / len(ob.core)
                    cy = sum(p[1] for p in ob.core) / len(ob.core)
                    mx, my = (a[0] + b[0]) / 2 - cx, (a[1] + b[1]) / 2 - cy
                    r = math.hypot(mx, my) or 1.0
                    n = (mx / r, my / r)
                rho = sc.margin + sc.links[i].radius + ob.radius
                lo = max(n[0] * p[0] + n[1] * p[1] for p in ob.core)
                hi = min(n[0] * a[0] + n[1] * a[1], n[0] * b[0] + n[1] * b[1]) - rho
                o = 3 * (i * K + k)
                out[o:o + 3, j - 1] = (n[0], n[1], (lo + hi) / 2)
    return out


def _describe(sc, plan, branch, offs, stats, solve_s, slack) -> Solution:
    ev = evaluate(sc, plan, branch, offs)
    return Solution(
        status=stats["return_status"], success=bool(stats["success"]),
        effort=sc.dt * float(np.sum(plan.nu**2)), path=plan,
        iterations=int(stats.get("iter_count", -1)), solve_s=solve_s,
        peak_torque=np.abs(ev["tau"]).max(axis=0).tolist(),
        min_clearance=float(ev["clearance"].min()) if sc.balls or sc.convex else math.inf,
        peak_speed=np.abs(ev["qd"]).max(axis=0).tolist(),
        q_range=[[float(ev["q"][:, i].min()), float(ev["q"][:, i].max())] for i in range(2)],
        slack=None if slack is None else float(slack),
        extra={"t_wall_total_s": float(stats.get("t_wall_total", float("nan")))},
    )


# --------------------------------------------------------------------------- horizons


def feasible(sc: Scenario, warm: Path2, mx: bool = False) -> Solution:
    """The phase-1 solve of ``sc``: ``slack ≤ FEASIBLE_TOL`` means a plan within the
    torque limits exists (locally, in the warm start's homotopy class)."""
    return solve(sc, warm, phase1=True, mx=mx)


def least_duration(sc: Scenario, warm: Path2, max_duration: float = 10.0, log=None,
                   first: Optional[Solution] = None,
                   mx: bool = False) -> Tuple[Optional[float], List[Tuple[float, float]]]:
    """The shortest horizon (a whole number of samples) whose phase-1 problem is
    feasible, by bisection over the sample count (targets' times scaled with the
    horizon); ``None`` when ``max_duration`` is not feasible. ``first``: the phase-1
    solution at ``sc.duration`` when already solved. Returns it with every (horizon s,
    least peak ratio) tried.

    When ``sc.duration`` is infeasible with least peak ratio ``r``, the search starts at
    ``T·√r``: without gravity every torque of a plan slowed down by a factor ``k`` is
    the same path's divided by ``k²`` (q̈ and the q̇² terms both scale so), so the least-peak
    plan at ``T`` slowed to ``T·√r`` keeps the limits (up to resampling it onto whole
    samples): an upper bound, checked, and grown by 25 % steps when gravity (or the
    rounding) spoils it. Each solve starts from the nearest horizon
    solved, time-scaled. When ``sc.duration`` is feasible, the search goes down."""
    h = sc.dt
    tried: List[Tuple[float, float]] = []
    paths: Dict[int, Path2] = {}
    n_max = int(round(max_duration / h))

    def record(n: int, r: Solution) -> Tuple[bool, float]:
        tried.append((n * h, 1.0 + r.slack))
        if log:
            log(f"  T = {n * h:.3f} s: least peak |Γ|/limit = {1 + r.slack:.6f} ({r.status})")
        paths[n] = r.path
        return r.slack <= FEASIBLE_TOL, 1.0 + r.slack

    def check(n: int) -> bool:
        near = min(paths, key=lambda k: abs(k - n)) if paths else None
        r = feasible(sc.with_duration(n * h), paths[near] if near is not None else warm, mx=mx)
        return record(n, r)[0]

    lo = sc.samples
    ok, ratio = record(lo, first) if first is not None else (check(lo), None)
    if ratio is None:
        ratio = tried[-1][1]
    if ok:
        hi, lo = lo, max(2 * (len(sc.vias) + 1) + 1, 2)
        if check(lo):
            return lo * h, tried
    else:
        hi = min(int(math.ceil(lo * math.sqrt(ratio) - 1e-9)), n_max)
        while not check(hi):
            if hi >= n_max:
                return None, tried
            lo, hi = hi, min(int(math.ceil(hi * 1.25)), n_max)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if check(mid):
            hi = mid
        else:
            lo = mid
    return hi * h, tried


# --------------------------------------------------------------------------- reference


def versions() -> dict:
    """casadi and IPOPT versions, Python and the date (UTC)."""
    out = {"python": platform.python_version(),
           "date_utc": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M")}
    if ca is not None:
        out["casadi"] = ca.__version__
        # IPOPT names its version in its banner, written to the C-level stdout: read it
        # through a temporary file on file descriptor 1.
        import re
        f = ca.nlpsol("v", "ipopt", {"x": ca.SX.sym("x"), "f": ca.SX(0)},
                      {"ipopt.print_level": 5, "print_time": False, "ipopt.max_iter": 0})
        sys.stdout.flush()
        saved = os.dup(1)
        with tempfile.TemporaryFile("w+") as tmp:
            os.dup2(tmp.fileno(), 1)
            try:
                f(x0=0)
            finally:
                sys.stdout.flush()
                os.dup2(saved, 1)
                os.close(saved)
            tmp.seek(0)
            m = re.search(r"Ipopt version ([0-9.]+), running with linear solver (\S+ [0-9]+(?:\.[0-9]+)*)",
                          tmp.read())
        out["ipopt"] = m.group(1) if m else "unknown"
        out["linear_solver"] = m.group(2) if m else "unknown"
        try:
            import pinocchio
            out["pinocchio"] = pinocchio.__version__
        except ImportError:
            pass
    return out


def warm_start_for(name: str, text: str, binary: Optional[str]) -> Tuple[Path2, dict]:
    """trajred's own plan of the scenario (its CSV's planned samples) and its summary."""
    sc = parse_scenario(text, name)
    csv_text, summary = run_trajred_for_warm_start(text, sc.name, binary)
    with tempfile.NamedTemporaryFile("w", suffix=".csv", delete=False) as f:
        f.write(csv_text)
    try:
        return path_from_csv(f.name, sc.dt), summary
    finally:
        os.unlink(f.name)


def reference(names: Sequence[str], fractions: Sequence[float], binary: Optional[str],
              log=print, extra: Sequence[Tuple[str, float, float]] = (),
              hard_at_t: Sequence[str] = ()) -> dict:
    """The limited reference: per scenario the unlimited optimum and its peaks, then per
    fraction of those peaks (as torque limits on both joints) the optimum or
    infeasibility and the shortest feasible horizon; ``extra`` adds (scenario, fraction,
    horizon s) rows: the limits of that fraction of the T-plan's peaks over another
    horizon. For the scenarios in ``hard_at_t`` an infeasible T is also given to IPOPT
    as the limited problem itself (up to 500 iterations), to compare with phase 1."""
    table = []
    for name in names:
        text = scenario_text(name, binary)
        sc = parse_scenario(text, name)
        warm, tsum = warm_start_for(name, text, binary)
        free = solve(sc, warm, mx=True)
        log(f"{name}: unlimited {free.effort:.4f} m²/s³ ({free.status}, {free.solve_s * 1e3:.0f} ms), "
            f"peaks {free.peak_torque[0]:.4f}, {free.peak_torque[1]:.4f} N·m; "
            f"trajred {tsum['plan_effort_m2ps3']:.4f}")
        row = {"scenario": name, "unlimited_effort_m2ps3": free.effort,
               "trajred_plan_effort_m2ps3": tsum["plan_effort_m2ps3"],
               "unlimited_status": free.status, "peak_torque_nm": free.peak_torque,
               "unlimited_min_clearance_m": free.min_clearance, "limited": []}
        for frac in fractions:
            lim = [frac * p for p in free.peak_torque]
            scl = sc.with_limits(torque=lim)
            ph = feasible(scl, free.path, mx=True)
            entry = {"fraction": frac, "torque_limit_nm": lim,
                     "least_peak_ratio_at_T": 1.0 + ph.slack}
            if ph.slack <= FEASIBLE_TOL:
                opt = solve(scl, ph.path, mx=True)
                entry.update({"feasible": True, "effort_m2ps3": opt.effort, "status": opt.status,
                              "peak_torque_nm": opt.peak_torque,
                              "min_clearance_m": opt.min_clearance,
                              "solve_ms": opt.solve_s * 1e3})
                log(f"  {frac:.0%}: effort {opt.effort:.4f} ({opt.status}), peaks "
                    f"{opt.peak_torque[0]:.4f}/{lim[0]:.4f}, {opt.peak_torque[1]:.4f}/{lim[1]:.4f}")
            else:
                hard = solve(scl, ph.path, ipopt={"ipopt.max_iter": 500}) if name in hard_at_t else None
                tmin, tried = least_duration(scl, ph.path, log=log, first=ph, mx=True)
                if hard is not None:
                    entry.update({"ipopt_status_at_T": hard.status,
                                  "ipopt_iterations_at_T": hard.iterations,
                                  "ipopt_solve_ms_at_T": hard.solve_s * 1e3})
                entry.update({"feasible": False, "phase1_solve_ms_at_T": ph.solve_s * 1e3,
                              "phase1_iterations_at_T": ph.iterations,
                              "least_duration_s": tmin,
                              "bisection": [[t, r] for t, r in tried]})
                if tmin is not None:
                    at = solve(scl.with_duration(tmin), ph.path, mx=True)
                    entry.update({"effort_at_least_duration_m2ps3": at.effort,
                                  "status_at_least_duration": at.status})
                log(f"  {frac:.0%}: infeasible at T (least peak ratio {1 + ph.slack:.4f}, "
                    f"hard solve: {hard.status if hard else '-'}); least feasible T = {tmin} s")
            row["limited"].append(entry)
        for frac, dur in [(f, d) for (n, f, d) in extra if n == name]:
            lim = [frac * p for p in free.peak_torque]
            scl = sc.with_limits(torque=lim).with_duration(dur)
            opt = solve(scl, free.path, mx=True)
            row["limited"].append({"fraction": frac, "torque_limit_nm": lim, "duration_s": dur,
                                   "feasible": opt.success, "effort_m2ps3": opt.effort,
                                   "status": opt.status, "peak_torque_nm": opt.peak_torque,
                                   "min_clearance_m": opt.min_clearance,
                                   "solve_ms": opt.solve_s * 1e3})
            log(f"  {frac:.0%} at T = {dur} s: effort {opt.effort:.4f} ({opt.status})")
        table.append(row)
    return {"what": "least-effort plans within torque limits at fractions of the unlimited "
                    "plan's peaks, solved by CasADi/IPOPT (python/oracles/least_effort.py)",
            "versions": versions(), "rows": table}


def bench(sc: Scenario, warm: Path2, repeat: int) -> dict:
    """IPOPT's solve time (the solver call, set-up excluded; wall and this process's CPU
    time) over ``repeat`` solves from the same warm start."""
    times, cpu, sols = [], [], []
    for _ in range(repeat):
        r = solve(sc, warm)
        times.append(r.solve_s)
        cpu.append(r.extra["cpu_s"])
        sols.append(r)
    return {"median_ms": float(np.median(times) * 1e3), "times_ms": [t * 1e3 for t in times],
            "median_cpu_ms": float(np.median(cpu) * 1e3),
            "load_average_1min": os.getloadavg()[0],
            "iterations": sols[0].iterations, "effort_m2ps3": sols[0].effort,
            "status": sols[0].status}


def markdown_table(ref: dict) -> str:
    """The reference as the Markdown table of docs/limits.md."""
    lines = ["| scene | unlimited E (m²/s³) | peaks \\|Γ₁\\|, \\|Γ₂\\| (N·m) | limits | "
             "least peak ratio at 0.6 s | E within the limits at 0.6 s | shortest feasible T | "
             "E there (m²/s³) |",
             "|---|---|---|---|---|---|---|---|"]
    for row in ref["rows"]:
        p = row["peak_torque_nm"]
        first = True
        for e in row["limited"]:
            if "duration_s" in e:
                continue
            head = (f"| {row['scenario']} | {row['unlimited_effort_m2ps3']:.4f} | "
                    f"{p[0]:.4f}, {p[1]:.4f} |") if first else "| | | |"
            first = False
            lim = e["torque_limit_nm"]
            frac = f"{e['fraction']:.0%}: {lim[0]:.4f}, {lim[1]:.4f}"
            if e["feasible"]:
                rest = (f" ≤ 1 (feasible) | "
                        f"{e['effort_m2ps3']:.4f} ({e['effort_m2ps3'] / row['unlimited_effort_m2ps3'] - 1:+.2%}) | – | – |")
            else:
                t = e["least_duration_s"]
                rest = (f" {e['least_peak_ratio_at_T']:.4f} | infeasible | "
                        f"{t:.3f} s | {e.get('effort_at_least_duration_m2ps3', float('nan')):.4f} |")
            lines.append(f"{head} {frac} |{rest}")
    return "\n".join(lines)


# --------------------------------------------------------------------------- CLI


def _limits_from_args(sc: Scenario, args, free: Optional[Solution]) -> Scenario:
    if args.torque_limit:
        return sc.with_limits(torque=[float(t) for t in args.torque_limit.split(",")])
    if args.torque_fraction is not None:
        return sc.with_limits(torque=[args.torque_fraction * p for p in free.peak_torque])
    return sc


def main(argv: Optional[Sequence[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--trajred", help="the trajred binary (default $TRAJRED_BIN, else trajred)")
    sub = ap.add_subparsers(dest="cmd", required=True)
    for name in ("solve", "bench"):
        p = sub.add_parser(name, help="solve a scenario" if name == "solve" else "time IPOPT's solves")
        p.add_argument("scenario", help="a built-in's name or a scenario file")
        p.add_argument("--warm", help="a trajred CSV whose planned samples start IPOPT")
        p.add_argument("--warm-run", action="store_true",
                       help="run trajred on the scenario for the warm start")
        p.add_argument("--torque-limit", help="torque limits L1,L2 in N·m")
        p.add_argument("--torque-fraction", type=float,
                       help="torque limits at this fraction of the unlimited optimum's peaks")
        p.add_argument("--duration", type=float,
                       help="solve over this horizon (s) instead; --torque-fraction still "
                            "takes the peaks of the file's horizon")
        p.add_argument("--least-duration", action="store_true",
                       help="also bisect the shortest feasible horizon")
        if name == "bench":
            p.add_argument("--repeat", type=int, default=5)
    p = sub.add_parser("validate-dynamics", help="Table I closed form against Pinocchio")
    p.add_argument("scenario", nargs="?", default="fig1c")
    p.add_argument("--states", type=int, default=5)
    p.add_argument("--gravity", type=float, default=9.81)
    p = sub.add_parser("table", help="a reference JSON as docs/limits.md's Markdown table")
    p.add_argument("file")
    p = sub.add_parser("reference", help="the limited reference table of fig1b–fig1e")
    p.add_argument("--scenarios", default="fig1b,fig1c,fig1d,fig1e")
    p.add_argument("--fractions", default="0.3,0.5,0.8")
    p.add_argument("--extra", default="fig1c:0.5:0.65",
                   help="NAME:FRACTION:T rows, comma-separated: limits at that fraction over T s")
    p.add_argument("--hard", default="",
                   help="scenarios (comma-separated) whose infeasible T is also given to IPOPT "
                        "as the limited problem itself (slow: hundreds of iterations)")
    p.add_argument("--out", help="write the JSON here")
    args = ap.parse_args(argv)
    binary = args.trajred
    if args.cmd == "validate-dynamics":
        sc = replace(load_scenario(args.scenario, binary), gravity=args.gravity)
        print(json.dumps(validate_dynamics(sc, args.states), indent=2))
        return 0
    if args.cmd == "table":
        print(markdown_table(json.loads(Path(args.file).read_text())))
        return 0
    if args.cmd == "reference":
        extra = [(e.split(":")[0], float(e.split(":")[1]), float(e.split(":")[2]))
                 for e in args.extra.split(",") if e]
        ref = reference(args.scenarios.split(","), [float(f) for f in args.fractions.split(",")],
                        binary, log=lambda s: print(s, file=sys.stderr, flush=True), extra=extra,
                        hard_at_t=args.hard.split(","))
        ref["command"] = ("python python/oracles/least_effort.py reference --scenarios "
                          f"{args.scenarios} --fractions {args.fractions} --extra '{args.extra}' "
                          f"--hard '{args.hard}' --out FILE")
        text = json.dumps(ref, indent=2)
        if args.out:
            Path(args.out).write_text(text + "\n")
        else:
            print(text)
        return 0
    text = scenario_text(args.scenario, binary)
    sc = parse_scenario(text, Path(args.scenario).stem)
    if args.warm:
        warm = path_from_csv(args.warm, sc.dt)
    elif args.warm_run:
        warm, _ = warm_start_for(args.scenario, text, binary)
    else:
        print("note: no warm start given: a straight line (IPOPT may pick another side)",
              file=sys.stderr)
        warm = straight_path(sc)
    free = solve(sc, warm, torque_limits=False) if args.torque_fraction is not None else None
    scl = _limits_from_args(sc, args, free)
    if args.duration is not None:
        scl = scl.with_duration(args.duration)
    if free is not None:
        warm = free.path
    if args.cmd == "bench":
        print(json.dumps(bench(scl, warm, args.repeat), indent=2))
        return 0
    r = solve(scl, warm)
    out = {"scenario": sc.name, "torque_limit_nm": [l.torque_limit for l in scl.links],
           **r.summary()}
    if free is not None:
        out["unlimited_peak_torque_nm"] = free.peak_torque
        out["unlimited_effort_m2ps3"] = free.effort
    if args.least_duration:
        ph = feasible(scl, warm)
        out["least_peak_ratio_at_T"] = 1.0 + ph.slack
        out["least_duration_s"], _ = least_duration(scl, warm, log=lambda s: print(s, file=sys.stderr))
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
