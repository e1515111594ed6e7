"""The paper's reaching task (docs/method.md §9): target G, starts S at distances D along -u, speeds.

The start of each distance is found by inverse kinematics (same orientation as G
when the robot has 6 or more joints), polished to round-off.  Motion is joint
interpolated: ``θ_diff = θ_G - θ_S``, cruise velocity ``ρ θ_diff`` with ``ρ = 1/T_mt``;
the trapezoid reaches cruise by S and stops at ``E = θ_G + margin θ_diff``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from motorcap.arrays import frozen_array, spread_points
from motorcap.constraint.conditioning import SINGULAR_CONDITION, generic_position_rank, position_condition_number
from motorcap.dynamics.kinematics import solve_ik
from motorcap.exceptions import (
    InvalidParameterError,
    ResourceLimitError,
    SingularConfigurationError,
    UnreachableTargetError,
)
from motorcap.geometry import unit_direction
from motorcap.robots.model import Robot
from motorcap.units import INCH

FloatArray = NDArray[np.float64]
PAPER_DISTANCES_IN = (2.0, 4.0, 8.0, 16.0)
STATIONARY_RAD = 1e-9  # a joint moving less than this over S→G is stationary
MAX_SPEEDS = 100_000  # movement times in one sweep
MAX_DISTANCES = 1_000  # distances of one task


@dataclass(frozen=True)
class ReachingTask:
    """Target ``q_goal`` (n,), unit ``direction`` (3,), per distance: ``distances_m`` (k,),
    ``q_start`` (k, n) and ``theta_diff`` (k, n) rad (exact zeros for stationary joints);
    ``margin`` is the fraction of ``theta_diff`` travelled before S and after G."""

    robot_name: str
    q_goal: FloatArray
    direction: FloatArray
    distances_m: FloatArray
    q_start: FloatArray
    theta_diff: FloatArray
    margin: float

    @property
    def q_end(self) -> FloatArray:
        """(k, n) where each motion stops, beyond G on the same joint line."""
        return np.asarray(self.q_goal + self.margin * self.theta_diff, dtype=np.float64)

    @property
    def q_pre(self) -> FloatArray:
        """(k, n) where each motion starts accelerating, before S."""
        return np.asarray(self.q_start - self.margin * self.theta_diff, dtype=np.float64)


def reaching_task(robot: Robot, q_goal: ArrayLike, distances_m: ArrayLike | None = None,
                  direction: ArrayLike | str = "x", *, keep_orientation: bool | None = None,
                  margin: float = 0.3) -> ReachingTask:
    """Build the task: starts at ``p_G - D u`` for each distance (default 2, 4, 8, 16 in).

    Raises :class:`UnreachableTargetError` naming the distance whose start inverse
    kinematics cannot reach, :class:`SingularConfigurationError` for a singular target
    or start, and :class:`InvalidParameterError` when the motion (with ``margin``)
    leaves the joint limits.
    """
    q_goal = np.asarray(q_goal, dtype=np.float64)
    if q_goal.shape != (robot.dof,) or not np.all(np.isfinite(q_goal)):
        raise InvalidParameterError("target q", q_goal, f"must be {robot.dof} finite joint values")
    D = np.asarray(inches_default(distances_m), dtype=np.float64)
    if D.ndim != 1 or D.size == 0 or np.any(~(D > 0)) or not np.all(np.isfinite(D)):
        raise InvalidParameterError("distances", distances_m, "must be one or more finite distances > 0")
    if D.size > MAX_DISTANCES:
        raise ResourceLimitError("the reaching task", f"{D.size:,} distances (one inverse kinematics each)",
                                 f"{MAX_DISTANCES:,}", "give fewer distances")
    if not (np.isfinite(margin) and margin >= 0):
        raise InvalidParameterError("margin", margin, "must be >= 0")
    u = task_direction(robot, direction)
    J = robot.jacobian(q_goal)[:3]
    if float(np.linalg.norm(u @ J)) <= 1e-9 * max(float(np.abs(J).max()), 1e-300):
        raise InvalidParameterError(
            "direction", u.tolist(), f"no joint of {robot.name} moves the end-effector along it at the target; "
            "choose another --direction or target, or, if the end-effector sits on the last joint's axis, give it an "
            "offset (tool_xyz_m under [end_effector] in the sidecar NAME.motorcap.toml)")
    cond = float(position_condition_number(robot, q_goal))
    if not cond <= SINGULAR_CONDITION:
        raise SingularConfigurationError(q_goal, cond, SINGULAR_CONDITION, "choose another target configuration")
    keep = robot.dof >= 6 if keep_orientation is None else keep_orientation
    goal = robot.forward_kinematics(q_goal)
    starts = []
    guess = q_goal
    for Di in np.sort(D):  # continuation from the nearest start outward
        res = solve_ik(robot, goal.position - Di * u, goal.rotation if keep else None, q0=guess)
        if not bool(res.converged):
            pinned = [robot.joint_names[j] for j in np.flatnonzero(res.at_limit)]
            why = f"joint limit of {', '.join(pinned)}" if pinned else "outside the workspace"
            raise UnreachableTargetError(
                goal.position - Di * u, float(res.position_error_m), float(res.rotation_error_rad),
                f"{why}; the target G is at {_short_vec(goal.position)} m, so choose smaller --distances-in, another "
                "--direction or another --q", what=f"start S for D = {Di:.4g} m ({Di / INCH:.4g} in) at")
        guess = res.q
        starts.append((Di, res.q))
    order = {float(Di): q for Di, q in starts}
    q_start = np.array([order[float(Di)] for Di in D])
    diff = q_goal - q_start
    diff = np.where(np.abs(diff) < STATIONARY_RAD, 0.0, diff)
    task = ReachingTask(robot.name, frozen_array(q_goal, q_goal.shape, "q_goal"), u, frozen_array(D, D.shape, "D"),
                        frozen_array(q_start, q_start.shape, "q_start"), frozen_array(diff, diff.shape, "diff"),
                        float(margin))
    for k, Di in enumerate(D):
        c = float(position_condition_number(robot, q_start[k]))
        if not c <= SINGULAR_CONDITION:
            raise SingularConfigurationError(q_start[k], c, SINGULAR_CONDITION, f"start for D = {Di:.4g} m")
        for name, q in (("before S", task.q_pre[k]), ("after G", task.q_end[k])):
            bad = np.flatnonzero((q < robot.lower_limits) | (q > robot.upper_limits))
            if bad.size:
                j = int(bad[0])
                raise InvalidParameterError(
                    f"motion for D = {Di:.4g} m", np.degrees(q[j]),
                    f"joint {robot.joint_names[j]} leaves its limits "
                    f"[{np.degrees(robot.lower_limits[j]):.4g}, {np.degrees(robot.upper_limits[j]):.4g}] deg "
                    f"{name} (margin {margin:g} of the S-G motion); choose another target or smaller distances")
    return task


def inches_default(distances_m: ArrayLike | None) -> FloatArray:
    """The given distances (m), or the paper's 2, 4, 8, 16 in."""
    if distances_m is None:
        return np.asarray(PAPER_DISTANCES_IN, dtype=np.float64) * INCH
    return np.atleast_1d(np.asarray(distances_m, dtype=np.float64))


