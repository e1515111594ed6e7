"""Quasi-static trials, the paper's simulation (docs/method.md §11).

For every (mass error δ, distance D, movement time T_mt): the joint error at G is
``e = K (rne_actual - rne_model)`` at ``q_G`` with velocity ``θ_diff / T_mt`` and no
acceleration, and ``d = C - J e``.  All trials of a study are one batched call.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from motorcap.constraint.error import pseudo_index, quasi_static_error
from motorcap.control.controller import Controller, ControllerKind, default_controller
from motorcap.exceptions import InvalidParameterError, ResourceLimitError
from motorcap.geometry import along
from motorcap.robots.model import Robot
from motorcap.tables import Table, TableLike
from motorcap.task import ReachingTask
from motorcap.trials.schema import CORE_COLUMNS, analytic_columns

if TYPE_CHECKING:
    import pandas as pd

MAX_JOINT_ERROR_RAD = 0.5  # the linear (small-error) theory of the paper stops making sense well before


MAX_TRIAL_ROWS = 2_000_000  # about 2 GiB of table

def speeds_grid(task: ReachingTask, t_mt_s: ArrayLike) -> Table:
    """Every distance of the task with every movement time: columns ``distance_index``,
    ``t_mt_s``, ``width_m`` (NaN)."""
    T = np.atleast_1d(np.asarray(t_mt_s, dtype=np.float64))
    if T.size == 0 or np.any(~(T > 0)) or not np.all(np.isfinite(T)):
        raise InvalidParameterError("T_mt", t_mt_s, "movement times must be finite and > 0 s")
    k = task.distances_m.size
    return Table({"distance_index": np.repeat(np.arange(k), T.size), "t_mt_s": np.tile(T, k),
                  "width_m": np.full(k * T.size, np.nan)})


def fitts_grid(task: ReachingTask, conditions: TableLike) -> Table:
    """The Fitts conditions (a table with ``distance_m``, ``width_m``, ``mt_s``) as speeds of the
    task: T_mt = MT for the task distance equal to the condition's D (to 1 µm)."""
    D = np.asarray(conditions["distance_m"], dtype=np.float64)
    match = np.abs(task.distances_m[None, :] - D[:, None]) < 1e-6  # (m, k)
    missing = np.flatnonzero(~match.any(axis=1))
    if missing.size:
        raise InvalidParameterError("Fitts condition distance", float(D[missing[0]]),
                                    f"is not one of the task distances {task.distances_m.tolist()} m")
    return Table({"distance_index": np.argmax(match, axis=1).astype(np.int64),
                  "t_mt_s": np.asarray(conditions["mt_s"], dtype=np.float64),
                  "width_m": np.asarray(conditions["width_m"], dtype=np.float64)})


def quasi_static_trials(model: Robot, task: ReachingTask, mass_errors: Sequence[float], speeds: TableLike, *,
                        controller: Controller | None = None,
                        controller_kind: ControllerKind = "pd-feedforward") -> pd.DataFrame:
    """:func:`quasi_static_table` as a DataFrame."""
    return quasi_static_table(model, task, mass_errors, speeds, controller=controller,
                              controller_kind=controller_kind).to_pandas()


def quasi_static_table(model: Robot, task: ReachingTask, mass_errors: Sequence[float], speeds: TableLike, *,
                       controller: Controller | None = None,
                       controller_kind: ControllerKind = "pd-feedforward") -> Table:
    """The trials table (:mod:`motorcap.trials.schema`) for each mass error × speed row.

    ``speeds`` (a :class:`~motorcap.tables.Table` or DataFrame) has ``distance_index``,
    ``t_mt_s`` and ``width_m`` (see :func:`speeds_grid`, :func:`fitts_grid`).  The controller
    defaults to docs/method.md §3's gains at ``task.q_goal``.
    """
    rows = len(mass_errors) * len(speeds)
    if rows > MAX_TRIAL_ROWS:
        raise ResourceLimitError("the trials table", f"{len(mass_errors):,} mass errors × {len(speeds):,} speeds = "
                                 f"{rows:,} rows", f"{MAX_TRIAL_ROWS:,} rows",
                                 "use fewer mass errors, distances or movement times")
    ctrl = controller or default_controller(model, task.q_goal, controller_kind)
    idx = np.asarray(speeds["distance_index"], dtype=np.int64)
    T = np.asarray(speeds["t_mt_s"], dtype=np.float64)
    if np.any(~(T > 0)) or not np.all(np.isfinite(T)):
        raise InvalidParameterError("T_mt", T, "movement times must be finite and > 0 s")
    qd = task.theta_diff[idx] / T[:, None]  # (m, n) cruise velocity at G
    tables = []
    for delta in mass_errors:
        actual = model.with_mass_error(float(delta))
        d, e = quasi_static_error(model, actual, ctrl, task.q_goal, qd)
        worst = float(np.max(np.abs(e))) if e.size else 0.0
        if not worst <= MAX_JOINT_ERROR_RAD:
            raise InvalidParameterError(
                "gains", ctrl.kp, f"the quasi-static joint error at G reaches {worst:.3g} rad (δ = {delta:g}), beyond "
                f"{MAX_JOINT_ERROR_RAD:g} rad where the small-error theory holds; raise --kp (or the model is "
                "far from the robot)")
        pi = pseudo_index(model, actual, ctrl, np.broadcast_to(task.q_goal, task.theta_diff.shape), task.theta_diff)
        D = task.distances_m[idx]
        columns = {
            "robot": model.name, "mode": "quasi-static", "controller": ctrl.kind, "mass_error": float(delta),
            "distance_m": D, "width_m": np.asarray(speeds["width_m"], dtype=np.float64), "t_mt_s": T,
            "rho_per_s": 1.0 / T,
            "speed_m_per_s": D / T, "dx_m": d[:, 0], "dy_m": d[:, 1], "dz_m": d[:, 2],
            "d_along_m": along(d, task.direction),
            "direction_x": task.direction[0], "direction_y": task.direction[1], "direction_z": task.direction[2],
        }
        coef = {"x": 0, "y": 1, "z": 2}
        for axis in ("x", "y", "z", "along"):
            ca, cb, cc = analytic_columns(axis)
            if axis == "along":
                a, b, c = (along(v, task.direction) for v in (pi.intercept, pi.linear, pi.quadratic))
            else:
                a, b, c = (v[:, coef[axis]] for v in (pi.intercept, pi.linear, pi.quadratic))
            columns[ca], columns[cb], columns[cc] = a[idx], b[idx], c[idx]
        tables.append(Table({"trial": np.zeros(len(T), dtype=np.int64), **columns}))
    out = Table.concat(tables) if tables else Table({name: np.zeros(0) for name in CORE_COLUMNS})
    out = out.with_columns({"trial": np.arange(len(out), dtype=np.int64)})
    assert out.columns[: len(CORE_COLUMNS)] == CORE_COLUMNS
    return out
