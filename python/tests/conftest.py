"""Shared fixtures: the `trajred` binary the Python results are compared with.

The binary is found through the environment variable ``TRAJRED_BIN`` (``.ci/run`` sets
it to ``target/release/trajred``); without it, the comparisons skip and say why.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path
from typing import List, Optional

import pytest


class Cli:
    """Runs the binary."""

    def __init__(self, path: str) -> None:
        self.path = path

    def run(self, args: List[str], ok: Optional[List[int]] = None) -> subprocess.CompletedProcess:
        p = subprocess.run([self.path, *args], capture_output=True, text=True)
        if ok is not None and p.returncode not in ok:
            raise AssertionError(f"trajred {' '.join(args)}: exit {p.returncode}\n{p.stderr}")
        return p

    def error(self, args: List[str]) -> str:
        """The one-line message of a failing command (after `trajred: error: `)."""
        p = self.run(args)
        assert p.returncode != 0, f"trajred {' '.join(args)} did not fail"
        lines = p.stderr.strip().splitlines()
        assert len(lines) == 1, p.stderr
        prefix = "trajred: error: "
        assert lines[0].startswith(prefix), lines[0]
        return lines[0][len(prefix):]


@pytest.fixture(scope="session")
def cli() -> Cli:
    path = os.environ.get("TRAJRED_BIN")
    if not path:
        pytest.skip("TRAJRED_BIN is not set (the `trajred` binary to compare with; .ci/run sets it)")
    if not Path(path).is_file():
        pytest.skip(f"TRAJRED_BIN={path} is not a file (build it: cargo build --release)")
    return Cli(path)
