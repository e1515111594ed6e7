"""Built-in human data: Fitts (1954) reciprocal tapping, 1-oz stylus.

Source: P. M. Fitts, J. Exp. Psychol. 47(6):381-391, 1954, Table 1, as reproduced by
I. S. MacKenzie (PhD thesis, 1991, ch. 2, Table 1).  16 conditions (W, A, MT, error %).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from motorcap.exceptions import InvalidParameterError, UnknownNameError
from motorcap.human.fitts import read_human
from motorcap.tables import Table, read_table
from motorcap.units import INCH

DATASETS = {"fitts1954-1oz": "fitts1954_tapping_1oz.csv"}


def load_dataset(name: str) -> Table:
    """A built-in dataset as a table in SI: ``width_m``, ``distance_m``, ``mt_s``, ``error_rate``
    (fraction), after the original ``width_in``, ``amplitude_in``, ``mt_ms``, ``error_pct``."""
    if name not in DATASETS:
        raise UnknownNameError("dataset", name, sorted(DATASETS))
    with resources.as_file(resources.files("motorcap.human.data").joinpath(DATASETS[name])) as path:
        raw = read_table(path)
    return raw.with_columns({"width_m": raw["width_in"] * INCH, "distance_m": raw["amplitude_in"] * INCH,
                             "mt_s": raw["mt_ms"] / 1000.0, "error_rate": raw["error_pct"] / 100.0})


DEFAULT_DATASET = "fitts1954-1oz"


MAX_HUMAN_ROWS = 1_000_000  # human trials or conditions in one file

def human_conditions(csv: str | Path | None = None, dataset: str | None = None) -> tuple[Table, str]:
    """The human conditions (:func:`motorcap.human.fitts.read_human`) of a CSV file or a built-in
    dataset (default :data:`DEFAULT_DATASET`), and where they came from."""
    if csv and dataset:
        raise InvalidParameterError("--human/--dataset", (csv, dataset), "give one of them")
    if csv:
        return read_human(read_table(csv, max_rows=MAX_HUMAN_ROWS), str(csv)), str(csv)
    name = dataset or DEFAULT_DATASET
    raw = load_dataset(name)
    return read_human(raw.select(["width_in", "amplitude_in", "mt_ms", "error_pct"]), name), name
