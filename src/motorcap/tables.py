"""Tables from CSV files: read with one clear error per problem, columns with units in their names.

A length column carries its unit in its name (``distance_m``, ``width_mm``, ``amplitude_in``);
motorcap converts it to metres once, here, and refuses mixed units.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from motorcap._io import input_problem
from motorcap.exceptions import TableError
from motorcap.units import INCH


def read_csv(path: str | Path, max_rows: int | None = None) -> pd.DataFrame:
    """A CSV file as a table (``#`` comments allowed), every failure a :class:`TableError`;
    with ``max_rows``, a file that holds more rows is refused, estimated from its size before
    it is read and checked while reading."""
    path = Path(path)
    problem = input_problem(path)
    if problem:
        raise TableError(str(path), problem)
    if max_rows is not None:
        estimate = _estimated_rows(path)
        if estimate > 1.2 * max_rows:
            raise TableError(str(path), f"about {estimate:,.0f} rows, more than the {max_rows:,} this table may hold; "
                                        "give the per-condition means (or a sample) instead")
    try:
        table = pd.read_csv(path, comment="#", nrows=None if max_rows is None else max_rows + 1)
    except FileNotFoundError:
        raise TableError(str(path), "file not found") from None
    except IsADirectoryError:
        raise TableError(str(path), "is a directory, expected a CSV file") from None
    except pd.errors.EmptyDataError:
        raise TableError(str(path), "empty file") from None
    except (pd.errors.ParserError, UnicodeDecodeError, ValueError, OverflowError) as exc:
        raise TableError(str(path), f"not a readable CSV: {str(exc).splitlines()[0]}") from None
    if max_rows is not None and len(table) > max_rows:
        raise TableError(str(path), f"more than {max_rows:,} rows; give the per-condition means (or a sample) instead")
    dup = sorted({c.split(".")[0] for c in table.columns if _mangled(c, table.columns)})
    if dup:
        raise TableError(str(path), f"column {dup[0]!r} appears more than once; keep one")
    return table


def _estimated_rows(path: Path, sample: int = 1 << 16) -> float:
    """Rows of a text file from its size and the line length of its first ``sample`` bytes."""
    size = path.stat().st_size
    try:
        with path.open("rb") as fh:
            head = fh.read(sample)
    except OSError:
        return 0.0
    lines = head.count(b"\n")
    return size / (len(head) / lines) if lines else 1.0


def _mangled(name: str, columns: pd.Index) -> bool:
    """pandas renames a repeated column ``x`` to ``x.1``: is ``name`` such a repeat?"""
    base, dot, tail = name.rpartition(".")
    return bool(dot) and tail.isdigit() and base in columns


LENGTH_UNITS = {"m": 1.0, "mm": 1e-3, "in": INCH}


def length_column(table: pd.DataFrame, stems: tuple[str, ...], source: str, required: bool = True) -> str | None:
    """The one column giving a length under any of ``stems`` in any unit (``distance_in``...),
    or None; two (mixed units) or none (when required) are errors."""
    present = [f"{s}_{u}" for s in stems for u in LENGTH_UNITS if f"{s}_{u}" in table.columns]
    if len(present) > 1:
        raise TableError(source, f"mixed units: {', '.join(present)}; give one")
    if not present:
        if required:
            raise TableError(source, f"missing column {stems[0]}_m (or {stems[0]}_mm, {stems[0]}_in)")
        return None
    return present[0]


def length_values(table: pd.DataFrame, stems: tuple[str, ...], source: str,
                  required: bool = True) -> np.ndarray | None:
    """That column's values in metres (finite), or None."""
    col = length_column(table, stems, source, required)
    if col is None:
        return None
    return numeric_column(table, col, source) * LENGTH_UNITS[col.rsplit("_", 1)[1]]


def one_unit(table: pd.DataFrame, stem: str, source: str, required: bool = True) -> str | None:
    col = length_column(table, (stem,), source, required)
    return None if col is None else col.rsplit("_", 1)[1]


def numeric_column(table: pd.DataFrame, col: str, source: str) -> np.ndarray:
    values = pd.to_numeric(table[col], errors="coerce").to_numpy(dtype=float)
    bad = ~np.isfinite(values)
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raw = table[col].iloc[row]
        shown = "an empty cell or NaN" if pd.isna(raw) else repr(raw.item() if isinstance(raw, np.generic) else raw)
        raise TableError(source, f"column {col} row {row + 1}: {shown} is not a finite number")
    return values
