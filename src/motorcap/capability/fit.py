"""The speed-accuracy fit ``d = a + c ρ²`` (optionally ``+ b ρ``) of a trials table.

Kept apart as in lmfit: :class:`SpeedAccuracyModel` (the equation), the parameters
it estimates, and :class:`SpeedAccuracyFit` (the result tables).  Ordinary least
squares per group (robot, mode, controller, mass error, distance) and per axis
(x, y, z, along the task direction).  ``pIp = 1 / |c|``, in 1/(m·s²) when ρ is in 1/s.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from motorcap.arrays import inverse_abs
from motorcap.exceptions import TableError
from motorcap.statistics import t_quantile
from motorcap.tables import Table, TableLike, numbers
from motorcap.trials.schema import ERROR_COLUMNS, FIT_AXES, GROUP_COLUMNS, analytic_columns, validate_trials


@dataclass(frozen=True)
class SpeedAccuracyModel:
    """``d = a + c ρ²``, or ``d = a + b ρ + c ρ²`` with ``linear_term``."""

    linear_term: bool = False

    @property
    def parameters(self) -> tuple[str, ...]:
        return ("a", "b", "c") if self.linear_term else ("a", "c")

    def design(self, rho: np.ndarray) -> np.ndarray:
        """Design matrix (m, p) for ρ (m,)."""
        cols = [np.ones_like(rho), rho, rho**2] if self.linear_term else [np.ones_like(rho), rho**2]
        return np.stack(cols, axis=-1)

    def evaluate(self, params: dict[str, float], rho: np.ndarray) -> np.ndarray:
        return np.asarray(params["a"] + params.get("b", 0.0) * rho + params["c"] * rho**2)


@dataclass(frozen=True)
class SpeedAccuracyFit:
    """Result of :func:`fit_speed_accuracy`.

    ``params``: one row per (group, axis): ``n``, ``a_m``, ``b_m_s``, ``c_m_s2``, their
    standard errors ``se_*`` and 95 % confidence half-widths ``ci95_*``, ``r2``,
    ``rmse_m``, ``pIp_per_m_s2`` (fitted), and where the table came from a model
    ``analytic_c_m_s2``, ``analytic_pIp_per_m_s2``, ``pIp_rel_diff``.
    ``residuals``: the trials table's rows with ``residual_{axis}_m`` columns.  Both are
    :class:`~motorcap.tables.Table` (``.to_pandas()`` gives a DataFrame).
    """

    model: SpeedAccuracyModel
    params: Table
    residuals: Table


def ols(X: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Ordinary least squares of ``y`` (m,) on the columns of ``X`` (m, p), columns scaled for
    conditioning: the estimates (p,), their standard errors (NaN without residual degrees of
    freedom), the residuals (m,) and the (centred) R²."""
    scale = np.abs(X).max(axis=0)
    scale[scale == 0] = 1.0
    beta_s, *_ = np.linalg.lstsq(X / scale, y, rcond=None)
    beta = beta_s / scale
    resid = y - X @ beta
    dof = X.shape[0] - X.shape[1]
    if dof > 0:
        sigma2 = float(resid @ resid) / dof
        cov = sigma2 * np.linalg.pinv((X / scale).T @ (X / scale)) / np.outer(scale, scale)
        se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    else:
        se = np.full(X.shape[1], np.nan)
    ss_tot = float(((y - y.mean()) ** 2).sum())
    r2 = 1.0 - float(resid @ resid) / ss_tot if ss_tot > 0 and dof > 0 else np.nan  # no residual: no R²
    return beta, se, resid, r2


def fit_speed_accuracy(table: TableLike, *, linear_term: bool = False,
                       group_by: Sequence[str] = GROUP_COLUMNS, axes: Sequence[str] = FIT_AXES,
                       source: str = "trials table") -> SpeedAccuracyFit:
    """Fit each group of ``table`` (trials schema; a :class:`~motorcap.tables.Table` or
    DataFrame) on each axis; see :class:`SpeedAccuracyFit`."""
    model = SpeedAccuracyModel(linear_term)
    table = validate_trials(table, source)
    keys = [g for g in group_by if g in table.columns]
    rows = []
    residuals = {axis: np.full(len(table), np.nan) for axis in axes}
    for key, index in table.groups(keys):
        rho = table["rho_per_s"][index]
        p = len(model.parameters)
        if np.unique(rho).size < p:
            raise TableError(source, f"group {dict(zip(keys, key, strict=True))} has {np.unique(rho).size} distinct "
                                     f"speeds; the fit needs at least {p}")
        X = model.design(rho)
        tcrit = t_quantile(0.975, len(rho) - p) if len(rho) > p else np.nan
        for axis in axes:
            y = table[ERROR_COLUMNS[axis]][index]
            beta, se, resid, r2 = ols(X, y)
            est = dict(zip(model.parameters, beta.tolist(), strict=True))
            err = dict(zip(model.parameters, se.tolist(), strict=True))
            row: dict[str, Any] = {str(k): v for k, v in zip(keys, key, strict=True)}
            row.update(axis=axis, n=len(y), a_m=est["a"], b_m_s=est.get("b", 0.0), c_m_s2=est["c"],
                       se_a_m=err["a"], se_b_m_s=err.get("b", np.nan), se_c_m_s2=err["c"],
                       ci95_a_m=tcrit * err["a"], ci95_c_m_s2=tcrit * err["c"], r2=r2,
                       rmse_m=float(np.sqrt(np.mean(resid**2))), pIp_per_m_s2=float(inverse_abs(est["c"])))
            ca, _, cc = analytic_columns(axis)
            if cc in table.columns:
                c_an = float(numbers(table[cc][index[:1]])[0])
                row.update(analytic_a_m=float(numbers(table[ca][index[:1]])[0]), analytic_c_m_s2=c_an,
                           analytic_pIp_per_m_s2=float(inverse_abs(c_an)))
                an = float(inverse_abs(c_an))
                row["pIp_rel_diff"] = float(row["pIp_per_m_s2"]) / an - 1.0 if np.isfinite(an) else np.nan
            rows.append(row)
            residuals[axis][index] = resid
    columns = {name: _values([row[name] for row in rows]) for name in rows[0]} if rows else {}
    return SpeedAccuracyFit(model, Table(columns),
                            table.with_columns({f"residual_{axis}_m": r for axis, r in residuals.items()}))


def _values(column: list[Any]) -> np.ndarray:
    """A column of Python values as an array: text (with None) as objects, numbers as numpy types them."""
    if any(isinstance(v, str) or v is None for v in column):
        return np.array(column, dtype=object)
    return np.asarray(column)
