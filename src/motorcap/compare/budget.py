"""The model-accuracy budget of a task: how large each model error may be before the robot's
quasi-static error at the goal exceeds the target's width (docs/method.md §15).

For a condition (distance D of the task, width W, movement time MT) the joint velocity at G
is ``θ_D / MT`` and the error along the task's direction ``u`` is ``d_u = u · d`` (Eq. 3).
Every inertial and friction parameter enters the inverse dynamics linearly, and the model
itself has ``d = 0``, so a relative error ``x`` of one of them gives ``d_u = x s`` exactly:
``s`` (m per unit error) is the difference of two direct evaluations and the budget
``|x|_max = W / (f |s|)`` holds with equality (f = 1 for the paper's convention ``|d| <= W``,
2 for the strict ``2|d| <= W``).  Kinematic errors enter through the C term: a joint offset
rotates the rest of the chain (sensitivity ``u · J_j``), a link-length error translates it
(and changes the actual Jacobian): their budgets are solved exactly (the smallest |x| with
``|d_u(x)| = W``), the linearised ``W / |s|`` beside them.
The gains scale ``K``: the budget of a gain is the lowest factor on it that keeps the error of
the given mass error within W (found by direct evaluation).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from functools import partial

import numpy as np
import pandas as pd

from motorcap.compare.transfer import CONVENTIONS
from motorcap.constraint.conditioning import position_jacobian
from motorcap.constraint.error import quasi_static_error
from motorcap.control.controller import Controller
from motorcap.robots.errors import with_joint_placement_error
from motorcap.robots.model import Robot
from motorcap.task import ReachingTask
from motorcap.trials.limits import limit_check

COLUMNS = ["distance_m", "width_m", "mt_s", "parameter", "kind", "unit", "sensitivity_m_per_unit",
           "budget_paper", "budget_strict", "linear_budget", "exact_error_at_budget_m", "binding_limit"]


def _link_changed(robot: Robot, i: int, what: str, x: float) -> Robot:
    """Link ``i``'s ``what`` ("mass" or "inertia") times ``1 + x``."""
    links = list(robot.links)
    links[i] = dataclasses.replace(links[i], **{what: getattr(links[i], what) * (1.0 + x)})
    return robot.replace(links=tuple(links))


def _joint_changed(robot: Robot, j: int, what: str, x: float) -> Robot:
    """Joint ``j``'s ``what`` ("viscous" or "coulomb", both signs) plus ``x`` (N·m·s/rad, N·m)."""
    joints = list(robot.joints)
    jt = joints[j]
    if what == "viscous":
        joints[j] = dataclasses.replace(jt, viscous=jt.viscous + x)
    else:
        joints[j] = dataclasses.replace(jt, coulomb_pos=jt.coulomb_pos + x, coulomb_neg=jt.coulomb_neg - x)
    return robot.replace(joints=tuple(joints))


def _length_changed(robot: Robot, j: int, direction: np.ndarray, x: float) -> Robot:
    """Joint ``j``'s placement moved by ``x`` m along ``direction`` (3,) (the link before it longer)."""
    return with_joint_placement_error(robot, np.where(np.arange(len(robot.joints))[:, None] == j, x * direction, 0.0))


Parameter = tuple[str, str, str, Callable[[float], Robot]]


def _parameters(model: Robot) -> list[Parameter]:
    """(name, kind, unit, the actual robot at error x) of every inertial, friction and length
    parameter."""
    out: list[Parameter] = [("all link masses and inertias", "relative", "1", model.with_mass_error)]
    for i, link in enumerate(model.links):
        if link.mass > 0:
            out.append((f"mass of {link.name}", "relative", "1", partial(_link_changed, model, i, "mass")))
        if np.any(link.inertia):
            out.append((f"inertia tensor of {link.name}", "relative", "1",
                        partial(_link_changed, model, i, "inertia")))
    for j, jt in enumerate(model.joints):
        out.append((f"viscous friction of {jt.name}", "absolute", "N·m·s/rad",
                    partial(_joint_changed, model, j, "viscous")))
        out.append((f"Coulomb friction of {jt.name}", "absolute", "N·m", partial(_joint_changed, model, j, "coulomb")))
        t = jt.placement[:3, 3]
        if np.linalg.norm(t) > 1e-9:
            out.append((f"length before {jt.name}", "absolute", "m",
                        partial(_length_changed, model, j, t / np.linalg.norm(t))))
    return out


