"""Measured trials from real robots: unit-tagged CSV columns, and joint logs to errors at G.

A measured trials CSV has one row per trial and these columns (units by name):

* distance: ``distance_m`` | ``distance_mm`` | ``distance_in``
* speed: ``t_mt_s`` | ``mt_ms`` | ``rho_per_s`` (one of them)
* errors at G, all three in one unit: ``dx_m, dy_m, dz_m`` | ``dx_mm, ...`` | ``dx_in, ...``
* optional: ``label`` (grouped on), ``robot``, ``mass_error``, ``width_m|_mm|_in``,
  ``direction_x, direction_y, direction_z``.

A joint log (:func:`errors_from_joint_log`) has ``t_s``, ``q_des_1..q_des_n`` and
``q_meas_1..q_meas_n`` (rad), optional ``trial``, and per trial ``distance_*`` and
``t_mt_s`` (or ``mt_ms``) as above.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from motorcap.exceptions import TableError
from motorcap.tables import LENGTH_UNITS, Table, TableLike, as_table, numeric_column, one_unit, text_values

if TYPE_CHECKING:
    import pandas as pd

    from motorcap.robots.model import Robot


def normalize_measured(table: TableLike, source: str = "measured trials") -> Table:
    """A measured table (a :class:`~motorcap.tables.Table` or DataFrame) in the trials schema
    (SI): ``distance_m``, ``t_mt_s``, ``rho_per_s``, ``dx_m, dy_m, dz_m`` (the non-SI source
    columns are replaced); ``mode = measured`` unless given."""
    table = as_table(table)
    new: dict[str, np.ndarray] = {}
    u = one_unit(table, "distance", source)
    new["distance_m"] = numeric_column(table, f"distance_{u}", source) * LENGTH_UNITS[str(u)]
    speed = [c for c in ("t_mt_s", "mt_ms", "rho_per_s") if c in table.columns]
    if not speed:
        raise TableError(source, "missing a speed column: t_mt_s, mt_ms or rho_per_s")
    if len(speed) > 1 and not {"t_mt_s", "rho_per_s"} >= set(speed):
        raise TableError(source, f"mixed units: {', '.join(speed)}; give one of t_mt_s, mt_ms, rho_per_s")
    first = speed[0]
    x = numeric_column(table, first, source)
    if np.any(x <= 0):
        row = int(np.flatnonzero(x <= 0)[0])
        raise TableError(source, f"column {first} row {row + 1}: must be > 0, got {x[row]:g}")
    t_mt = {"t_mt_s": x, "mt_ms": x / 1000.0, "rho_per_s": 1.0 / x}[first]
    if len(speed) == 2:  # both t_mt_s and rho_per_s: they must agree
        rho = numeric_column(table, "rho_per_s", source)
        off = np.flatnonzero(~np.isclose(rho * t_mt, 1.0, rtol=1e-9, atol=0))
        if off.size:
            r = int(off[0])
            raise TableError(source, f"row {r + 1}: rho_per_s = {rho[r]:g} but 1/t_mt_s = {1 / t_mt[r]:g}; "
                                     "give one of the two columns, or make them agree")
    new["t_mt_s"] = t_mt
    new["rho_per_s"] = 1.0 / t_mt
    units = {one_unit(table, f"d{a}", source) for a in "xyz"}
    if len(units) > 1:
        raise TableError(source, f"mixed units across dx, dy, dz: {sorted(str(v) for v in units)}")
    ue = units.pop()
    for a in "xyz":
        new[f"d{a}_m"] = numeric_column(table, f"d{a}_{ue}", source) * LENGTH_UNITS[str(ue)]
    uw = one_unit(table, "width", source, required=False)
    if uw is not None:
        new["width_m"] = numeric_column(table, f"width_{uw}", source) * LENGTH_UNITS[uw]
    new["speed_m_per_s"] = new["distance_m"] / new["t_mt_s"]
    out: Table = table.with_columns(new)
    source_units = {f"{stem}_{u}" for stem in ("distance", "dx", "dy", "dz", "width") for u in ("mm", "in")}
    out = out.select([c for c in out.columns if c not in source_units and c != "mt_ms"])
    if "mode" not in out.columns:
        out = out.with_columns({"mode": "measured"})
    bad = sorted(set(text_values(out["mode"])) - {"measured"})
    if bad:
        raise TableError(source, f"column mode says {bad[0]!r}, but this is a measured table (unit-tagged columns); "
                                 "set mode to measured or drop the column")
    return out


def errors_from_joint_log(robot: Robot, log: pd.DataFrame, q_goal: ArrayLike, *, source: str = "joint log",
                          tolerance_rad: float = 1e-3) -> pd.DataFrame:
    """One measured trial per ``trial`` of the log: the Cartesian error when the desired
    joint trajectory passes ``q_goal`` (interpolated), ``d = FK(q_meas) - FK(q_des)``."""
    import pandas as pd

    n = robot.dof
    q_goal = np.asarray(q_goal, dtype=np.float64)
    need = ["t_s", *[f"q_des_{i + 1}" for i in range(n)], *[f"q_meas_{i + 1}" for i in range(n)]]
    missing = [c for c in need if c not in log.columns]
    if missing:
        raise TableError(source, f"missing column(s) {', '.join(missing[:4])}{'...' if len(missing) > 4 else ''}; "
                                 f"a joint log needs t_s, q_des_1..q_des_{n}, q_meas_1..q_meas_{n} (rad)")
    if "trial" not in log.columns:
        log = log.assign(trial=0)
    rows = []
    for trial, g in log.groupby("trial", sort=True):
        t = numeric_column(g, "t_s", source)
        if t.size < 2:
            raise TableError(source, f"trial {trial}: {t.size} sample; a joint log needs at least two rows per "
                                     "trial (the trajectory must pass G between two samples)")
        if np.any(t < 0) or np.any(np.diff(t) <= 0):
            raise TableError(source, f"trial {trial}: t_s must be >= 0 and strictly increasing")
        qd = np.stack([numeric_column(g, f"q_des_{i + 1}", source) for i in range(n)], axis=-1)
        qm = np.stack([numeric_column(g, f"q_meas_{i + 1}", source) for i in range(n)], axis=-1)
        seg = np.diff(qd, axis=0)
        length2 = np.einsum("ij,ij->i", seg, seg)
        with np.errstate(invalid="ignore", divide="ignore"):
            s = np.clip(np.einsum("ij,ij->i", q_goal - qd[:-1], seg) / length2, 0.0, 1.0)
        s = np.where(length2 > 0, s, 0.0)
        closest = qd[:-1] + s[:, None] * seg
        dist = np.linalg.norm(closest - q_goal, axis=-1)
        k = int(np.argmin(dist))
        if dist[k] > tolerance_rad:
            raise TableError(source, f"trial {trial}: the desired trajectory never passes G "
                                     f"(closest {dist[k]:.3g} rad > {tolerance_rad:g} rad)")
        q_des = closest[k]
        q_meas = qm[k] + s[k] * (qm[k + 1] - qm[k])
        d = robot.forward_kinematics(q_meas).position - robot.forward_kinematics(q_des).position
        meta = normalize_measured(g.iloc[:1].assign(dx_m=d[0], dy_m=d[1], dz_m=d[2]).drop(
            columns=[c for c in g.columns if c.startswith("q_") or c == "t_s"]), source)
        row = meta.records()[0]
        row.update(trial=trial, t_at_goal_s=float(t[k] + s[k] * (t[k + 1] - t[k])))
        rows.append(row)
    out = pd.DataFrame(rows)
    out["robot"] = robot.name
    return out
