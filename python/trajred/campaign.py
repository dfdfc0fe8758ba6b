"""Fuzz and sweep campaigns as Ray tasks: on a local Ray, or on a Ray cluster.

``campaign.fuzz(count, seed)`` gives the same rows, byte for byte, as
``trajred.fuzz(count, seed)``: each scene follows from ``(seed, index)`` alone, so the
index range is cut into chunks, each chunk is one Ray task that runs its scenes one
after the other and returns its rows of ``fuzz.csv``, and the rows are put back in index
order. Tasks get only plain values (seeds, index ranges, scenario text), never Rust
objects. ``campaign.sweep`` does the same with a sweep's placements.

``address=None``: a Ray already started with ``ray.init`` is used as it is; otherwise a
local Ray is started (``ray.init(num_cpus=num_cpus, include_dashboard=False)``) and shut
down when the campaign ends. ``address="auto"`` or ``"ray://HOST:10001"``: a cluster,
every node of which must have trajred installed (``pip install ./python`` there, or a
``runtime_env``). Progress goes to standard error as a counter of finished scenes.

Ray is an optional extra: ``pip install './python[ray]'``.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any, Callable, List, Optional, Sequence, Tuple

from . import _trajred
from ._rows import Rows, join_chunks, parse_rows

RAY_MISSING = (
    "trajred.campaign needs Ray, an optional extra: pip install './python[ray]' "
    "(from the trajred repository), or pip install 'ray>=2.9'"
)

#: The most scenes one task runs (a task returns its rows at its end).
MAX_CHUNK = 1000


def _ray() -> Any:
    try:
        import ray
    except ImportError as e:
        raise ImportError(RAY_MISSING) from e
    return ray


def _fuzz_chunk(seed: int, start: int, stop: int) -> str:
    return _trajred.fuzz_range(seed, start, stop)


def _sweep_chunk(file: str, text: str, spec: dict, stress: dict, start: int, stop: int) -> str:
    scenario = _trajred.Scenario._restore(file, text)
    return _trajred.sweep(scenario, spec, (start, stop), None, False, **stress)


def chunk_ranges(count: int, chunks: int) -> List[Tuple[int, int]]:
    """``chunks`` contiguous index ranges covering ``0..count``, sizes within one."""
    chunks = max(1, min(chunks, count))
    return [(k * count // chunks, (k + 1) * count // chunks) for k in range(chunks)]


def _default_chunks(ray: Any, count: int) -> int:
    cpus = int(ray.cluster_resources().get("CPU", 1))
    return max(4 * cpus, math.ceil(count / MAX_CHUNK))


def _campaign(
    count: int,
    task: Callable[..., str],
    args: Callable[[int, int], Sequence[Any]],
    address: Optional[str],
    chunks: Optional[int],
    num_cpus: Optional[int],
    progress: bool,
) -> str:
    ray = _ray()
    started = False
    if not ray.is_initialized():
        if address is None:
            ray.init(num_cpus=num_cpus, include_dashboard=False)
        else:
            ray.init(address=address)
        started = True
    try:
        remote = ray.remote(num_cpus=1)(task)
        ranges = chunk_ranges(count, chunks or _default_chunks(ray, count))
        refs = [remote.remote(*args(a, b)) for a, b in ranges]
        size = {ref: b - a for ref, (a, b) in zip(refs, ranges)}
        pending, done, clock = list(refs), 0, time.monotonic()
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            done += sum(size[r] for r in ready)
            if progress:
                sys.stderr.write(
                    f"\rtrajred campaign: {done}/{count} scenes, "
                    f"{time.monotonic() - clock:.1f} s"
                )
                sys.stderr.flush()
        if progress:
            sys.stderr.write("\n")
        return join_chunks(ray.get(refs))
    finally:
        if started:
            ray.shutdown()


def fuzz(
    count: int = 200,
    seed: int = 0,
    *,
    address: Optional[str] = None,
    chunks: Optional[int] = None,
    num_cpus: Optional[int] = None,
    progress: bool = True,
    frame: bool = False,
) -> Rows:
    """``trajred.fuzz(count, seed)`` as Ray tasks: the same rows.

    ``chunks``: the number of tasks (default: four per CPU of the Ray, and at most
    1000 scenes a task). ``num_cpus``: the CPUs of a local Ray started here (default:
    every core). ``frame=True`` returns a pandas DataFrame.
    """
    _trajred.fuzz_check(count, seed)
    _ray()
    text = _campaign(
        count,
        _fuzz_chunk,
        lambda a, b: (seed, a, b),
        address,
        chunks,
        num_cpus,
        progress,
    )
    rows = parse_rows(text)
    return rows.to_frame() if frame else rows


def sweep(
    scenario: Optional[_trajred.Scenario] = None,
    *,
    grid: Optional[Tuple[int, int]] = None,
    span: Optional[Tuple[float, float]] = None,
    radii: Optional[Sequence[float]] = None,
    seed: Optional[int] = None,
    address: Optional[str] = None,
    chunks: Optional[int] = None,
    num_cpus: Optional[int] = None,
    progress: bool = True,
    frame: bool = False,
    **stress: Any,
) -> Rows:
    """``trajred.sweep(...)`` as Ray tasks: the same rows. Arguments as for
    :func:`trajred.sweep` and :func:`fuzz`."""
    from . import Scenario, sweep_spec

    base = scenario if scenario is not None else Scenario.builtin("free")
    spec = sweep_spec(grid, span, radii, seed)
    count = _trajred.sweep_size(spec, **stress)
    _trajred.sweep(base, spec, (0, 0), None, False, **stress)  # bad stress: ValueError now
    _ray()
    file, text = base.file, base.to_toml()
    text = _campaign(
        count,
        _sweep_chunk,
        lambda a, b: (file, text, spec, dict(stress), a, b),
        address,
        chunks,
        num_cpus,
        progress,
    )
    rows = parse_rows(text)
    return rows.to_frame() if frame else rows
