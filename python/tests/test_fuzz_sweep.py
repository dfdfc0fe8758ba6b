"""`fuzz` and `sweep` rows equal the binary's `fuzz.csv` and `sweep.csv`; chunks of
index ranges put together give the same text (what the Ray campaign relies on)."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import trajred
from trajred import Scenario, _trajred
from trajred._rows import join_chunks, parse_rows
from trajred.campaign import chunk_ranges

COUNT, SEED = 12, 5


def test_fuzz_equals_cli(cli, tmp_path: Path) -> None:
    cli.run(["fuzz", "--count", str(COUNT), "--seed", str(SEED), "--out", str(tmp_path)], ok=[0, 1])
    text = (tmp_path / "fuzz.csv").read_text()
    rows = trajred.fuzz(COUNT, SEED, progress=False)
    assert rows.csv == text
    assert rows == parse_rows(text)
    assert [r["index"] for r in rows] == list(range(COUNT))
    assert all(isinstance(r["seed"], int) and isinstance(r["outcome"], str) for r in rows)


def test_fuzz_chunks_equal_the_whole() -> None:
    whole = trajred.fuzz(COUNT, SEED, threads=1, progress=False).csv
    parts = [_trajred.fuzz_range(SEED, a, b) for a, b in chunk_ranges(COUNT, 5)]
    assert join_chunks(parts) == whole


def test_sweep_equals_cli(cli, tmp_path: Path) -> None:
    cli.run(["sweep", "--grid", "3x2", "--radius", "0.04", "--seed", "3", "--out", str(tmp_path)], ok=[0, 1])
    text = (tmp_path / "sweep.csv").read_text()
    rows = trajred.sweep(grid=(3, 2), radii=[0.04], seed=3, progress=False)
    assert rows.csv == text
    assert len(rows) == 6 and rows[0]["radius_m"] == 0.04
    spec = trajred.sweep_spec((3, 2), None, [0.04], 3)
    base = Scenario.builtin("free")
    parts = [_trajred.sweep(base, spec, (a, b), None, False) for a, b in chunk_ranges(6, 4)]
    assert join_chunks(parts) == text


def test_sweep_stress_equals_cli(cli, tmp_path: Path) -> None:
    cli.run(["sweep", "--grid", "2x1", "--paper", "--hold", "0.2", "--out", str(tmp_path)], ok=[0, 1])
    rows = trajred.sweep(grid=(2, 1), paper=True, hold=0.2, progress=False)
    assert rows.csv == (tmp_path / "sweep.csv").read_text()


def test_gil_is_released_while_rust_runs() -> None:
    """While a fuzz runs in another thread, this thread keeps running: the longest
    pause between its clock readings is a small part of the fuzz's time."""
    done = threading.Event()

    def work() -> None:
        trajred.fuzz(6, 2, threads=1, progress=False)
        done.set()

    t = threading.Thread(target=work)
    start = time.perf_counter()
    t.start()
    last, gap = time.perf_counter(), 0.0
    while not done.is_set():
        now = time.perf_counter()
        gap, last = max(gap, now - last), now
    t.join()
    total = time.perf_counter() - start
    assert total > 0.05
    assert gap < 0.5 * total, f"the main thread stalled {gap:.3f} s of {total:.3f} s"
