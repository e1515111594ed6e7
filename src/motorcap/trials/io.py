"""Reading trials tables from CSV with clear errors."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from motorcap.exceptions import TableError
from motorcap.trials.measured import normalize_measured
from motorcap.trials.schema import validate_trials


def read_csv(path: str | Path) -> pd.DataFrame:
    """A CSV file as a table (``#`` comments allowed), every failure a :class:`TableError`."""
    path = Path(path)
    try:
        return pd.read_csv(path, comment="#")
    except FileNotFoundError:
        raise TableError(str(path), "file not found") from None
    except IsADirectoryError:
        raise TableError(str(path), "is a directory, expected a CSV file") from None
    except pd.errors.EmptyDataError:
        raise TableError(str(path), "empty file") from None
    except (pd.errors.ParserError, UnicodeDecodeError, ValueError) as exc:
        raise TableError(str(path), f"not a readable CSV: {str(exc).splitlines()[0]}") from None


def read_trials(path: str | Path) -> pd.DataFrame:
    """A trials table from ``path`` (CSV, ``#`` comments allowed), validated.

    Tables written by motorcap are read as they are; anything else is read as measured
    trials with unit-tagged columns (:mod:`motorcap.trials.measured`)."""
    table = read_csv(path)
    if not {"distance_m", "rho_per_s", "dx_m", "dy_m", "dz_m"} <= set(table.columns) or "mode" not in table.columns:
        table = normalize_measured(table, str(path))
    return validate_trials(table, str(path))
