"""Where to put a task: the placements of a reaching task (target G, direction u) in a region
of the workspace that make the robot most capable (docs/method.md §16).

A placement is a target position ``p`` (m) and a unit direction ``u``: the motion runs from
``S = p - D u`` to ``G = p`` (both by inverse kinematics, the end-effector's orientation kept
as at the base configuration on arms of six joints or more), joint-interpolated as the trials
run it (``margin`` of the S-G motion before S and after G).  It is admissible when both solve,
the whole motion stays in the joint limits and its position-Jacobian condition number stays
within :data:`~motorcap.constraint.conditioning.SINGULAR_CONDITION` at every one of
:data:`PATH_POINTS` points along it.  Its quasi-static error at speed ρ = 1/T_mt is
``d = a' + b ρ + c ρ²`` (Eq. 3 with ``q̇ = θ ρ``, θ the S-G joint motion, as in the trials), and

* ``pIp = 1 / max |c|`` (1/(m·s²)), the objective: the worst, along the motion (at
  :data:`MOTION_POINTS` points from S to G), of the whole error vector's ``|c|``.  Neither the
  paper's ``1/|u·c|`` at G nor ``1/|c|`` at G will do as an objective: the first is infinite on
  whole surfaces where ``u·c`` changes sign, the second at isolated points where the three
  components vanish together, so a search finds a placement whose pI_p a millimetre away is
  orders of magnitude lower.  The paper's ``1/|u·c|`` at G is reported beside it;
* ``margin = W - |u · d(1/MT)|`` (m), the paper's feasibility margin for the task's width.

The search is global: a coarse grid of the region for every direction (one chunk per direction,
in this process or on Dask), then Nelder-Mead from the best coarse points, kept inside the
region and the admissible set.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from motorcap.constraint.conditioning import SINGULAR_CONDITION, position_condition_number
from motorcap.constraint.error import pseudo_index
from motorcap.control.controller import Controller, controller_with_gains
from motorcap.dynamics.kinematics import solve_ik
from motorcap.exceptions import InvalidParameterError, ResourceLimitError
from motorcap.robots import loaded_robot
from motorcap.robots.model import Robot

AXIS_DIRECTIONS = {"x": (1.0, 0.0, 0.0), "-x": (-1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "-y": (0.0, -1.0, 0.0),
                   "z": (0.0, 0.0, 1.0), "-z": (0.0, 0.0, -1.0)}
PATH_POINTS = 9  # where the motion's conditioning and limits are checked, q_pre .. q_end
MOTION_POINTS = 5  # where the objective's worst |c| is taken, S .. G
IK_ITERATIONS = 60  # a placement IK does not reach in these (from a nearby start) is not admissible
MARGIN = 0.3  # of the S-G motion, before S and after G (as the reaching task)
MAX_COARSE = 200_000  # coarse points over all directions


@dataclass(frozen=True)
class PlaceSpec:
    """A placement search: robot (name or absolute path), base configuration (IK start,
    orientation, the gains' configuration), task ``(D m, W m, MT s)``, region ``((x0, x1),
    (y0, y1), (z0, z1))`` m, directions (unit 3-vectors), ``count`` coarse points per axis,
    objective ``pip`` or ``margin``; one chunk per direction."""

    robot: str
    base_q: tuple[float, ...]
    task: tuple[float, float, float]
    region: tuple[tuple[float, float], ...]
    directions: tuple[tuple[float, float, float], ...]
    count: int = 7
    objective: str = "pip"
    end_effector: str | None = None
    mass_error: float = -0.01
    controller: str = "pd-feedforward"
    kp: tuple[float, ...] | None = None
    kv: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if not all(math.isfinite(v) and v > 0 for v in self.task):
            raise InvalidParameterError("--task", self.task, "distance, width and movement time must be > 0")
        if len(self.region) != 3 or not all(len(r) == 2 and all(math.isfinite(v) for v in r) and r[0] <= r[1]
                                            for r in self.region):
            raise InvalidParameterError("--region", self.region, "needs x, y and z ranges START:STOP (m), "
                                        "START <= STOP")
        if not self.directions:
            raise InvalidParameterError("--directions", self.directions, "needs at least one direction")
        if int(self.count) != self.count or self.count < 1:
            raise InvalidParameterError("--count", self.count, "must be a whole number >= 1")
        if self.objective not in ("pip", "margin"):
            raise InvalidParameterError("--objective", self.objective, "must be pip or margin")
        if self.points > MAX_COARSE:
            raise ResourceLimitError("the coarse placement grid", f"{self.points:,} points", f"{MAX_COARSE:,}",
                                     "use a smaller --count or fewer --directions")

    @property
    def chunks(self) -> int:
        return len(self.directions)

    @property
    def points(self) -> int:
        return len(self.directions) * len(grid_points(self))


def grid_points(spec: PlaceSpec, count: int | None = None) -> np.ndarray:
    """The coarse grid of the region (P, 3) m; an axis whose range is one value has one point."""
    count = count or spec.count
    axes = [np.linspace(lo, hi, count) if hi > lo else np.array([lo]) for lo, hi in spec.region]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def setup(spec: PlaceSpec) -> tuple[Robot, Robot, Controller, np.ndarray | None]:
    """The model, the actual robot, the controller (gains fixed at the base configuration) and the
    orientation kept (None on arms of fewer than six joints)."""
    model = loaded_robot(spec.robot, spec.end_effector)
    base = np.asarray(spec.base_q, dtype=np.float64)
    ctrl = controller_with_gains(model, base, spec.controller, spec.kp, spec.kv)  # type: ignore[arg-type]
    rotation = model.forward_kinematics(base).rotation if model.dof >= 6 else None
    return model, model.with_mass_error(spec.mass_error), ctrl, rotation


def evaluate(spec: PlaceSpec, model: Robot, actual: Robot, ctrl: Controller, rotation: np.ndarray | None,
             positions: np.ndarray, u: np.ndarray, q0: np.ndarray) -> dict[str, np.ndarray]:
    """Every placement ``positions`` (B, 3) along ``u`` (3,), IK from ``q0`` (B, n) or (n,):
    ``q`` (B, n) at G, ``admissible`` (B,), ``pIp_per_m_s2`` (1/max |c| along the motion),
    ``pIp_along_per_m_s2`` (the paper's 1/|u·c| at G), ``margin_m``, ``condition_max``,
    ``objective`` (nan where not admissible)."""
    D, W, MT = spec.task
    B = positions.shape[0]
    R = None if rotation is None else np.broadcast_to(rotation, (B, 3, 3))
    goal = solve_ik(model, positions, R, q0=np.broadcast_to(q0, (B, model.dof)), tol_m=1e-9, tol_rad=1e-8,
                    max_iter=IK_ITERATIONS)
    start = solve_ik(model, positions - D * u, R, q0=goal.q, tol_m=1e-9, tol_rad=1e-8, max_iter=IK_ITERATIONS)
    q, theta = goal.q, goal.q - start.q
    s = np.linspace(-MARGIN, 1.0 + MARGIN, PATH_POINTS)
    path = start.q[:, None, :] + s[None, :, None] * theta[:, None, :]  # (B, P, n), q_pre .. q_end
    inside = np.all((path >= model.lower_limits) & (path <= model.upper_limits), axis=(1, 2))
    cond = position_condition_number(model, path).max(axis=1)
    s = np.linspace(0.0, 1.0, MOTION_POINTS)
    along_motion = start.q[:, None, :] + s[None, :, None] * theta[:, None, :]  # (B, K, n), S .. G
    pi = pseudo_index(model, actual, ctrl, along_motion, np.broadcast_to(theta[:, None, :], along_motion.shape),
                      allow_singular=True)
    c = pi.quadratic[:, -1]  # at G
    rho = 1.0 / MT
    d = pi.intercept[:, -1] + pi.linear[:, -1] * rho + c * rho**2
    with np.errstate(divide="ignore", invalid="ignore"):
        pip = 1.0 / np.linalg.norm(pi.quadratic, axis=-1).max(axis=-1)
        pip_along = 1.0 / np.abs(c @ u)
    margin = W - np.abs(d @ u)
    ok = (np.asarray(goal.converged) & np.asarray(start.converged) & inside & (cond <= SINGULAR_CONDITION)
          & np.isfinite(pip) & (np.abs(theta).max(axis=-1) > 0))
    objective = np.where(ok, np.log(pip) if spec.objective == "pip" else margin, np.nan)
    nan = np.where(ok, 1.0, np.nan)
    return {"q": q, "admissible": ok, "pIp_per_m_s2": pip * nan, "pIp_along_per_m_s2": pip_along * nan,
            "margin_m": margin * nan, "condition_max": cond, "objective": objective}


def compute_place_chunk(spec: PlaceSpec, chunk: int) -> dict[str, np.ndarray]:
    """The coarse grid of direction ``chunk``: :func:`evaluate` at every grid point."""
    model, actual, ctrl, rotation = setup(spec)
    u = np.asarray(spec.directions[chunk], dtype=np.float64)
    pts = grid_points(spec)
    out = evaluate(spec, model, actual, ctrl, rotation, pts, u, np.asarray(spec.base_q, dtype=np.float64))
    return {**out, "position_m": pts}


@dataclass(frozen=True)
class Placement:
    """One placement: target ``position_m`` (3,), ``direction`` (3,), ``q_goal`` (n,) and its
    figures (``pip`` 1/(m·s²), the worst of the whole error along the motion, ``pip_along`` the
    paper's at G,
    ``margin_m``, ``condition_max`` along the motion)."""

    position_m: np.ndarray
    direction: np.ndarray
    q_goal: np.ndarray
    pip: float
    pip_along: float
    margin_m: float
    condition_max: float

    def as_dict(self) -> dict[str, Any]:
        return {"position_m": self.position_m.tolist(), "direction": self.direction.tolist(),
                "q_goal_rad": self.q_goal.tolist(), "pIp_per_m_s2": self.pip, "pIp_along_per_m_s2": self.pip_along,
                "margin_m": self.margin_m, "condition_max": self.condition_max}


def _placement(out: dict[str, np.ndarray], i: int, position: np.ndarray, u: np.ndarray) -> Placement:
    return Placement(np.array(position, dtype=np.float64), np.array(u, dtype=np.float64), out["q"][i].copy(),
                     float(out["pIp_per_m_s2"][i]), float(out["pIp_along_per_m_s2"][i]), float(out["margin_m"][i]),
                     float(out["condition_max"][i]))


COMPASS_STEPS = 1 / 16  # the compass search stops at this fraction of a grid spacing
TOLERANCE_M = 1e-5  # Nelder-Mead's, on the best placements


def refine(spec: PlaceSpec, coarse: list[dict[str, np.ndarray]], top: int) -> list[Placement]:
    """The ``top`` best placements: from the best ``2 top`` coarse points of every direction a
    compass search (every seed's neighbours a step away along ±x, ±y, ±z, all seeds in one
    batched evaluation; move to the best improvement, else halve the step, down to
    :data:`COMPASS_STEPS` of a grid spacing), then Nelder-Mead (scipy, to :data:`TOLERANCE_M`)
    from the best ``top`` distinct ones, which follows a ridge that the axis moves cannot; all confined
    to the region.  Distinct: a grid spacing apart, or another direction."""
    model, actual, ctrl, rotation = setup(spec)
    lo = np.array([r[0] for r in spec.region])
    hi = np.array([r[1] for r in spec.region])
    span = np.where(hi > lo, (hi - lo) / max(spec.count - 1, 1), 0.0)
    moves = np.concatenate([np.eye(3), -np.eye(3)])[np.tile(span > 0, 2)]  # (M, 3) along the region's free axes
    pos, val, qs, us = [], [], [], []
    for k, part in enumerate(coarse):
        obj = part["objective"]
        for i in [i for i in np.argsort(-np.nan_to_num(obj, nan=-np.inf)) if np.isfinite(obj[i])][:2 * top]:
            pos.append(part["position_m"][i])
            val.append(obj[i])
            qs.append(part["q"][i])
            us.append(spec.directions[k])
    if not pos:
        return []
    P, V, Q, U = np.array(pos), np.array(val), np.array(qs), np.array(us, dtype=np.float64)
    step = np.full(len(P), 0.5)  # in grid spacings
    while moves.size and np.any(step > COMPASS_STEPS):
        live = np.flatnonzero(step > COMPASS_STEPS)
        cand = np.clip(P[live, None, :] + step[live, None, None] * span * moves[None], lo, hi)  # (A, M, 3)
        A, M = cand.shape[:2]
        out = _by_direction(spec, model, actual, ctrl, rotation, cand.reshape(-1, 3), np.repeat(U[live], M, axis=0),
                            np.repeat(Q[live], M, axis=0))
        obj = np.nan_to_num(out["objective"].reshape(A, M), nan=-np.inf)
        best = np.argmax(obj, axis=1)
        gain = obj[np.arange(A), best] > V[live] + 1e-12 * np.abs(V[live])
        idx = live[gain]
        P[idx] = cand[gain, best[gain]]
        V[idx] = obj[gain, best[gain]]
        Q[idx] = out["q"].reshape(A, M, -1)[gain, best[gain]]
        step[live[~gain]] *= 0.5
    polished = [_polish(spec, model, actual, ctrl, rotation, P[i], U[i], Q[i], lo, hi, span)
                for i in _distinct(P, U, V, span, top)]
    ranked = sorted((p for p in polished if p is not None), key=lambda t: -t[0])
    keep = _distinct(np.array([p.position_m for _, p in ranked]).reshape(-1, 3),
                     np.array([p.direction for _, p in ranked]).reshape(-1, 3),
                     np.array([v for v, _ in ranked]), span, top)
    return [ranked[i][1] for i in keep]


def _distinct(P: np.ndarray, U: np.ndarray, V: np.ndarray, span: np.ndarray, top: int) -> list[int]:
    """Indices of the ``top`` best values that are a grid spacing apart or of another direction."""
    chosen: list[int] = []
    for i in np.argsort(-np.nan_to_num(V, nan=-np.inf)):
        if not np.isfinite(V[i]):
            break
        if all(not (np.allclose(U[i], U[j]) and np.all(np.abs(P[i] - P[j]) <= span + 1e-9)) for j in chosen):
            chosen.append(int(i))
        if len(chosen) == top:
            break
    return chosen


def _polish(spec: PlaceSpec, model: Robot, actual: Robot, ctrl: Controller, rotation: np.ndarray | None,
            start: np.ndarray, u: np.ndarray, seed_q: np.ndarray, lo: np.ndarray, hi: np.ndarray,
            span: np.ndarray) -> tuple[float, Placement] | None:
    """Nelder-Mead from ``start`` in the region; the placement it ends at, with its objective."""
    from scipy.optimize import minimize  # 0.35 s to import: only when placements are searched

    free = span > 0

    def full(x: np.ndarray) -> np.ndarray:
        p = start.copy()
        p[free] = x
        return p

    def cost(x: np.ndarray) -> float:
        p = full(x)
        if np.any(p < lo - 1e-12) or np.any(p > hi + 1e-12):
            return np.inf
        value = evaluate(spec, model, actual, ctrl, rotation, p[None], u, seed_q)["objective"][0]
        return -float(value) if np.isfinite(value) else np.inf

    x0 = start[free]
    best = x0
    if x0.size:
        simplex = np.vstack([x0, x0 + np.diag(COMPASS_STEPS * span[free])])
        res = minimize(cost, x0, method="Nelder-Mead",
                       options={"initial_simplex": simplex, "xatol": TOLERANCE_M, "fatol": 1e-12, "maxfev": 200})
        best = res.x if np.isfinite(res.fun) and res.fun <= cost(x0) else x0
    out = evaluate(spec, model, actual, ctrl, rotation, full(best)[None], u, seed_q)
    if not bool(out["admissible"][0]):
        return None
    return float(out["objective"][0]), _placement(out, 0, full(best), u)


def _by_direction(spec: PlaceSpec, model: Robot, actual: Robot, ctrl: Controller, rotation: np.ndarray | None,
                  positions: np.ndarray, directions: np.ndarray, q0: np.ndarray) -> dict[str, np.ndarray]:
    """:func:`evaluate` for placements of several directions (B, 3), one batched call per direction."""
    out: dict[str, np.ndarray] = {}
    for u in np.unique(directions, axis=0):
        rows = np.flatnonzero(np.all(directions == u, axis=1))
        part = evaluate(spec, model, actual, ctrl, rotation, positions[rows], u, q0[rows])
        for key, v in part.items():
            if key not in out:
                out[key] = np.empty((len(positions), *v.shape[1:]), dtype=v.dtype)
            out[key][rows] = v
    return out


def at_default(spec: PlaceSpec, q_goal: np.ndarray, u: np.ndarray) -> Placement | None:
    """The robot's own task (target ``q_goal``, direction ``u``) evaluated like a placement."""
    model, actual, ctrl, rotation = setup(spec)
    p = model.forward_kinematics(q_goal).position
    out = evaluate(spec, model, actual, ctrl, rotation, p[None], u, q_goal)
    return _placement(out, 0, p, u) if bool(out["admissible"][0]) else None


def slice_through(spec: PlaceSpec, best: Placement, count: int = 41) -> dict[str, np.ndarray]:
    """pI_p of ``best``'s direction over the horizontal slice of the region through it
    (count × count points, the region's x and y ranges at the optimum's z)."""
    model, actual, ctrl, rotation = setup(spec)
    (x0, x1), (y0, y1), _ = spec.region
    xs = np.linspace(x0, x1, count) if x1 > x0 else np.array([x0])
    ys = np.linspace(y0, y1, count) if y1 > y0 else np.array([y0])
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    pts = np.stack([X.ravel(), Y.ravel(), np.full(X.size, best.position_m[2])], axis=-1)
    out = evaluate(spec, model, actual, ctrl, rotation, pts, best.direction, best.q_goal)
    return {"x_m": xs, "y_m": ys, "z_m": np.array(best.position_m[2]),
            "pIp_per_m_s2": out["pIp_per_m_s2"].reshape(X.shape), "margin_m": out["margin_m"].reshape(X.shape)}


def parse_region(text: str | None, around: np.ndarray, half: float) -> tuple[tuple[float, float], ...]:
    """``x=0.3:0.7,y=-0.2:0.2,z=1.0`` (m; an axis given as one value is held there), the axes not
    given spanning ``around ± half``."""
    region = {a: (float(c - half), float(c + half)) for a, c in zip("xyz", around, strict=True)}
    for part in filter(None, (text or "").split(",")):
        name, _, rng = part.partition("=")
        bits = rng.split(":")
        if name not in region or len(bits) not in (1, 2):
            raise InvalidParameterError("--region", part, "expected x=START:STOP (m), y=..., z=... or AXIS=VALUE")
        try:
            lo, hi = float(bits[0]), float(bits[-1])
        except ValueError:
            raise InvalidParameterError("--region", part, "START and STOP must be numbers (m)") from None
        if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
            raise InvalidParameterError("--region", part, "needs finite START <= STOP (m)")
        region[name] = (lo, hi)
    return tuple(region[a] for a in "xyz")


def parse_directions(text: str | None) -> tuple[tuple[float, float, float], ...]:
    """``any`` (default: ±x, ±y, ±z) or a comma-separated subset, e.g. ``x,-z``."""
    if text is None or text == "any":
        return tuple(AXIS_DIRECTIONS.values())
    names = text.split(",")
    bad = [n for n in names if n not in AXIS_DIRECTIONS]
    if bad or len(set(names)) != len(names):
        raise InvalidParameterError("--directions", text, "must be any, or distinct axes among "
                                    + ", ".join(AXIS_DIRECTIONS))
    return tuple(AXIS_DIRECTIONS[n] for n in names)
