"""Built-in human data: Fitts (1954) reciprocal tapping, 1-oz stylus.

Source: P. M. Fitts, J. Exp. Psychol. 47(6):381-391, 1954, Table 1, as reproduced by
I. S. MacKenzie (PhD thesis, 1991, ch. 2, Table 1).  16 conditions (W, A, MT, error %).
"""

from __future__ import annotations

from importlib import resources

import pandas as pd

from motorcap.exceptions import UnknownNameError
from motorcap.units import INCH

DATASETS = {"fitts1954-1oz": "fitts1954_tapping_1oz.csv"}


def load_dataset(name: str) -> pd.DataFrame:
    """A built-in dataset as a table in SI: ``width_m``, ``distance_m``, ``mt_s``, ``error_rate``
    (fraction), plus the original ``width_in``, ``amplitude_in``, ``mt_ms``, ``error_pct``."""
    if name not in DATASETS:
        raise UnknownNameError("dataset", name, sorted(DATASETS))
    with resources.files("motorcap.human.data").joinpath(DATASETS[name]).open("r", encoding="utf-8") as fh:
        raw = pd.read_csv(fh, comment="#")
    out = raw.copy()
    out["width_m"] = raw["width_in"] * INCH
    out["distance_m"] = raw["amplitude_in"] * INCH
    out["mt_s"] = raw["mt_ms"] / 1000.0
    out["error_rate"] = raw["error_pct"] / 100.0
    return out