def tmt_sweep(start: float, stop: float, step: float) -> FloatArray:
    """Movement times ``start, start + step, ..., stop`` (inclusive, s); all must be > 0."""
    for name, v in (("--tmt START", start), ("--tmt STOP", stop), ("--tmt STEP", step)):
        if not np.isfinite(v) or v <= 0:
            raise InvalidParameterError(name, v, "must be finite and > 0 s (--tmt START:STOP:STEP, or tmt_s in a "
                                                 "study)")
    if stop < start:
        raise InvalidParameterError("--tmt START:STOP", (start, stop), "STOP must be >= START (or in a study's tmt_s, "
                                                                       "stop >= start)")
    steps = np.floor((stop - start) / step + 1e-9)
    if steps + 1 > MAX_SPEEDS:
        raise ResourceLimitError("the T_mt sweep", f"{steps + 1:.3g} movement times", f"{MAX_SPEEDS:,}",
                                 "use a larger STEP in --tmt START:STOP:STEP")
    return np.round(start + step * np.arange(int(steps) + 1, dtype=np.float64), 12)


DIRECTIONS = ("x", "-x", "y", "-y", "z", "-z")


class TaskChoice(NamedTuple):
    """A reaching task and how it was chosen: ``chosen`` names what motorcap picked
    (``target``, ``direction``, ``distances``), ``notes`` say why, in words, and ``warnings``
    what the user should know about the task (joints that take no part)."""

    task: ReachingTask
    chosen: tuple[str, ...]
    notes: tuple[str, ...]
    warnings: tuple[str, ...] = ()


