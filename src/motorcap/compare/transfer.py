"""Robot against human: can the robot reproduce the human's movements at the human's speed and
accuracy, and the robot's own Fitts' law.

Tolerance conventions (docs/method.md §8): ``paper`` compares the robot's |d| with the target
width W, as Lin and Lee do; ``strict`` compares 2|d| with W (the endpoint must land
inside a target of width W centred on the goal).  Every verdict names its convention.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from motorcap.constraint.error import pseudo_index
from motorcap.constraint.indices import index_of_difficulty, index_of_performance
from motorcap.control.controller import Controller, default_controller
from motorcap.exceptions import InvalidParameterError
from motorcap.geometry import along
from motorcap.robots.model import Robot
from motorcap.tables import Table, TableLike
from motorcap.task import ReachingTask, reaching_task
from motorcap.trials.closed_loop import closed_loop_trials
from motorcap.trials.limits import limit_check
from motorcap.trials.quasi_static import fitts_grid, quasi_static_table

if TYPE_CHECKING:
    import pandas as pd

CONVENTIONS = {"paper": 1.0, "strict": 2.0}  # factor on |d| compared with W


def feasibility(model: Robot, conditions: TableLike, *, mass_error: float = -0.01, q_goal: np.ndarray | None = None,
                controller: Controller | None = None, direction: ArrayLike | str = "x", mode: str = "quasi-static",
                trials: TableLike | None = None, task: ReachingTask | None = None) -> Table:
    """Per human condition (a table with ``distance_m, width_m, mt_s``): the robot's error at the
    human's speed D/MT, ``robot_ip_bits_per_s`` (I_p^r with ε = |d|) against
    ``human_ip_bits_per_s``, verdicts under both conventions, and ``binding_limit`` where the
    motion exceeds the robot's limits (then the verdict is ``cannot``).  The task is ``task`` if
    given (its distances must cover the conditions'), else built at ``q_goal`` (default ``qg``)
    along ``direction`` for the conditions' distances."""
    D, W, MT = (np.asarray(conditions[c], dtype=np.float64) for c in ("distance_m", "width_m", "mt_s"))
    if task is None:
        q_goal = model.configuration("qg") if q_goal is None else q_goal
        task = reaching_task(model, q_goal, np.unique(D), direction)
    ctrl = controller or default_controller(model, task.q_goal)
    if trials is None:
        grid = fitts_grid(task, conditions)
        if mode == "closed-loop":
            trials = closed_loop_trials(model, task, [mass_error], grid, controller=ctrl)
        elif mode == "quasi-static":
            trials = quasi_static_table(model, task, [mass_error], grid, controller=ctrl)
        else:
            raise InvalidParameterError("mode", mode, "must be quasi-static or closed-loop")
    actual = model.with_mass_error(mass_error)
    err = np.abs(np.asarray(trials["d_along_m"], dtype=np.float64))
    binding = []
    for i, d in enumerate(D):
        k = int(np.flatnonzero(np.isclose(task.distances_m, d))[0])
        _, names = limit_check(actual, task, k, np.array([1.0 / MT[i]]))
        binding.append(names[0])
    bound = np.array(binding, dtype=object) != ""
    out: dict[str, Any] = {"distance_m": D, "width_m": W, "mt_s": MT, "speed_m_per_s": D / MT, "robot_error_m": err,
                           "human_ip_bits_per_s": index_of_performance(D, W, MT),
                           "robot_ip_bits_per_s": index_of_performance(D, err, MT),
                           "binding_limit": np.array(binding, dtype=object)}
    for conv, factor in CONVENTIONS.items():
        ok = factor * err <= W
        out[f"feasible_{conv}"] = ok & ~bound
        out[f"verdict_{conv}"] = np.where(bound, "cannot", np.where(ok, "can", "cannot: error exceeds tolerance"))
    return Table(out)


def speed_band_for_tolerance(a: ArrayLike, c: ArrayLike, eps: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """The band ``[ρ_lo, ρ_hi]`` of speeds with ``|a + c ρ²| <= ε`` (nan, nan where empty).

    When ``a`` and ``c`` have opposite signs the error crosses zero at speed, so a robot
    whose intercept alone exceeds ε can still be within tolerance in a band of speeds.
    """
    a, c, eps = np.broadcast_arrays(*(np.asarray(x, dtype=np.float64) for x in (a, c, eps)))
    with np.errstate(divide="ignore", invalid="ignore"):
        x1, x2 = (-eps - a) / c, (eps - a) / c
        lo2 = np.maximum(np.minimum(x1, x2), 0.0)
        hi2 = np.maximum(x1, x2)
    flat = c == 0
    lo2 = np.where(flat, 0.0, lo2)
    hi2 = np.where(flat, np.where(np.abs(a) <= eps, np.inf, np.nan), hi2)
    empty = ~(hi2 >= lo2)
    with np.errstate(invalid="ignore"):
        return np.where(empty, np.nan, np.sqrt(lo2)), np.where(empty, np.nan, np.sqrt(hi2))


def max_speed_for_tolerance(a: ArrayLike, c: ArrayLike, eps: ArrayLike) -> np.ndarray:
    """Largest ρ with ``|a + c ρ²| <= ε`` (inf if c = 0 and |a| <= ε; nan if impossible)."""
    return speed_band_for_tolerance(a, c, eps)[1]


def robot_fitts(model: Robot, task: ReachingTask, widths_m: Sequence[float], *, mass_error: float = -0.01,
                controller: Controller | None = None, convention: str = "paper") -> pd.DataFrame:
    """The robot's minimum movement time for each (D, W): the fastest ρ keeping the error
    along the task direction within tolerance (ε = W, or W/2 strict), capped by the
    velocity and torque limits.  Columns ``distance_m, width_m, id_bits, t_min_s, binding``."""
    import pandas as pd

    ctrl = controller or default_controller(model, task.q_goal)
    actual = model.with_mass_error(mass_error)
    pi = pseudo_index(model, actual, ctrl, np.broadcast_to(task.q_goal, task.theta_diff.shape), task.theta_diff)
    a, c = along(pi.intercept, task.direction), along(pi.quadratic, task.direction)
    rows = []
    for k, D in enumerate(task.distances_m):
        rho_lim, limit = _limit_speed(actual, task, k)  # depends on the motion only, not on W
        for W in widths_m:
            eps = W / CONVENTIONS[convention]
            lo, hi = (float(x) for x in speed_band_for_tolerance(a[k], c[k], eps))
            row = {"distance_m": D, "width_m": W, "id_bits": float(index_of_difficulty(D, W)), "t_min_s": np.inf}
            if np.isnan(hi):
                rows.append({**row, "binding": "error exceeds tolerance at every speed"})
                continue
            if rho_lim < lo:
                rows.append({**row, "binding": f"within tolerance only faster than the {limit}"})
                continue
            rho = min(hi, rho_lim)
            rows.append({**row, "t_min_s": 1.0 / rho, "binding": limit if rho_lim < hi else "accuracy"})
    return pd.DataFrame(rows)


def _limit_speed(actual: Robot, task: ReachingTask, k: int) -> tuple[float, str]:
    """Fastest ρ whose trapezoid stays within the torque and velocity limits (bisection)."""
    lo, hi = 1e-3, 1e3
    ratio, _ = limit_check(actual, task, k, np.array([hi]))
    if ratio[0] <= 1:
        return np.inf, ""
    for _ in range(50):
        mid = np.sqrt(lo * hi)
        if limit_check(actual, task, k, np.array([mid]))[0][0] <= 1:
            lo = mid
        else:
            hi = mid
    return lo, limit_check(actual, task, k, np.array([hi]))[1][0].split(" (")[0] + " limit"
