"""Reading trials tables from CSV with clear errors."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from motorcap._io import input_problem
from motorcap.exceptions import TableError
from motorcap.trials.measured import normalize_measured
from motorcap.trials.schema import validate_trials


def read_csv(path: str | Path) -> pd.DataFrame:
    """A CSV file as a table (``#`` comments allowed), every failure a :class:`TableError`."""
    path = Path(path)
    problem = input_problem(path)
    if problem:
        raise TableError(str(path), problem)
    try:
        table = pd.read_csv(path, comment="#")
    except FileNotFoundError:
        raise TableError(str(path), "file not found") from None
    except IsADirectoryError:
        raise TableError(str(path), "is a directory, expected a CSV file") from None
    except pd.errors.EmptyDataError:
        raise TableError(str(path), "empty file") from None
    except (pd.errors.ParserError, UnicodeDecodeError, ValueError, OverflowError) as exc:
        raise TableError(str(path), f"not a readable CSV: {str(exc).splitlines()[0]}") from None
    dup = sorted({c.split(".")[0] for c in table.columns if _mangled(c, table.columns)})
    if dup:
        raise TableError(str(path), f"column {dup[0]!r} appears more than once; keep one")
    return table


def _mangled(name: str, columns: pd.Index) -> bool:
    """pandas renames a repeated column ``x`` to ``x.1``: is ``name`` such a repeat?"""
    base, dot, tail = name.rpartition(".")
    return bool(dot) and tail.isdigit() and base in columns


def read_trials(path: str | Path) -> pd.DataFrame:
    """A trials table from ``path`` (CSV, ``#`` comments allowed), validated.

    Tables written by motorcap are read as they are; anything else is read as measured
    trials with unit-tagged columns (:mod:`motorcap.trials.measured`)."""
    table = read_csv(path)
    if not {"distance_m", "rho_per_s", "dx_m", "dy_m", "dz_m"} <= set(table.columns) or "mode" not in table.columns:
        table = normalize_measured(table, str(path))
    return validate_trials(table, str(path))
