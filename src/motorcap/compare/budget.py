"""The model-accuracy budget of a task: how large each model error may be before the robot's
quasi-static error at the goal exceeds the target's width (docs/method.md §15).

For a condition (distance D of the task, width W, movement time MT) the joint velocity at G
is ``θ_D / MT`` and the error along the task's direction ``u`` is ``d_u = u · d`` (Eq. 3).
Every inertial and friction parameter enters the inverse dynamics linearly, and the model
itself has ``d = 0``, so a relative error ``x`` of one of them gives ``d_u = x s`` exactly:
``s`` (m per unit error) is the difference of two direct evaluations and the budget
``|x|_max = W / (f |s|)`` holds with equality (f = 1 for the paper's convention ``|d| <= W``,
2 for the strict ``2|d| <= W``).  Kinematic errors enter through the C term: a joint offset
rotates the rest of the chain (sensitivity ``u · J_j``): its budget is solved exactly (the
smallest |x| with ``|d_u(x)| = W``), the linearised ``W / |s|`` beside it; a link-length error
translates it and changes the actual Jacobian and the inertias about the joints, so d is a cubic
in it: fitted through six direct evaluations, solved for |d_u| = W within ±0.5 m, and checked by
one more direct evaluation at the budget.
The gains scale ``K``: the budget of a gain is the lowest factor on it that keeps the error of
the given mass error within W (found by direct evaluation).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from functools import partial
from math import erf, sqrt
from typing import TYPE_CHECKING, Any

import numpy as np

from motorcap.compare.transfer import CONVENTIONS
from motorcap.constraint.conditioning import position_jacobian
from motorcap.constraint.error import quasi_static_error
from motorcap.control.controller import Controller
from motorcap.robots.errors import with_joint_placement_error
from motorcap.robots.model import Robot
from motorcap.roots import bracketed_root
from motorcap.tables import TableLike
from motorcap.task import ReachingTask
from motorcap.trials.limits import limit_check

if TYPE_CHECKING:
    import pandas as pd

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


def model_budget(model: Robot, task: ReachingTask, conditions: TableLike, controller: Controller,
                 mass_error: float = -0.01) -> pd.DataFrame:
    """One row per condition (``distance_m, width_m, mt_s``, at the task's distances) and model
    parameter: its sensitivity ``s`` (m of error along the task's direction per unit of error:
    relative for masses and inertias, N·m·s/rad, N·m, m or rad otherwise), the budget under both
    conventions (the largest |error| that keeps the robot within the width; inf where the
    parameter does not act), the linearised budget, and, where the budget is not exact by
    linearity (lengths, offsets: solved exactly), the error a direct evaluation gives at it (W).  Gains (``Kp``,
    ``Kv``, all joints scaled together): the lowest factor that keeps the error of
    ``mass_error`` within W.  ``binding_limit`` names a joint limit the motion exceeds (then
    the robot cannot, whatever the model)."""
    import pandas as pd

    return pd.DataFrame(budget_rows(model, task, conditions, controller, mass_error), columns=COLUMNS)


def budget_rows(model: Robot, task: ReachingTask, conditions: TableLike, controller: Controller,
                mass_error: float = -0.01) -> list[dict[str, Any]]:
    """The rows of :func:`model_budget` (dicts of its :data:`COLUMNS`), without pandas."""
    u = task.direction
    q = task.q_goal
    J = position_jacobian(model, q)  # (3, n)
    D, W, MT = (np.asarray(conditions[c], dtype=np.float64) for c in ("distance_m", "width_m", "mt_s"))
    ks = np.array([int(np.flatnonzero(np.isclose(task.distances_m, d))[0]) for d in D], dtype=int)
    qd = task.theta_diff[ks] / MT[:, None]  # (C, n): the joint velocity at G of each condition
    bases = [{"distance_m": D[c], "width_m": W[c], "mt_s": MT[c],
              "binding_limit": limit_check(model, task, int(ks[c]), np.array([1.0 / MT[c]]))[1][0]}
             for c in range(len(D))]

    def along(actual: Robot, ctrl: Controller = controller, rows: slice | int = slice(None)) -> np.ndarray:
        """d along u (C,) of every condition (or those of ``rows``) with ``actual`` under ``ctrl``."""
        return np.atleast_1d(quasi_static_error(model, actual, ctrl, q, qd[rows])[0] @ u)

    per_condition: list[list[dict[str, Any]]] = [[] for _ in range(len(D))]
    for name, kind, unit, make in _parameters(model):
        s_all = along(make(1.0))
        poly = _length_polynomials(along, make, W, s_all) if name.startswith("length") else None
        for c, s in enumerate(s_all):
            budget = _budget(W[c], float(s))
            row = {**bases[c], "parameter": name, "kind": kind, "unit": unit, "sensitivity_m_per_unit": float(s),
                   **_both(budget), "linear_budget": budget, "exact_error_at_budget_m": np.nan}
            if poly is not None and np.isfinite(budget):
                row |= {f"budget_{conv}": _smallest_root(poly[c], W[c] / f) for conv, f in CONVENTIONS.items()}
                if np.isfinite(row["budget_paper"]):  # the check: one direct evaluation at the budget
                    x = _smallest_root(poly[c], W[c], signed=True)
                    row["exact_error_at_budget_m"] = abs(float(along(make(x), rows=c)[0]))
            per_condition[c].append(row)
    p0 = model.forward_kinematics(q).position
    for j, name in enumerate(model.joint_names):
        s = float(u @ J[:, j])

        def moved(x: float, j: int = j) -> float:
            step = np.zeros(model.dof)
            step[j] = x
            return float(u @ (model.forward_kinematics(q + step).position - p0))

        exact: dict[float, dict[str, float]] = {}  # kinematic: the same for every condition of a width
        for c in range(len(D)):
            lin = _budget(W[c], s)
            if W[c] not in exact:
                exact[W[c]] = (_exact_both(moved, W[c], lin) if np.isfinite(lin)
                               else {**_both(np.inf), "exact_error_at_budget_m": np.nan})
            per_condition[c].append({**bases[c], "parameter": f"offset of {name}", "kind": "absolute", "unit": "rad",
                                     "sensitivity_m_per_unit": s, **exact[W[c]], "linear_budget": lin})
    actual = model.with_mass_error(mass_error)
    for c in range(len(D)):
        def one(actual: Robot, ctrl: Controller, c: int = c) -> float:
            return float(along(actual, ctrl, rows=c)[0])

        for gain in ("kp", "kv"):
            per_condition[c].append({**bases[c], **_gain_budget(one, controller, actual, gain, W[c])})
    return [row for rows in per_condition for row in rows]


LENGTH_RANGE_M = 0.5  # link-length errors are searched within ±0.5 m
LENGTH_DEGREE = 4  # d is a cubic in a length error (C and J linear, the inertias about the joints quadratic)


def _length_polynomials(along: Callable[..., np.ndarray], make: Callable[[float], Robot], W: np.ndarray,
                        s: np.ndarray) -> list[np.polynomial.Polynomial]:
    """d along u as a polynomial in a length error x, per condition: fitted through direct
    evaluations at LENGTH_DEGREE + 2 errors spread over the range that matters."""
    with np.errstate(divide="ignore"):
        scale = float(np.clip(np.min(W / np.maximum(np.abs(s), 1e-300)), 1e-4, LENGTH_RANGE_M))
    x = np.linspace(-scale, scale, LENGTH_DEGREE + 2)
    values = np.array([along(make(float(v))) for v in x])  # (K, C)
    return [np.polynomial.Polynomial.fit(x, values[:, c], LENGTH_DEGREE) for c in range(values.shape[1])]


def _smallest_root(p: np.polynomial.Polynomial, W: float, signed: bool = False) -> float:
    """The error of smallest |x| (within LENGTH_RANGE_M) where |p(x)| = W; inf if none."""
    roots = np.concatenate([(p - W).roots(), (p + W).roots()])
    real = roots[(np.abs(roots.imag) < 1e-9 * np.maximum(1.0, np.abs(roots.real)))].real
    real = real[np.abs(real) <= LENGTH_RANGE_M]
    if not real.size:
        return np.inf
    x = float(real[np.argmin(np.abs(real))])
    return x if signed else abs(x)


NO_EFFECT = 1e6  # a budget beyond a million units (or a million-fold error): the parameter does not act


def _budget(W: float, s: float) -> float:
    return W / abs(s) if abs(s) * NO_EFFECT > W else np.inf


def _exact_budget(fn: Callable[[float], float], W: float, linear: float) -> float:
    """The x of smallest |x| with |fn(x)| = W, either sign, searched from the linear budget
    outwards (inf if neither sign reaches W within 64 times it)."""
    best = np.inf
    for sign in (1.0, -1.0):
        hi = 0.5 * linear
        while abs(fn(sign * hi)) < W and hi < 64 * linear:
            hi *= 2.0
        if abs(fn(sign * hi)) >= W:
            lo = 0.0 if hi <= 0.5 * linear else 0.5 * hi
            def excess(x: float, sign: float = sign) -> float:
                return abs(fn(sign * x)) - W

            x = sign * bracketed_root(excess, lo, hi, xtol=1e-15, rtol=1e-13)
            best = x if abs(x) < abs(best) else best
    return best


def _exact_both(fn: Callable[[float], float], W: float, linear: float) -> dict[str, float]:
    """Both conventions' exact budgets (|x|) and the error at the paper's, ``exact``."""
    x = {conv: _exact_budget(fn, W / f, linear / f) for conv, f in CONVENTIONS.items()}
    return {**{f"budget_{conv}": abs(v) for conv, v in x.items()},
            "exact_error_at_budget_m": abs(fn(x["paper"])) if np.isfinite(x["paper"]) else np.nan}


def _both(budget: float) -> dict[str, float]:
    return {"budget_paper": budget / CONVENTIONS["paper"], "budget_strict": budget / CONVENTIONS["strict"]}


def _gain_budget(along: Callable[..., float], controller: Controller, actual: Robot, gain: str,
                 W: float) -> dict[str, object]:
    """The lowest common factor on ``gain`` keeping |d_u| <= W / f (per convention).

    Both controllers' steady-state compliance is ``K ∝ 1/Kp`` (``Kv`` does not enter it) and a
    mass error has no kinematic part, so ``|d_u(x)| = |d_u(1)| / x`` on ``Kp`` and is constant on
    ``Kv``: the budget is ``f |d_u(1)| / W`` in closed form.  Two direct evaluations (at 1 and 2)
    confirm the law first; were it broken, the factor is found by root finding instead."""
    def err(factor: float) -> float:
        ctrl = dataclasses.replace(controller, **{gain: getattr(controller, gain) * factor})
        return abs(along(actual, ctrl))

    at_one, at_two = err(1.0), err(2.0)
    acts = abs(at_two - at_one) > 1e-12 * max(at_one, 1e-300)
    inverse = abs(at_two - at_one / 2.0) <= 1e-9 * max(at_one, 1e-300)
    row: dict[str, object] = {"parameter": f"{'Kp' if gain == 'kp' else 'Kv'} (all joints, factor)",
                              "kind": "factor", "unit": "1",
                              "sensitivity_m_per_unit": -at_one if inverse else (err(1.0 + 1e-6) - at_one) / 1e-6,
                              "exact_error_at_budget_m": np.nan}
    for conv, f in CONVENTIONS.items():
        limit = W / f
        if at_one > limit:
            row[f"budget_{conv}"] = np.nan  # too inaccurate already at the gains given
        elif not acts:
            row[f"budget_{conv}"] = 0.0  # this gain does not act on the quasi-static error
        elif inverse:
            row[f"budget_{conv}"] = max(at_one / limit, 1e-6)
        elif err(1e-6) <= limit:
            row[f"budget_{conv}"] = 1e-6
        else:
            def over(x: float, limit: float = limit) -> float:
                return err(x) - limit

            row[f"budget_{conv}"] = bracketed_root(over, 1e-6, 1.0, xtol=1e-14, rtol=1e-12)
    paper = float(row["budget_paper"])  # type: ignore[arg-type]
    if np.isfinite(paper) and paper > 1e-6:
        row["exact_error_at_budget_m"] = err(paper)
    return row


def random_mass_errors(table: pd.DataFrame, mass_sd: float | None = None) -> pd.DataFrame:
    """Per condition, the budget for random per-link errors: each link's mass and inertia tensor
    off together by an independent normal relative error of SD σ (as ``motorcap sweep
    --mass-sd`` draws them).  d is linear in them, so d_u is normal with SD
    ``σ |s|``, ``s`` the links' sensitivities (mass and inertia added): ``sd_for_95_m`` the σ
    at which 95 % of such robots are within W (paper convention), and with ``mass_sd`` the
    probability of feasibility under both conventions, ``erf(W / (f √2 σ |s|))``."""
    import pandas as pd

    parts = table[table["parameter"].str.startswith(("mass of ", "inertia tensor of "))]
    rows = []
    for key, g in parts.groupby(["distance_m", "width_m", "mt_s"], sort=False):
        D, W, MT = (float(v) for v in key)  # type: ignore[union-attr,arg-type]
        norm = float(np.linalg.norm(g.groupby(g["parameter"].str.split(" of ").str[-1])["sensitivity_m_per_unit"]
                                    .sum().to_numpy()))
        row: dict[str, Any] = {"distance_m": D, "width_m": W, "mt_s": MT, "link_sensitivity_norm_m": norm,
                               "sd_for_95": float(W / (1.959963984540054 * norm)) if norm > 0 else np.inf}
        if mass_sd is not None:
            for conv, f in CONVENTIONS.items():
                row[f"probability_{conv}"] = erf(W / (f * sqrt(2.0) * mass_sd * norm)) if norm > 0 else 1.0
        rows.append(row)
    return pd.DataFrame(rows)
