"""Benchmark (not a test): `campaign.fuzz(COUNT, SEED)` on 1 and on 2 Ray workers.

    python python/benches/campaign.py [--count 400] [--seed 1]

For each worker count: `ray.init(num_cpus=W)`, one small warm-up campaign (so the
workers exist and have imported trajred), then the timed campaign; then the same fuzz
in one process on one thread (`trajred.fuzz(..., threads=1)`), which gives the time a
scene takes and what a campaign of 10^6 scenes costs. Every campaign's rows are checked
against the single-process rows. docs/python.md keeps the numbers.
"""

import argparse
import os
import time

import ray

import trajred
from trajred import campaign

p = argparse.ArgumentParser()
p.add_argument("--count", type=int, default=400)
p.add_argument("--seed", type=int, default=1)
p.add_argument("--workers", default="1,2")
args = p.parse_args()

start = time.perf_counter()
cpu = time.process_time()
single = trajred.fuzz(args.count, args.seed, threads=1, progress=False)
one_thread = time.perf_counter() - start
# CPU time, not wall time: on a shared machine the wall time counts other processes too.
per_scene = (time.process_time() - cpu) / args.count
print(f"trajred.fuzz({args.count}, {args.seed}, threads=1): {one_thread:.2f} s wall, "
      f"{per_scene * args.count:.2f} s CPU, {per_scene * 1e3:.1f} ms CPU a scene; "
      f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")

times = {}
for w in (int(x) for x in args.workers.split(",")):
    ray.init(num_cpus=w, include_dashboard=False, log_to_driver=False)
    campaign.fuzz(2 * w, args.seed + 1, chunks=2 * w, progress=False)  # warm-up
    t = time.perf_counter()
    rows = campaign.fuzz(args.count, args.seed, progress=False)
    times[w] = time.perf_counter() - t
    ray.shutdown()
    assert rows.csv == single.csv, "the campaign's rows differ from trajred.fuzz's"
    print(f"campaign.fuzz({args.count}, {args.seed}) on {w} worker(s): {times[w]:.2f} s "
          f"(rows equal trajred.fuzz's); load average {os.getloadavg()[0]:.1f}")

if 1 in times and 2 in times:
    print(f"2 workers / 1 worker: {times[2] / times[1]:.2f}x the time")
hours = per_scene * 1e6 / 3600
print(f"10^6 scenes at {per_scene * 1e3:.1f} ms CPU a scene: {hours:.1f} core-hours "
      f"({hours / 64:.2f} h on 64 cores)")
