"""`campaign.fuzz` on a local Ray equals `fuzz` (skips, saying so, without Ray)."""

from __future__ import annotations

import importlib.util
import sys

import pytest

import trajred
from trajred import campaign

HAVE_RAY = importlib.util.find_spec("ray") is not None


def test_without_ray_the_campaign_says_how_to_get_it(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    with pytest.raises(ImportError, match=r"pip install './python\[ray\]'"):
        campaign.fuzz(4, 1)


@pytest.fixture(scope="module")
def local_ray():
    if not HAVE_RAY:
        print("ray is not installed: the campaign tests skip (pip install './python[ray]')")
        pytest.skip("ray is not installed (pip install './python[ray]')")
    import os
    import tempfile

    import ray

    # A short folder: Ray's socket paths must stay under ~107 characters.
    os.environ.setdefault("RAY_TMPDIR", tempfile.mkdtemp(prefix="ray"))
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


def test_campaign_fuzz_equals_fuzz(local_ray) -> None:
    seed = 11
    expected = trajred.fuzz(40, seed, progress=False)
    got = campaign.fuzz(40, seed, chunks=7)
    assert got.csv == expected.csv
    assert got == expected


def test_campaign_sweep_equals_sweep(local_ray) -> None:
    expected = trajred.sweep(grid=(3, 2), seed=2, progress=False, q_noise=1e-4)
    got = campaign.sweep(grid=(3, 2), seed=2, chunks=4, q_noise=1e-4)
    assert got.csv == expected.csv