def model_budget(model: Robot, task: ReachingTask, conditions: pd.DataFrame, controller: Controller,
                 mass_error: float = -0.01) -> pd.DataFrame:
    """One row per condition (``distance_m, width_m, mt_s``, at the task's distances) and model
    parameter: its sensitivity ``s`` (m of error along the task's direction per unit of error:
    relative for masses and inertias, N·m·s/rad, N·m, m or rad otherwise), the budget under both
    conventions (the largest |error| that keeps the robot within the width; inf where the
    parameter does not act), and the exact error at the paper-convention budget (equal to W
    for the linear parameters; the joint offsets' nonlinearity shows here).  Gains (``Kp``,
    ``Kv``, all joints scaled together): the lowest factor that keeps the error of
    ``mass_error`` within W.  ``binding_limit`` names a joint limit the motion exceeds (then
    the robot cannot, whatever the model)."""
    u = task.direction
    q = task.q_goal
    J = position_jacobian(model, q)  # (3, n)
    params = _parameters(model)
    actuals = [make(1.0) for _, _, _, make in params]
    rows = []
    for D, W, MT in conditions[["distance_m", "width_m", "mt_s"]].to_numpy(dtype=float):
        k = int(np.flatnonzero(np.isclose(task.distances_m, D))[0])
        qd = task.theta_diff[k] / MT
        _, names = limit_check(model, task, k, np.array([1.0 / MT]))
        base = {"distance_m": D, "width_m": W, "mt_s": MT, "binding_limit": names[0]}

        def along(actual: Robot, ctrl: Controller = controller, qd: np.ndarray = qd) -> float:
            return float(u @ quasi_static_error(model, actual, ctrl, q, qd)[0])

        for (name, kind, unit, make), actual in zip(params, actuals, strict=True):
            s = along(actual)
            budget = _budget(W, s)
            both = _both(budget)
            if name.startswith("length") and np.isfinite(budget):  # nonlinear through the actual Jacobian
                both = _exact_both(partial(_along_made, along, make), W, budget)
            if "exact_error_at_budget_m" not in both:
                both["exact_error_at_budget_m"] = abs(along(make(budget))) if np.isfinite(budget) else np.nan
            rows.append({**base, "parameter": name, "kind": kind, "unit": unit, "sensitivity_m_per_unit": s,
                         **both, "linear_budget": budget})
        p0 = model.forward_kinematics(q).position
        for j, name in enumerate(model.joint_names):
            s = float(u @ J[:, j])
            lin = _budget(W, s)

            def moved(x: float, j: int = j, p0: np.ndarray = p0) -> float:
                step = np.zeros(model.dof)
                step[j] = x
                return float(u @ (model.forward_kinematics(q + step).position - p0))

            both = _exact_both(moved, W, lin) if np.isfinite(lin) else {**_both(np.inf),
                                                                          "exact_error_at_budget_m": np.nan}
            rows.append({**base, "parameter": f"offset of {name}", "kind": "absolute", "unit": "rad",
                         "sensitivity_m_per_unit": s, **both, "linear_budget": lin})
        actual = model.with_mass_error(mass_error)
        for gain in ("kp", "kv"):
            rows.append({**base, **_gain_budget(along, controller, actual, gain, W)})
    return pd.DataFrame(rows, columns=COLUMNS)


NO_EFFECT = 1e6  # a budget beyond a million units (or a million-fold error): the parameter does not act


def _budget(W: float, s: float) -> float:
    return W / abs(s) if abs(s) * NO_EFFECT > W else np.inf


def _exact_budget(fn: Callable[[float], float], W: float, linear: float) -> float:
    """The x of smallest |x| with |fn(x)| = W, either sign, searched from the linear budget
    outwards (inf if neither sign reaches W within 64 times it)."""
    from scipy.optimize import brentq  # 0.35 s to import: only when a budget is asked for

    best = np.inf
    for sign in (1.0, -1.0):
        hi = 0.5 * linear
        while abs(fn(sign * hi)) < W and hi < 64 * linear:
            hi *= 2.0
        if abs(fn(sign * hi)) >= W:
            lo = 0.0 if hi <= 0.5 * linear else 0.5 * hi
            x = sign * brentq(lambda x, sign=sign: abs(fn(sign * x)) - W, lo, hi, xtol=1e-15, rtol=1e-13)
            best = x if abs(x) < abs(best) else best
    return best


def _along_made(along: Callable[[Robot], float], make: Callable[[float], Robot], x: float) -> float:
    return along(make(x))


def _exact_both(fn: Callable[[float], float], W: float, linear: float) -> dict[str, float]:
    """Both conventions' exact budgets (|x|) and the error at the paper's, ``exact``."""
    x = {conv: _exact_budget(fn, W / f, linear / f) for conv, f in CONVENTIONS.items()}
    return {**{f"budget_{conv}": abs(v) for conv, v in x.items()},
            "exact_error_at_budget_m": abs(fn(x["paper"])) if np.isfinite(x["paper"]) else np.nan}


def _both(budget: float) -> dict[str, float]:
    return {"budget_paper": budget / CONVENTIONS["paper"], "budget_strict": budget / CONVENTIONS["strict"]}


def _gain_budget(along: Callable[..., float], controller: Controller, actual: Robot, gain: str,
                 W: float) -> dict[str, object]:
    """The lowest common factor on ``gain`` keeping |d_u| <= W / f (per convention)."""
    def err(factor: float) -> float:
        ctrl = dataclasses.replace(controller, **{gain: getattr(controller, gain) * factor})
        return abs(along(actual, ctrl))

    from scipy.optimize import brentq

    at_one = err(1.0)
    row: dict[str, object] = {"parameter": f"{'Kp' if gain == 'kp' else 'Kv'} (all joints, factor)",
                              "kind": "factor", "unit": "1",
                              "sensitivity_m_per_unit": (err(1.0 + 1e-6) - at_one) / 1e-6,
                              "exact_error_at_budget_m": np.nan}
    for conv, f in CONVENTIONS.items():
        limit = W / f
        if at_one > limit:
            row[f"budget_{conv}"] = np.nan  # too inaccurate already at the gains given
        elif abs(err(1e-6) - at_one) <= 1e-12 * max(at_one, 1e-300):
            row[f"budget_{conv}"] = 0.0  # this gain does not act on the quasi-static error
        elif err(1e-6) <= limit:
            row[f"budget_{conv}"] = 1e-6
        else:
            row[f"budget_{conv}"] = brentq(lambda x, limit=limit: err(x) - limit, 1e-6, 1.0, xtol=1e-14,
                                           rtol=1e-12)
    paper = float(row["budget_paper"])  # type: ignore[arg-type]
    if np.isfinite(paper) and paper > 1e-6:
        row["exact_error_at_budget_m"] = err(paper)
    return row