def candidate_targets(robot: Robot, count: int = 256, band: float = 0.35, seed: int = 0) -> FloatArray:
    """Reproducible candidate targets (count, n): the middle of the joint ranges first, then
    uniform draws within ``band`` of each range's half-width around its middle (±band·π for
    unlimited joints), ordered: those the arm can hold against gravity within its torque limits
    first, then those above the base, then by position-Jacobian condition number (best first)."""
    lo, hi = robot.lower_limits, robot.upper_limits
    finite = np.isfinite(lo) & np.isfinite(hi)
    mid = np.where(finite, 0.5 * (np.where(finite, lo, 0.0) + np.where(finite, hi, 0.0)), 0.0)
    half = np.where(finite, 0.5 * (np.where(finite, hi, 1.0) - np.where(finite, lo, 0.0)), np.pi)
    rng = np.random.default_rng(seed)
    q = mid + band * half * rng.uniform(-1.0, 1.0, (count, robot.dof))
    q[0] = mid
    cond = position_condition_number(robot, q)
    cond = np.where(np.isfinite(cond), cond, np.inf)
    up = -robot.gravity / max(float(np.linalg.norm(robot.gravity)), 1e-300)
    below = robot.forward_kinematics(q).position @ up <= robot.base[:3, 3] @ up  # under the base: into the table
    order = np.lexsort((cond, below, ~holds_at_rest(robot, q)))
    return np.asarray(q[order], dtype=np.float64)


def holds_at_rest(robot: Robot, q: ArrayLike) -> NDArray[np.bool_]:
    """Whether the arm can hold ``q`` (..., n) against gravity within its torque limits (...)."""
    return np.asarray(np.all(np.abs(robot.gravity_torques(q)) <= robot.torque_limits, axis=-1))


def _fitting_prefix(robot: Robot, q: FloatArray, u: FloatArray, D: FloatArray, keep: bool,
                    margin: float) -> tuple[int, float]:
    """How many of the sorted distances ``D`` (a prefix) make a valid task at target ``q`` along
    ``u``, checked in one batched IK; and the worst condition number along those motions."""
    goal = robot.forward_kinematics(q)
    res = solve_ik(robot, goal.position - D[:, None] * u, goal.rotation if keep else None,
                   q0=np.broadcast_to(q, (D.size, robot.dof)))
    lo, hi = robot.lower_limits, robot.upper_limits
    fit, worst = 0, float(position_condition_number(robot, q))
    for k in range(D.size):
        if not bool(res.converged[k]):
            break
        diff = q - res.q[k]
        path = res.q[k] + np.linspace(-margin, 1.0 + margin, 7)[:, None] * diff
        if np.any(path < lo) or np.any(path > hi):
            break
        cond = float(np.max(position_condition_number(robot, path)))
        if not cond <= SINGULAR_CONDITION:
            break
        fit, worst = k + 1, max(worst, cond)
    return fit, worst


def reach_bound(robot: Robot) -> float:
    """An upper bound (m) on how far the end-effector can get from the first joint: the sum of the
    joint placements' and the tool's offsets (prismatic joints: plus their travel)."""
    offsets = sum(float(np.linalg.norm(j.placement[:3, 3])) for j in robot.joints[1:])
    travel = sum(float(j.upper - j.lower) for j in robot.joints if j.kind == "prismatic"
                 and np.isfinite(j.upper - j.lower))
    infinite = any(j.kind == "prismatic" and not np.isfinite(j.upper - j.lower) for j in robot.joints)
    ee = robot.end_effector
    tool = float(np.linalg.norm(ee.offset[:3, 3])) if ee is not None else 0.0
    return np.inf if infinite else offsets + travel + tool


def _check_reach(robot: Robot, D: FloatArray) -> None:
    """Refuse at once a distance no two reachable points are apart (|S - G| <= twice the reach)."""
    bound = 2.0 * reach_bound(robot)
    if D.size and float(np.max(D)) > bound:
        raise InvalidParameterError("distances", f"{float(np.max(D)) / INCH:g} in",
                                    f"longer than any motion of {robot.name} (its end-effector stays within "
                                    f"{bound / 2:.3g} m of its first joint, so S and G are at most "
                                    f"{bound / INCH:.3g} in apart); give smaller --distances-in")


