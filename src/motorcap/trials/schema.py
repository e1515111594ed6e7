"""The trials table: one row per trial, SI units in the column names.

Every mode (``quasi-static``, ``closed-loop``, ``measured``) writes the same core
columns; the speed-accuracy fit and everything after it read only these.

=========================  ===========================================================
column                     meaning
=========================  ===========================================================
``trial``                  row number (int)
``robot``                  robot name
``mode``                   ``quasi-static`` | ``closed-loop`` | ``measured``
``controller``             ``pd-feedforward`` | ``computed-torque`` | free text
``mass_error``             relative mass error δ of the actual robot (-0.01 = -1 %)
``distance_m``             D, start to target G, m
``width_m``                human target width W of the Fitts condition, m (NaN if none)
``t_mt_s``                 movement time T_mt, s
``rho_per_s``              ρ = 1 / T_mt, 1/s
``speed_m_per_s``          D / T_mt, m/s
``dx_m, dy_m, dz_m``       signed end-effector error at G, d = p_actual - p_desired, m
``d_along_m``              d · u, the error along the task direction u, m
``direction_x/_y/_z``      the task direction u (unit)
=========================  ===========================================================

Model-based modes add the analytic coefficients of ``d = a + b ρ + c ρ²`` of their
group (:mod:`motorcap.constraint`), per axis ``x, y, z, along``:
``analytic_a_{axis}_m``, ``analytic_b_{axis}_m_s``, ``analytic_c_{axis}_m_s2``.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from motorcap.exceptions import TableError
from motorcap.tables import Table, TableLike, as_table, numbers, numeric_column, text_values

CORE_COLUMNS = ("trial", "robot", "mode", "controller", "mass_error", "distance_m", "width_m", "t_mt_s",
                "rho_per_s", "speed_m_per_s", "dx_m", "dy_m", "dz_m", "d_along_m", "direction_x",
                "direction_y", "direction_z")
FIT_AXES = ("x", "y", "z", "along")
ERROR_COLUMNS = {"x": "dx_m", "y": "dy_m", "z": "dz_m", "along": "d_along_m"}
GROUP_COLUMNS = ("robot", "mode", "controller", "label", "mass_error", "distance_m")


def analytic_columns(axis: str) -> tuple[str, str, str]:
    return f"analytic_a_{axis}_m", f"analytic_b_{axis}_m_s", f"analytic_c_{axis}_m_s2"


def validate_trials(table: TableLike, source: str = "trials table",
                    required: Iterable[str] = ("distance_m", "rho_per_s", "dx_m", "dy_m", "dz_m")) -> Table:
    """Check a trials table (a :class:`~motorcap.tables.Table` or DataFrame): required columns
    present, numeric, finite, ρ and D > 0.

    Returns the table with the required columns as floats and missing optional core columns
    filled (robot/mode/... as ``"unknown"``/NaN, ``d_along_m`` from x when no direction is given).
    """
    table = as_table(table)
    required = tuple(required)
    missing = [c for c in required if c not in table.columns]
    if missing:
        raise TableError(source, f"missing column(s) {', '.join(missing)}; a trials table needs "
                                 f"{', '.join(required)} (see motorcap.trials.schema)")
    if len(table) == 0:
        raise TableError(source, "no rows")
    numeric = [*required, *(c for c in ("d_along_m",) if c in table and c not in required)]  # the fit reads it too
    values = {c: numeric_column(table, c, source) for c in numeric}
    for c in ("distance_m", "rho_per_s"):
        if c in values and (values[c] <= 0).any():
            row = int(np.flatnonzero(values[c] <= 0)[0])
            raise TableError(source, f"column {c} row {row + 1}: must be > 0, got {values[c][row]}")
    for c, limit, what in (("distance_m", 1e3, "1 km"), ("rho_per_s", 1e6, "1e6 1/s"), ("dx_m", 1e3, "1 km"),
                           ("dy_m", 1e3, "1 km"), ("dz_m", 1e3, "1 km")):
        if c in values and (np.abs(values[c]) > limit).any():
            row = int(np.flatnonzero(np.abs(values[c]) > limit)[0])
            raise TableError(source, f"column {c} row {row + 1}: {values[c][row]:g} is beyond {what}; not a "
                                     "reaching trial (check the unit in the column name)")
    out: Table = table.with_columns(values)
    if "t_mt_s" in out.columns:
        t, rho = numbers(out["t_mt_s"]), numbers(out["rho_per_s"])
        off = np.flatnonzero(~np.isclose(t * rho, 1.0, rtol=1e-9, atol=0))
        if off.size:
            r = int(off[0])
            raise TableError(source, f"row {r + 1}: rho_per_s = {rho[r]:g} but t_mt_s = "
                                     f"{t[r]:g}; they must agree (rho = 1/T_mt), or give only one")
    if "mode" in out.columns:
        bad = sorted(set(text_values(out["mode"])) - {"quasi-static", "closed-loop", "measured"})
        if bad:
            raise TableError(source, f"column mode has {bad[0]!r}; valid: quasi-static, closed-loop, measured")
    defaults: dict[str, object] = {c: v for c, v in (("robot", "unknown"), ("mode", "measured"),
                                                     ("controller", "unknown"), ("mass_error", np.nan))
                                   if c not in out.columns}
    out = out.with_columns(defaults) if defaults else out
    if "d_along_m" not in out.columns:
        d = np.stack([out[c] for c in ("dx_m", "dy_m", "dz_m")], axis=-1)
        if {"direction_x", "direction_y", "direction_z"} <= set(out.columns):
            u = np.stack([numbers(out[c]) for c in ("direction_x", "direction_y", "direction_z")], axis=-1)
            out = out.with_columns({"d_along_m": np.einsum("ij,ij->i", d, u)})
        else:
            out = out.with_columns({"d_along_m": out["dx_m"]})
    return out
