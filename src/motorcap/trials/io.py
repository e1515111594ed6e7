"""Reading trials tables from CSV with clear errors."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from motorcap.exceptions import TableError
from motorcap.trials.schema import validate_trials


def read_trials(path: str | Path) -> pd.DataFrame:
    """A trials table from ``path`` (CSV, ``#`` comments allowed), validated."""
    path = Path(path)
    try:
        table = pd.read_csv(path, comment="#")
    except FileNotFoundError:
        raise TableError(str(path), "file not found") from None
    except IsADirectoryError:
        raise TableError(str(path), "is a directory, expected a CSV file") from None
    except pd.errors.EmptyDataError:
        raise TableError(str(path), "empty file") from None
    except (pd.errors.ParserError, UnicodeDecodeError, ValueError) as exc:
        raise TableError(str(path), f"not a readable CSV: {str(exc).splitlines()[0]}") from None
    return validate_trials(table, str(path))