def choose_task(robot: Robot, q_goal: ArrayLike | None = None, direction: ArrayLike | str | None = None,
                distances_m: ArrayLike | None = None, *, margin: float = 0.3) -> TaskChoice:
    """The reaching task, choosing whatever is not given (the target, then the direction, then the
    distances: one decision after the other, each with the words that say what was chosen).

    * target: the robot's named ``qg`` if it has one, else the best-conditioned of
      :func:`candidate_targets` at which the task fits;
    * direction: ``x`` with a named ``qg``, else of ±x, ±y, ±z the one along which the most
      distances fit (path inside the limits, condition number <= 100 all along it), ties to the
      best-conditioned motions, then to the order x, -x, y, -y, z, -z;
    * distances: the paper's 2, 4, 8, 16 in, or the largest prefix of them that fits (given
      distances must all fit).

    Raises what :func:`reaching_task` raises when nothing fits, with what to set.
    """
    if distances_m is not None:
        _check_reach(robot, np.atleast_1d(np.asarray(distances_m, dtype=np.float64)))
    chosen: list[str] = []
    notes: list[str] = []
    warnings: list[str] = []
    named = q_goal is None and "qg" in robot.configurations
    if q_goal is not None:
        targets = np.asarray(q_goal, dtype=np.float64)[None]
    elif named:
        targets = robot.configuration("qg")[None]
    else:
        targets = candidate_targets(robot)
        chosen.append("target")
    if direction is not None:
        dirs: list[ArrayLike | str] = [direction]
    elif named:
        dirs = ["x"]
    else:
        dirs = list(DIRECTIONS)
        chosen.append("direction")
    D = np.sort(inches_default(distances_m))
    need_all = distances_m is not None
    keep = robot.dof >= 6
    if not chosen:  # nothing to choose: build it as asked
        return TaskChoice(reaching_task(robot, targets[0], distances_m, dirs[0], margin=margin), (), ())
    keys: list[tuple[int, float, int, int]] = []
    for i, q in enumerate(targets[:16]):
        if not float(position_condition_number(robot, q)) <= SINGULAR_CONDITION:
            continue
        for d, dname in enumerate(dirs):
            fit, worst = _fitting_prefix(robot, q, task_direction(robot, dname), D, keep, margin)
            if fit == 0 or (need_all and fit < D.size):
                continue
            keys.append((-fit, worst, i, d))
        if keys and -min(keys)[0] == D.size:
            break
    # the best candidate that the task itself builds: the chooser solves each start from G, the task
    # steps out from the previous start, and on a redundant arm the two can reach different starts
    best, task = None, None
    for key in sorted(keys):
        try:
            task = reaching_task(robot, targets[key[2]], D[:-key[0]], dirs[key[3]], margin=margin)
        except (InvalidParameterError, UnreachableTargetError, SingularConfigurationError):
            continue
        best = key
        break
    if best is None:
        raise InvalidParameterError(
            "task distances (in)", [float(x / INCH) for x in D],
            f"no target and direction of {robot.name} that motorcap tried fit "
            f"{'these distances' if need_all else 'even the smallest'} within its joint limits and workspace; "
            + (_why_no_line(robot, targets[0]) or "give smaller --distances-in, or --q and --direction"))
    assert task is not None
    fit, i, d = -best[0], best[2], best[3]
    idle = [robot.joint_names[j] for j in still_joints(robot, task.q_goal)]
    if idle:
        axes = "its axis" if len(idle) == 1 else "their axes"
        warnings.append(f"warning: {', '.join(idle)} cannot move the end-effector's position (it lies on {axes}), so "
                        "takes no part in pI_p; to include it, offset the end-effector (tool_xyz_m under "
                        "[end_effector] in the sidecar NAME.motorcap.toml)")
    if "target" in chosen and not bool(holds_at_rest(robot, task.q_goal)):
        tau = np.abs(robot.gravity_torques(task.q_goal)) / robot.torque_limits
        j = int(np.argmax(tau))
        warnings.append(f"warning: no target motorcap tried both fits the task and holds against gravity: at G, "
                        f"{robot.joint_names[j]} needs {tau[j]:.3g}× its torque limit at rest, so trials will "
                        "saturate; give --q (a target within the limits) or the actual torque limits in the sidecar")
    if "target" in chosen:
        p_goal = _short_vec(robot.forward_kinematics(task.q_goal).position)
        cond = float(position_condition_number(robot, task.q_goal))
        notes.append(f"target G = {format_joints(robot, task.q_goal)} (end-effector at {p_goal} m): the "
                     f"best-conditioned of {len(targets)} reproducible candidates near the middle of the joint ranges "
                     f"(position-Jacobian condition number {cond:.3g}, at most {best[1]:.3g} along the motions)")
    if "direction" in chosen:
        notes.append(f"direction {dirs[d]!s}: of ±x, ±y, ±z, the one along which the most distances fit, with the "
                     "best-conditioned motions")
    if fit < D.size:
        chosen.append("distances")
        notes.append(f"distances {', '.join(f'{x / INCH:g}' for x in D[:fit])} in; "
                     f"{', '.join(f'{x / INCH:g}' for x in D[fit:])} in do not fit the limits or workspace there")
    return TaskChoice(task, tuple(chosen), tuple(notes), tuple(warnings))


