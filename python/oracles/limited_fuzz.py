"""trajred's limited plans on random scenes against the IPOPT oracle (issue 17).

The scenes are ``trajred fuzz --limits``'s (``--show I --seed S`` prints scene ``I`` with
its torque limits, drawn 30–80 % of the way from the holding torque to the unlimited
plan's peaks): any shape, via points, gravity on or off. For each scene this runs
trajred on the file and asks ``least_effort.py`` (IPOPT, a direct transcription that
shares no code with trajred) what the limits allow:

- trajred planned within the limits: IPOPT's phase 1 at ``T`` must find a plan too, and
  IPOPT's limited optimum (warm-started from trajred's plan, the limits without
  trajred's 0.25 % margin) gives the effort gap; IPOPT's optimum with the limits ×
  0.9975 says how much of the gap is the margin's;
- trajred blocked by ``torque limit`` with a least duration ``L``: phase 1 must be
  infeasible at ``T``, feasible at ``L + 2 ms`` and infeasible at ``L − 3 ms`` (so the
  shortest feasible horizon on the 1 ms grid is within 2 ms of ``L``), each warm-started
  from trajred's unlimited plan, time-scaled;
- blocked by the holding torque at the target (no ``L``): the oracle's own ``g(q_T)``
  must break a limit (no horizon can help; phase 1 would only say so slowly).

IPOPT is local: "feasible" and "infeasible" are in the warm start's homotopy class.

    python python/oracles/limited_fuzz.py --seed 1 --count 20 --out limited_fuzz.json

prints a Markdown table (docs/limits.md) and writes the rows as JSON.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import time
from pathlib import Path
from typing import Optional

import least_effort as le

#: The least duration's tolerance of issue 17, s, and the 1 ms grid of the horizons.
DURATION_TOL_S = 0.002
GRID_S = 0.001
#: trajred's plans keep 0.25 % inside a torque limit (AGREEMENTS 5,
#: ``LIMIT_MARGIN``): IPOPT at the limits times this says what that margin costs.
MARGIN = 0.9975


def scene_text(seed: int, index: int, binary: Optional[str]) -> str:
    """Scene ``index`` of ``trajred fuzz --limits --seed seed``, its limits included."""
    out = subprocess.run([le.trajred_bin(binary), "fuzz", "--limits", "--show", str(index),
                          "--seed", str(seed)], capture_output=True, text=True, check=True)
    return out.stdout


def without_limits(text: str) -> str:
    """The same file with its ``torque_limit_nm`` keys removed (the unlimited scene)."""
    return re.sub(r"(?m)^torque_limit_nm = .*\n", "", text)


def phase1(sc: le.Scenario, warm: le.Path2, duration: Optional[float] = None) -> float:
    """IPOPT's least peak ratio max |Γᵢ|/Lᵢ over ``duration`` (default the file's T)."""
    s = sc if duration is None else sc.with_duration(duration)
    return 1.0 + le.feasible(s, warm, mx=True).slack


def holding_ratio(sc: le.Scenario) -> float:
    """max |gᵢ(q_T)|/Lᵢ: the torque that holds the arm at rest at the target (the
    oracle's closed form through its inverse kinematics), against the limits."""
    branch = 1.0 if le.math.sin(sc.q0[1]) > 0 else -1.0
    tau = le.sample_map(sc, list(sc.target), [0.0, 0.0], [0.0, 0.0], branch)["tau"]
    return max(abs(float(t)) / l.torque_limit
               for t, l in zip(tau, sc.links) if l.torque_limit is not None)


def check_scene(seed: int, index: int, binary: Optional[str]) -> dict:
    """One scene: trajred's outcome and what IPOPT says of it."""
    text = scene_text(seed, index, binary)
    name = f"fuzz-limits-{seed}-{index}"
    row = {"scene": index}
    try:
        sc = le.parse_scenario(text, name)
    except ValueError as e:
        return {**row, "skipped": str(e)}
    t0 = time.process_time()
    _, summary = le.run_trajred_for_warm_start(text, name, binary)
    free, _ = le.warm_start_for(name, without_limits(text), binary)
    row.update({"duration_s": sc.duration, "gravity": sc.gravity != 0.0,
                "obstacles": len(sc.balls) + len(sc.convex), "vias": len(sc.vias),
                "limits_nm": [l.torque_limit for l in sc.links],
                "outcome": summary["outcome"]})
    blocked = summary.get("blocked") or {}
    row["reason"] = blocked.get("reason")
    tol = le.FEASIBLE_TOL
    if summary["outcome"] != "blocked":
        mine, _ = le.warm_start_for(name, text, binary)
        row["ratio_at_T"] = phase1(sc, free)
        opt = le.solve(sc, mine, mx=True)
        inner = sc.with_limits(torque=[MARGIN * l.torque_limit for l in sc.links])
        row["ipopt_effort_inside"] = le.solve(inner, mine, mx=True).effort
        row.update({"trajred_effort": summary["plan_effort_m2ps3"], "ipopt_effort": opt.effort,
                    "ipopt_status": opt.status,
                    "gap": summary["plan_effort_m2ps3"] / opt.effort - 1.0,
                    "saturated": sum(l["saturated_steps"] for l in summary["link_torques"]),
                    "contact_steps": summary["contact_steps"],
                    "agree": row["ratio_at_T"] <= 1.0 + tol})
    elif row["reason"] == "torque limit":
        least = blocked.get("least_duration_s")
        row["least_duration_s"] = least
        if least is None:  # no horizon: the target's holding torque is above a limit
            row["holding_ratio"] = holding_ratio(sc)
            row["agree"] = row["holding_ratio"] > 1.0
            row["cpu_s"] = time.process_time() - t0
            return row
        row["ratio_at_T"] = phase1(sc, free)
        agree = row["ratio_at_T"] > 1.0 + tol
        if least is not None:
            row["ratio_above"] = phase1(sc, free, least + DURATION_TOL_S)
            row["ratio_below"] = phase1(sc, free, least - DURATION_TOL_S - GRID_S)
            agree = agree and row["ratio_above"] <= 1.0 + tol and row["ratio_below"] > 1.0 + tol
        row["agree"] = agree
    row["cpu_s"] = time.process_time() - t0
    return row


def markdown(rows: list) -> str:
    """The rows as docs/limits.md's table."""
    out = ["| scene | T s | gravity | obstacles, vias | trajred | trajred E | IPOPT E | gap | "
           "IPOPT E at 99.75 % | IPOPT least peak ratio at T | least duration | "
           "IPOPT's ratio at L + 2 ms, L − 3 ms | agree |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "skipped" in r:
            out.append(f"| {r['scene']} | skipped: {r['skipped']} ||||||||||||")
            continue
        what = r["outcome"] + (f" ({r['reason']})" if r.get("reason") else "")
        e = (f"{r['trajred_effort']:.4f} | {r['ipopt_effort']:.4f} | {r['gap']:+.2%} | "
             f"{r['ipopt_effort_inside']:.4f}" if "gap" in r else "– | – | – | –")
        ratio = (f"{r['ratio_at_T']:.4f}" if "ratio_at_T" in r else
                 f"holding {r['holding_ratio']:.4f}" if "holding_ratio" in r else "–")
        least = f"{r['least_duration_s']:.3f} s" if r.get("least_duration_s") else "–"
        around = (f"{r['ratio_above']:.4f}, {r['ratio_below']:.4f}" if "ratio_above" in r else "–")
        agree = {True: "yes", False: "**no**", None: "–"}[r.get("agree")]
        out.append(f"| {r['scene']} | {r['duration_s']:.3f} | {'on' if r['gravity'] else 'off'} | "
                   f"{r['obstacles']}, {r['vias']} | {what} | {e} | {ratio} | {least} | {around} | {agree} |")
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--trajred", help="the trajred binary (default $TRAJRED_BIN, else trajred)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--count", type=int, default=20)
    ap.add_argument("--first", type=int, default=0, help="the first scene's index")
    ap.add_argument("--out", help="write the rows as JSON here")
    args = ap.parse_args(argv)
    rows = []
    for i in range(args.first, args.first + args.count):
        rows.append(check_scene(args.seed, i, args.trajred))
        print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
        if args.out:
            Path(args.out).write_text(json.dumps({"seed": args.seed, "rows": rows}, indent=2) + "\n")
    print(markdown(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
