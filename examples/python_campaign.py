"""A Ray campaign and its outcome map (notebook style).

    pip install './python[ray]' matplotlib
    python examples/python_campaign.py                   # a local Ray on every core
    python examples/python_campaign.py --address auto    # a running Ray cluster

Runs a sweep of a 5 cm ball over a 21 x 11 grid around the built-in `free` path as Ray
tasks, and a fuzz of random scenes, then writes campaign.png: the sweep's outcome map
(one dot a placement, coloured by outcome) and the fuzz's outcomes.
"""

import argparse
from collections import Counter

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import trajred  # noqa: E402
from trajred import campaign  # noqa: E402

p = argparse.ArgumentParser()
p.add_argument("--address", default=None, help="a Ray cluster (default: a local Ray)")
p.add_argument("--count", type=int, default=200, help="fuzz scenes")
p.add_argument("--seed", type=int, default=0)
p.add_argument("--out", default="campaign.png")
args = p.parse_args()

# %% One Ray for both campaigns: started here, used by both, shut down at the end.
import ray  # noqa: E402

ray.init(address=args.address, include_dashboard=False)

# %% The campaigns (rows equal trajred.sweep(...) and trajred.fuzz(...)).
sweep = campaign.sweep(grid=(21, 11), seed=args.seed)
fuzz = campaign.fuzz(args.count, args.seed)
ray.shutdown()

# %% The outcome map.
colours = {"reached": "tab:green", "blocked": "tab:grey", "stopped": "tab:orange",
           "missed": "tab:red", "rejected": "black", "failed": "magenta"}
fig, (ax_m, ax_f) = plt.subplots(1, 2, figsize=(11, 4.5))
for outcome, colour in colours.items():
    pts = [(r["along_m"], r["across_m"]) for r in sweep if r["outcome"] == outcome]
    if pts:
        ax_m.scatter(*zip(*pts), c=colour, s=18, label=f"{outcome} ({len(pts)})")
ax_m.set_xlabel("ball centre along the path (m)")
ax_m.set_ylabel("across the path, to its left (m)")
ax_m.set_title("sweep of a 5 cm ball around `free`")
ax_m.legend(fontsize=8)

counts = Counter(r["outcome"] for r in fuzz)
names = [o for o in colours if counts[o]]
ax_f.bar(names, [counts[o] for o in names], color=[colours[o] for o in names])
ax_f.set_title(f"fuzz: {len(fuzz)} random scenes, seed {args.seed}")
fig.tight_layout()
fig.savefig(args.out, dpi=120)
print(f"wrote {args.out}")
