"""Rows of ``fuzz.csv`` and ``sweep.csv`` as Python values.

Each column has one type: whole numbers (``index``, ``seed``, counts) are ``int``,
``outcome``, ``via``, ``shapes`` and ``reason`` are ``str``, every other column is a
``float`` (Python's ``float`` parse is exact, so the values are the CSV's bit for bit).
An empty number (a scene that was not run) is ``None``.
"""

from __future__ import annotations

import csv
import io
from typing import Any, Dict, List, Optional

#: Columns of whole numbers.
INT_COLUMNS = frozenset(
    {"index", "seed", "obstacles", "column", "row", "contact_steps", "filter_interventions", "replans"}
)
#: Columns of text.
STR_COLUMNS = frozenset({"outcome", "via", "shapes", "reason"})


class Rows(List[Dict[str, Any]]):
    """A list of rows (one dict a CSV row, keys in the CSV's column order), with the
    CSV text they were read from (``.csv``, byte for byte the binary's file) and the
    column names (``.columns``)."""

    def __init__(self, rows: List[Dict[str, Any]], columns: List[str], text: str) -> None:
        super().__init__(rows)
        self.columns = columns
        self.csv = text

    def to_frame(self) -> Any:
        """The rows as a pandas DataFrame (needs pandas: ``pip install pandas``)."""
        try:
            import pandas as pd
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("frame=True needs pandas: pip install pandas") from e
        return pd.DataFrame(list(self), columns=self.columns)


def _value(column: str, field: str) -> Optional[Any]:
    if column in STR_COLUMNS:
        return field
    if field == "":
        return None
    if column in INT_COLUMNS:
        return int(field)
    return float(field)


def parse_rows(text: str) -> Rows:
    """The rows of a ``fuzz.csv`` or ``sweep.csv`` text."""
    reader = csv.reader(io.StringIO(text, newline=""))
    header = next(reader)
    rows = [{c: _value(c, f) for c, f in zip(header, record)} for record in reader]
    return Rows(rows, header, text)


def join_chunks(chunks: List[str]) -> str:
    """One CSV text from chunks that each start with the same header line."""
    if not chunks:
        return ""
    header = chunks[0].split("\n", 1)[0] + "\n"
    parts = [header]
    for c in chunks:
        head, _, body = c.partition("\n")
        if head + "\n" != header:
            raise RuntimeError("campaign chunks disagree on the CSV header")
        parts.append(body)
    return "".join(parts)