def _why_no_line(robot: Robot, q: FloatArray) -> str:
    """Why the end-effector cannot move along a straight line at all, with what would make it, or
    "" when it can (the reaching task needs two joints that move its position independently)."""
    still = [robot.joint_names[j] for j in still_joints(robot, q)]
    ee = robot.end_effector.name if robot.end_effector else "the end-effector"
    rank = generic_position_rank(robot)
    if rank == 2 and robot.dof == 2 and not _moves_in_a_plane(robot):
        return (f"{ee!r} of this 2-joint arm moves on a curved surface (a sphere for a pan-tilt), on which no straight "
                "line lies: the reaching task needs a third joint (or a prismatic one) that moves it")
    if rank >= 2:
        return ""
    if still:
        axes = "its axis" if len(still) == 1 else "their axes"
        return (f"{', '.join(still)} cannot move {ee!r} (it lies on {axes}), so the end-effector moves on a circle, "
                "not along a line: give it an offset from the last joint (tool_xyz_m under [end_effector] in the "
                "sidecar NAME.motorcap.toml) or choose another --ee")
    return (f"{ee!r} moves along a curve only (one independent direction), not along a line: the task needs an arm "
            "with at least two joints that move the end-effector; choose another --ee")


def _moves_in_a_plane(robot: Robot) -> bool:
    """Whether the end-effector's reachable positions lie in one plane (at random configurations)."""
    return plane_normal(robot) is not None


_PLANES: dict[int, tuple[object, FloatArray | None]] = {}  # by chain identity


def plane_normal(robot: Robot) -> FloatArray | None:
    """The unit normal (3,) of the plane the end-effector moves in, or None when it moves in 3-D
    (from the positions at 32 configurations spread evenly over the joint ranges; to 1e-5 of their
    spread, as a URDF's rounded angles leave it: 1.5708 for π/2 tilts a plane by 7e-6 rad)."""
    hit = _PLANES.get(id(robot.chain))
    if hit is not None and hit[0] is robot.chain:
        return hit[1]
    if len(_PLANES) > 256:
        _PLANES.clear()
    lo = np.where(np.isfinite(robot.lower_limits), robot.lower_limits, -np.pi)
    hi = np.where(np.isfinite(robot.upper_limits), robot.upper_limits, np.pi)
    p = robot.forward_kinematics(lo + (hi - lo) * spread_points(32, robot.dof)).position
    _, s, vt = np.linalg.svd(p - p.mean(axis=0))
    normal = np.asarray(vt[2], dtype=np.float64) if s[2] <= 1e-9 * max(float(s[0]), 1e-300) else None
    _PLANES[id(robot.chain)] = (robot.chain, normal)
    return normal


def task_direction(robot: Robot, direction: ArrayLike | str) -> FloatArray:
    """The unit direction (3,) of the task: ``direction``, or for an arm that moves in a plane its
    projection on that plane when it lies within 1e-3 rad of it (so ``x`` means the plane's x
    however a file's rounded angles tilt it)."""
    u = unit_direction(direction)
    n = plane_normal(robot)
    if n is None or abs(float(u @ n)) > 1e-3:
        return u
    v = u - float(u @ n) * n
    return np.asarray(v / np.linalg.norm(v), dtype=np.float64)


def format_joints(robot: Robot, q: ArrayLike) -> str:
    """``q`` (n,) as text: revolute joints in degrees, prismatic in metres."""
    kinds = [j.kind for j in robot.actuated]
    parts = [f"{np.degrees(v):.4g}°" if k == "revolute" else f"{v:.4g} m" for v, k in zip(np.asarray(q), kinds,
                                                                                      strict=True)]
    return "[" + ", ".join(parts) + "]"


def still_joints(robot: Robot, q: ArrayLike) -> NDArray[np.intp]:
    """Indices of the joints whose motion does not move the end-effector's position at ``q`` (n,):
    their column of the position Jacobian is zero (the end-effector lies on their axes)."""
    J = robot.jacobian(np.asarray(q, dtype=np.float64))[:3]
    scale = max(float(np.abs(J).max()), 1e-300)
    return np.flatnonzero(np.linalg.norm(J, axis=0) <= 1e-9 * scale)


def _short_vec(v: ArrayLike) -> str:
    return "[" + ", ".join(f"{x:.4f}" for x in np.asarray(v, dtype=np.float64)) + "]"
