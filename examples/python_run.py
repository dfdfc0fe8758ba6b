"""Load a scene, run it, and plot its clearance and the arm (notebook style).

    pip install ./python matplotlib
    python examples/python_run.py                 # the built-in fig1c
    python examples/python_run.py my.toml out.png # a scenario file

Writes NAME_run.png: the clearance against time (the 1 cm margin dashed) and the arm
at a few instants over the obstacles, the plan and the executed end-effector path.
"""

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import trajred  # noqa: E402

# %% Load the scene: a built-in by name, or a file.
arg = sys.argv[1] if len(sys.argv) > 1 else "fig1c"
scenario = trajred.Scenario.from_file(arg) if arg.endswith(".toml") else trajred.Scenario.builtin(arg)
png = sys.argv[2] if len(sys.argv) > 2 else f"{scenario.name}_run.png"

# %% Run it (the GIL is released while Rust runs), and get the plan it started from.
result = trajred.run(scenario)
plan = trajred.plan(scenario)
s, summary = result.samples, result.summary
print(f"{scenario.name}: {result.outcome}, final error {summary['final_error_m'] * 1e3:.3f} mm, "
      f"min clearance {summary['min_clearance_m'] * 1e3:.2f} mm, {len(s['t'])} samples")

# %% Forward kinematics of the CSV's joint angles (the summary holds the arm).
base = np.array(summary["robot"]["base_m"])
l1, l2 = (link["length_m"] for link in summary["robot"]["links"])


def arm(q1: float, q2: float) -> np.ndarray:
    elbow = base + l1 * np.array([np.cos(q1), np.sin(q1)])
    tip = elbow + l2 * np.array([np.cos(q1 + q2), np.sin(q1 + q2)])
    return np.array([base, elbow, tip])


# %% Plot: the clearance, the whole arm, and the motion up close.
fig, (ax_c, ax_a, ax_z) = plt.subplots(1, 3, figsize=(15, 4.8))
ax_c.plot(s["t"], s["clearance"] * 1e3, label="clearance")
ax_c.axhline(summary["controller"]["margin_m"] * 1e3, ls="--", c="grey", label="margin")
ax_c.set_xlabel("t (s)")
ax_c.set_ylabel("arm–obstacle clearance (mm)")
ax_c.legend()


def draw(ax: plt.Axes) -> None:
    for o in summary["obstacles"]:
        if o["shape"] == "ball":
            ax.add_patch(plt.Circle(o["center_m"], o["radius_m"], color="tab:red", alpha=0.4))
        else:
            ax.plot(*o["center_m"], "x", c="tab:red")
    for k in np.linspace(0, len(s["t"]) - 1, 5).astype(int):
        pts = arm(s["q1"][k], s["q2"][k])
        ax.plot(pts[:, 0], pts[:, 1], "-o", c="0.3", alpha=0.25 + 0.75 * k / len(s["t"]), ms=3)
    ax.plot(plan.positions[:, 0], plan.positions[:, 1], "--", c="tab:blue", label="plan")
    ax.plot(s["x"], s["y"], c="tab:orange", label="executed")
    ax.plot(*summary["target_m"], "*", c="k", ms=10, label="target")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


draw(ax_a)
ax_a.set_title("the arm at five instants")
draw(ax_z)
pad = 0.12
ax_z.set_xlim(s["x"].min() - pad, s["x"].max() + pad)
ax_z.set_ylim(s["y"].min() - pad, s["y"].max() + pad)
ax_z.set_title("the motion up close")
ax_z.legend(loc="lower left")
fig.suptitle(f"{scenario.name}: {result.outcome}")
fig.tight_layout()
fig.savefig(png, dpi=120)
print(f"wrote {png}")
