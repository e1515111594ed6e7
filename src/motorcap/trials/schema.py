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
import pandas as pd

from motorcap.exceptions import TableError

CORE_COLUMNS = ("trial", "robot", "mode", "controller", "mass_error", "distance_m", "width_m", "t_mt_s",
                "rho_per_s", "speed_m_per_s", "dx_m", "dy_m", "dz_m", "d_along_m", "direction_x",
                "direction_y", "direction_z")
FIT_AXES = ("x", "y", "z", "along")
ERROR_COLUMNS = {"x": "dx_m", "y": "dy_m", "z": "dz_m", "along": "d_along_m"}
GROUP_COLUMNS = ("robot", "mode", "controller", "label", "mass_error", "distance_m")


def analytic_columns(axis: str) -> tuple[str, str, str]:
    return f"analytic_a_{axis}_m", f"analytic_b_{axis}_m_s", f"analytic_c_{axis}_m_s2"


def validate_trials(table: pd.DataFrame, source: str = "trials table",
                    required: Iterable[str] = ("distance_m", "rho_per_s", "dx_m", "dy_m", "dz_m")) -> pd.DataFrame:
    """Check a trials table: required columns present, numeric, finite, ρ and D > 0.

    Returns the table with missing optional core columns filled (robot/mode/... as
    ``"unknown"``/NaN, ``d_along_m`` from x when no direction is given).
    """
    missing = [c for c in required if c not in table.columns]
    if missing:
        raise TableError(source, f"missing column(s) {', '.join(missing)}; a trials table needs "
                                 f"{', '.join(required)} (see motorcap.trials.schema)")
    if table.empty:
        raise TableError(source, "no rows")
    out = table.copy()
    for c in required:
        values = pd.to_numeric(out[c], errors="coerce")
        bad = ~np.isfinite(values.to_numpy(dtype=float))
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            raise TableError(source, f"column {c} row {row + 1}: {out[c].iloc[row]!r} is not a finite number")
        out[c] = values.astype(float)
    for c in ("distance_m", "rho_per_s"):
        if (out[c] <= 0).any():
            row = int(np.flatnonzero(out[c].to_numpy() <= 0)[0])
            raise TableError(source, f"column {c} row {row + 1}: must be > 0, got {out[c].iloc[row]}")
    for c, limit, what in (("distance_m", 1e3, "1 km"), ("rho_per_s", 1e6, "1e6 1/s"), ("dx_m", 1e3, "1 km"),
                           ("dy_m", 1e3, "1 km"), ("dz_m", 1e3, "1 km")):
        if c in required and (out[c].abs() > limit).any():
            row = int(np.flatnonzero(out[c].abs().to_numpy() > limit)[0])
            raise TableError(source, f"column {c} row {row + 1}: {out[c].iloc[row]:g} is beyond {what}; not a "
                                     "reaching trial (check the unit in the column name)")
    if "t_mt_s" in out.columns:
        t = pd.to_numeric(out["t_mt_s"], errors="coerce").to_numpy(dtype=float)
        off = np.flatnonzero(~np.isclose(t * out["rho_per_s"].to_numpy(), 1.0, rtol=1e-9, atol=0))
        if off.size:
            r = int(off[0])
            raise TableError(source, f"row {r + 1}: rho_per_s = {out['rho_per_s'].iloc[r]:g} but t_mt_s = "
                                     f"{t[r]:g}; they must agree (rho = 1/T_mt), or give only one")
    if "mode" in out.columns:
        bad = sorted(set(out["mode"].astype(str)) - {"quasi-static", "closed-loop", "measured"})
        if bad:
            raise TableError(source, f"column mode has {bad[0]!r}; valid: quasi-static, closed-loop, measured")
    for c, default in (("robot", "unknown"), ("mode", "measured"), ("controller", "unknown")):
        if c not in out.columns:
            out[c] = default
    if "mass_error" not in out.columns:
        out["mass_error"] = np.nan
    if "d_along_m" not in out.columns:
        if {"direction_x", "direction_y", "direction_z"} <= set(out.columns):
            u = out[["direction_x", "direction_y", "direction_z"]].to_numpy(dtype=float)
            out["d_along_m"] = np.einsum("ij,ij->i", out[["dx_m", "dy_m", "dz_m"]].to_numpy(dtype=float), u)
        else:
            out["d_along_m"] = out["dx_m"]
    return out
