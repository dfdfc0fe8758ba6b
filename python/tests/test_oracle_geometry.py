"""The IPOPT oracle's geometry for cuboids, capsules and polygons (issue 17's random
scenes): its exact segment-to-convex distance against dense sampling, its shapes
against trajred's key meanings, and the separating-line rows it gives IPOPT."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "oracles"))
import least_effort as le  # noqa: E402


def brute(a, b, core, k=401) -> float:
    """Distance of segment a–b from the convex core by sampling both (0 when a sample
    of the segment is inside a polygon core)."""
    t = np.linspace(0, 1, k)[:, None]
    seg = np.asarray(a) + t * (np.asarray(b) - np.asarray(a))
    pts = np.asarray(core, float)
    if len(pts) > 2:
        inside = np.ones(k, bool)
        for e0, e1 in zip(pts, np.roll(pts, -1, axis=0)):
            d, w = e1 - e0, seg - e0
            inside &= d[0] * w[:, 1] - d[1] * w[:, 0] >= 0
        if inside.any():
            return 0.0
    edges = [(pts[0], pts[1])] if len(pts) == 2 else list(zip(pts, np.roll(pts, -1, axis=0)))
    best = math.inf
    for e0, e1 in edges:
        q = e0 + t * (e1 - e0)
        best = min(best, float(np.min(np.linalg.norm(seg[:, None, :] - q[None, :, :], axis=2))))
    return best


def polygon(rng, n: int):
    """A random strictly convex counter-clockwise polygon around the origin."""
    ang = np.sort(rng.uniform(0, 2 * math.pi, n))
    r = rng.uniform(0.02, 0.06, n)
    return [(float(ri * math.cos(a)), float(ri * math.sin(a))) for ri, a in zip(r, ang)]


def test_segment_to_convex_distance_equals_sampling() -> None:
    rng = np.random.default_rng(17)
    for _ in range(100):
        core = polygon(rng, int(rng.integers(3, 7))) if rng.uniform() < 0.7 else \
            [tuple(rng.uniform(-0.05, 0.05, 2)), tuple(rng.uniform(-0.05, 0.05, 2))]
        hull = np.asarray(core)
        if len(core) > 2:  # keep only what is convex in this order (random radii may not be)
            ok = all(le._cross(core[i], core[(i + 1) % len(core)], core[(i + 2) % len(core)]) > 0
                     for i in range(len(core)))
            if not ok:
                continue
        a, b = rng.uniform(-0.15, 0.15, 2), rng.uniform(-0.15, 0.15, 2)
        pa, pb, d = le._closest(a, b, core)
        ref = brute(a, b, hull)
        # sampling overestimates by at most half a sample spacing of either piece
        assert d <= ref + 1e-9
        assert ref - d < 4e-3 * max(np.linalg.norm(b - a), 0.1)
        assert math.isclose(math.dist(pa, pb), d, abs_tol=1e-12)


def test_shapes_follow_trajreds_keys() -> None:
    box = le.convex_from({"shape": "cuboid", "half_extents_m": [0.2, 0.1], "angle_rad": math.pi / 2},
                         (1.0, 2.0))
    assert sorted(np.round(box.core, 12).tolist()) == sorted([[0.9, 2.2], [0.9, 1.8], [1.1, 2.2], [1.1, 1.8]])
    cap = le.convex_from({"shape": "capsule", "half_length_m": 0.3, "radius_m": 0.05, "angle_rad": 0.0},
                         (0.0, 0.0))
    assert cap.core == ((-0.3, 0.0), (0.3, 0.0)) and cap.radius == 0.05
    poly = le.convex_from({"shape": "polygon", "vertices_m": [[0.1, 0], [0, 0.1], [-0.1, 0]]}, (1.0, 0.0))
    assert poly.core == ((1.1, 0.0), (1.0, 0.1), (0.9, 0.0)) and poly.radius == 0.0


def test_separating_rows_hold_exactly_when_apart() -> None:
    """The rows IPOPT keeps ≥ 0 for link 1 and a cuboid above it: the warm start's line
    meets them when the link's capsule is the margin or more from the box, and breaks
    them when it is nearer."""
    pytest.importorskip("casadi", reason="casadi is not importable: the rows are casadi's")
    text = """
duration_s = 0.6
[start]
q_rad = [0.0, 1.0]
[target]
offset_m = [0.1, 0.0]
[[obstacles]]
shape = "cuboid"
center_m = [1.0, 0.3]
half_extents_m = [0.05, 0.05]
"""
    sc = le.parse_scenario(text, "rows")
    assert len(sc.convex) == 1 and not sc.balls
    for gap in (0.03, 0.005):  # link 1 along +x from the base; the box above it
        y = 0.05 + sc.links[0].radius + gap
        obs = replace_center(sc, (1.0, y))
        fo = le._sample_function(obs, 1.0)
        tip = le.fk(obs, (0.0, 1.0))[1]
        path = le.Path2(obs.dt, np.array([tip, tip]), np.zeros((2, 2)), np.zeros((1, 2)))
        lines = le._separating_lines(obs, path, 1.0, np.zeros(2))[:, 0]
        rows = fo(list(tip), [0, 0], [0, 0], 0.0, lines)[list(fo.name_out()).index("apart")]
        link1 = np.asarray(rows).ravel()[:7]  # link 1: two ends, four corners, |n| ≤ 1
        assert (link1.min() >= -1e-12) == (gap >= sc.margin), (gap, link1)


def replace_center(sc, c):
    from dataclasses import replace
    ob = sc.convex[0]
    cx = sum(p[0] for p in ob.core) / 4
    cy = sum(p[1] for p in ob.core) / 4
    core = tuple((p[0] - cx + c[0], p[1] - cy + c[1]) for p in ob.core)
    return replace(sc, convex=(le.Convex(core, ob.radius),))
