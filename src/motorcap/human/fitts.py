"""Fitts' law analysis of human data (docs/method.md §7).

Input is a table of conditions (``distance_m``, ``width_m``, ``mt_s``, optional
``error_rate``) or of trials (the same plus ``endpoint_m``, the signed deviation of
the endpoint from the target centre along the movement; one row per movement).

Three forms of the index of difficulty (bits):

* ``fitts``: ``log2(2D / W)`` (Fitts 1954);
* ``shannon``: ``log2(D / W + 1)`` (MacKenzie);
* ``effective``: ``log2(De / We + 1)`` (ISO 9241-9), ``We = 4.133 SD`` of the endpoints,
  ``De = D + mean endpoint``; with error rates only, ``We = W · 2.066 / z(1 - err/2)``
  (``0.5089 W`` below 0.0049 % errors, MacKenzie 1992).

For each form: ``MT = a + b·ID`` with r², per-condition ``I_p = ID / MT``, their mean and
``1/b``; and the linear speed-accuracy relation of the paper's Eq. 7, ``We = a' + b'·D/MT``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motorcap.constraint.indices import index_of_difficulty as fitts_index
from motorcap.exceptions import TableError
from motorcap.statistics import line_fit, normal_quantile
from motorcap.tables import Table, TableLike, as_table, numbers
from motorcap.tables import length_values as _length

ID_FORMS = ("fitts", "shannon", "effective")
MIN_ERROR_RATE = 0.000049  # MacKenzie's floor for "no errors"


def read_human(table: TableLike, source: str = "human data") -> Table:
    """Conditions in SI (``distance_m, width_m, mt_s, n_trials, error_rate, de_m, we_m``; per
    trial ``distance_m, width_m, mt_s, n_trials, endpoint_mean_m, endpoint_sd_m, we_m, de_m,
    error_rate``) from a per-condition or per-trial table (a :class:`~motorcap.tables.Table` or
    DataFrame) with unit-tagged columns (``distance_in``/``amplitude_in``, ``width_mm``,
    ``mt_ms`` or ``mt_s``, ``error_pct`` or ``error_rate``, ``endpoint_in``...)."""
    if len(table) == 0:
        raise TableError(source, "no rows; give one row per condition (or per trial)")
    D = _length(table, ("distance", "amplitude"), source)
    W = _length(table, ("width",), source)
    mt_cols = [c for c in ("mt_s", "mt_ms") if c in table.columns]
    if len(mt_cols) != 1:
        raise TableError(source, "need exactly one movement-time column, mt_s or mt_ms" if not mt_cols
                         else "mixed units: mt_s, mt_ms; give one")
    mt = numbers(table[mt_cols[0]])
    if not np.all(np.isfinite(mt)):
        raise TableError(source, f"column {mt_cols[0]}: values must be finite numbers")
    mt = mt / 1000.0 if mt_cols[0] == "mt_ms" else mt
    assert D is not None and W is not None
    for name, v in (("distance", D), ("width", W), ("movement time", mt)):
        if np.any(v <= 0):
            row = int(np.flatnonzero(v <= 0)[0])
            raise TableError(source, f"{name} must be > 0 (row {row + 1})")
    err_cols = [c for c in ("error_rate", "error_pct") if c in table.columns]
    if len(err_cols) > 1:
        raise TableError(source, "mixed units: error_rate, error_pct; give one")
    err = None
    if err_cols:
        err = numbers(table[err_cols[0]])
        err = err / 100.0 if err_cols[0] == "error_pct" else err
        if not np.all((err >= 0) & (err < 1)):
            raise TableError(source, f"{err_cols[0]} must be in [0, 100 %)")
    endpoint = _length(table, ("endpoint",), source, required=False)
    if endpoint is not None:
        trials = Table({"distance_m": D, "width_m": W})
        keys, rows = zip(*trials.groups(["distance_m", "width_m"]), strict=True)
        if min(len(r) for r in rows) < 2:
            raise TableError(source, "per-trial data need at least two trials per (distance, width) condition")
        mean = np.array([endpoint[r].mean() for r in rows])
        sd = np.array([np.std(endpoint[r], ddof=1) for r in rows])
        Dc = np.array([k[0] for k in keys])
        return Table({"distance_m": Dc, "width_m": np.array([k[1] for k in keys]),
                      "mt_s": np.array([mt[r].mean() for r in rows]),
                      "n_trials": np.array([len(r) for r in rows], dtype=np.int64),
                      "endpoint_mean_m": mean, "endpoint_sd_m": sd, "we_m": 4.133 * sd, "de_m": Dc + mean,
                      "error_rate": np.full(len(rows), np.nan)})
    nan = np.full(len(mt), np.nan)
    we = nan if err is None else W * 2.066 / normal_quantile(1 - np.maximum(err, MIN_ERROR_RATE) / 2)
    return Table({"distance_m": D, "width_m": W, "mt_s": mt, "n_trials": nan,
                  "error_rate": nan if err is None else err, "de_m": D, "we_m": we})


def index_of_difficulty(conditions: TableLike, form: str) -> np.ndarray:
    """ID (bits) of each condition (m,) in the given form (see the module docstring)."""
    D, W = np.asarray(conditions["distance_m"]), np.asarray(conditions["width_m"])
    if form == "fitts":
        return fitts_index(D, W)
    if form == "shannon":
        return np.asarray(np.log2(D / W + 1))
    if form == "effective":
        we = np.asarray(conditions["we_m"])
        if np.isnan(we).any():
            raise TableError("human data", "the effective form needs endpoints (per-trial data) or error rates")
        return np.asarray(np.log2(np.asarray(conditions["de_m"]) / we + 1))
    raise TableError("ID form", f"unknown form {form!r}; valid: {', '.join(ID_FORMS)}")


@dataclass(frozen=True)
class FittsFit:
    """``MT = a + b·ID`` in one ID form: ``a_s``, ``b_s_per_bit``, ``r2``, ``ip_bits_per_s`` (n,)
    per condition, their mean, ``inverse_b_bits_per_s`` = 1/b, and ``throughput`` (mean of
    IDe/MT, the ISO summary, for the effective form)."""

    form: str
    a_s: float
    b_s_per_bit: float
    r2: float
    ids_bits: np.ndarray
    ip_bits_per_s: np.ndarray
    mean_ip_bits_per_s: float
    inverse_b_bits_per_s: float


@dataclass(frozen=True)
class SpeedAccuracyLine:
    """Eq. 7: ``We = a' + b'·D/MT``, ``a_m`` (m) and ``b_s`` (s), with r²."""

    a_m: float
    b_s: float
    r2: float


@dataclass(frozen=True)
class FittsAnalysis:
    conditions: Table
    fits: dict[str, FittsFit]
    speed_accuracy: SpeedAccuracyLine | None


def _line(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    return line_fit(x, y)


def analyse_fitts(conditions: TableLike, source: str = "human data") -> FittsAnalysis:
    """Regressions in every ID form the data allow, and Eq. 7 (needs effective widths), of the
    conditions :func:`read_human` gives (a :class:`~motorcap.tables.Table` or DataFrame)."""
    conditions = as_table(conditions)
    fits = {}
    mt = conditions["mt_s"]
    forms = [f for f in ID_FORMS if f != "effective" or not np.isnan(conditions["we_m"]).any()]
    for form in forms:
        ids = index_of_difficulty(conditions, form)
        if np.unique(np.round(ids, 12)).size < 2:
            raise TableError(source, f"fewer than two distinct indices of difficulty ({form}); a regression "
                                     "needs at least two")
        a, b, r2 = _line(ids, mt)
        ip = ids / mt
        fits[form] = FittsFit(form, a, b, r2, ids, ip, float(ip.mean()), 1.0 / b if b != 0 else np.inf)
    line = None
    if "effective" in forms:
        a, b, r2 = _line(conditions["distance_m"] / mt, conditions["we_m"])
        line = SpeedAccuracyLine(a, b, r2)
    return FittsAnalysis(conditions, fits, line)
