"""Reading trials tables from CSV with clear errors (validated against :mod:`.schema`)."""

from __future__ import annotations

from pathlib import Path

from motorcap.tables import Table, read_table
from motorcap.trials.measured import normalize_measured
from motorcap.trials.schema import validate_trials


def read_trials(path: str | Path) -> Table:
    """A trials table from ``path`` (CSV, ``#`` comments allowed), validated.

    Tables written by motorcap are read as they are; anything else is read as measured
    trials with unit-tagged columns (:mod:`motorcap.trials.measured`)."""
    table = read_table(path)
    if not {"distance_m", "rho_per_s", "dx_m", "dy_m", "dz_m"} <= set(table.columns) or "mode" not in table.columns:
        table = normalize_measured(table, str(path))
    return validate_trials(table, str(path))
