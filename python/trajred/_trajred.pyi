"""Typed stubs of the native module ``trajred._trajred`` (Rust, PyO3).

Use it through ``trajred`` and ``trajred.campaign``; the shapes below are what the
native functions return before ``trajred`` wraps them.
"""

from os import PathLike
from typing import Any, Dict, List, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

class Scenario:
    """A validated scenario and the TOML text it was read from."""

    @staticmethod
    def builtin(name: str) -> Scenario:
        """The built-in scenario ``name``; ``ValueError`` for an unknown name."""
    @staticmethod
    def builtins() -> List[str]:
        """The names of the built-in two-link scenarios."""
    @staticmethod
    def chain_builtins() -> List[str]:
        """The names of the built-in scenarios of more than two links."""
    @staticmethod
    def from_file(path: Union[str, PathLike[str]]) -> Scenario:
        """The scenario file at ``path``; ``ValueError`` with the binary's message."""
    @staticmethod
    def from_toml(text: str) -> Scenario:
        """A scenario from TOML text; errors name the file ``<string>``."""
    @staticmethod
    def _restore(file: str, text: str) -> Scenario: ...
    def __reduce__(self) -> Tuple[Any, Tuple[str, str]]: ...
    def to_toml(self) -> str:
        """The TOML text the scenario was read from."""
    @property
    def name(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def file(self) -> str:
        """The name errors give the file: a path, ``NAME.toml`` or ``<string>``."""
    @property
    def duration_s(self) -> float: ...
    @property
    def dt_s(self) -> float: ...
    @property
    def samples(self) -> int: ...
    @property
    def links(self) -> int:
        """The arm's links: 2, or 3 to 6."""

def run(scenario: Scenario, **stress: Any) -> Dict[str, Any]:
    """``{"outcome": str, "summary_json": str, "csv": str, "samples": {column: array}}``."""

def plan(scenario: Scenario, **stress: Any) -> Dict[str, Any]:
    """``nu``, ``positions``, ``velocities``, ``effort``, ``clearance``, ``iterations``,
    ``converged``, ``goal``, ``blocked``."""

def dynamics(
    scenario: Scenario,
    q: Tuple[float, ...],
    dq: Tuple[float, ...],
    tau: Optional[Tuple[float, ...]] = None,
    gravity: Optional[float] = None,
) -> Dict[str, Any]:
    """``M``, ``b``, ``g``, ``qdd_analytic``, ``qdd_engine``, ``qdd_scheme`` (arrays),
    ``gravity_mps2``, ``dt_s``, ``json``."""

def fuzz(count: int, seed: int, threads: Optional[int] = None, progress: bool = True) -> str:
    """``fuzz.csv``'s text."""

def fuzz_check(count: int, seed: int) -> None: ...
def fuzz_range(seed: int, start: int, stop: int) -> str:
    """``fuzz.csv``'s header and the rows of scenes ``start..stop``."""

def fuzz_scene(seed: int, index: int) -> str: ...
def sweep(
    scenario: Scenario,
    spec: Dict[str, Any],
    range: Optional[Tuple[int, int]] = None,
    threads: Optional[int] = None,
    progress: bool = True,
    **stress: Any,
) -> str:
    """``sweep.csv``'s text (all placements, or those of ``range``)."""

def sweep_size(spec: Dict[str, Any], **stress: Any) -> int: ...
def _panic(message: str) -> None: ...

FloatArray = npt.NDArray[np.float64]
