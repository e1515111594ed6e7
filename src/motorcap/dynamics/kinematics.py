"""Batched kinematics: forward kinematics, the geometric Jacobian, inverse kinematics.

Shapes: ``q`` is (..., n) rad (m for prismatic joints); positions (..., 3) m;
rotations (..., 3, 3); Jacobians (..., 6, n) with rows 0-2 the linear velocity of
the end-effector origin and rows 3-5 the angular velocity, both in world axes
(Pinocchio's ``LOCAL_WORLD_ALIGNED``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from motorcap.dynamics.chain import HasChain
from motorcap.dynamics.lanes import evaluate, lane_kernel
from motorcap.dynamics.states import as_states, to_chain
from motorcap.exceptions import InvalidParameterError, UnreachableTargetError

FloatArray = NDArray[np.float64]


class Pose(NamedTuple):
    """A batch of poses: ``position`` (..., 3) m and ``rotation`` (..., 3, 3)."""

    position: FloatArray
    rotation: FloatArray


def joint_frames(robot: HasChain, q: ArrayLike) -> Pose:
    """World pose of every chain joint's frame after its motion: (..., m, 3) and (..., m, 3, 3)
    for ``q`` (..., n) (``m = n`` unless mimic joints follow their leaders)."""
    c = robot.chain
    batch, (Q,) = as_states(robot, q, names=("q",))
    out = evaluate(lane_kernel(c, "frames"), [to_chain(robot, Q, True)]).reshape(*batch, c.n, 12)
    return Pose(out[..., 9:].copy(), out[..., :9].reshape(*batch, c.n, 3, 3))


def _ee_pose(robot: HasChain, frames: Pose) -> Pose:
    c = robot.chain
    if c.ee_link < 0:
        shape = frames.position.shape[:-2]
        p = np.broadcast_to(c.base_R @ c.ee_p + c.base_p, (*shape, 3)).copy()
        return Pose(p, np.broadcast_to(c.base_R @ c.ee_R, (*shape, 3, 3)).copy())
    R = frames.rotation[..., c.ee_link, :, :]
    o = frames.position[..., c.ee_link, :]
    return Pose(o + R @ c.ee_p, R @ c.ee_R)


_KINEMATIC_FIELDS = ("kind", "place_R", "place_p", "axis", "base_R", "base_p", "ee_link", "ee_R", "ee_p")


def same_kinematics(a: HasChain, b: HasChain) -> bool:
    """Whether ``a`` and ``b`` place every joint frame and the end-effector identically
    (a mass or friction error leaves the kinematics alone)."""
    if a is b:
        return True
    ca, cb = a.chain, b.chain
    if a.chain.coupling is None or b.chain.coupling is None:
        coupled = a.chain.coupling is b.chain.coupling
    else:
        coupled = all(np.array_equal(x, y) for x, y in zip(a.chain.coupling, b.chain.coupling, strict=True))
    return coupled and all(np.array_equal(getattr(ca, f), getattr(cb, f)) for f in _KINEMATIC_FIELDS)


def forward_kinematics(robot: HasChain, q: ArrayLike) -> Pose:
    """End-effector pose in the world for ``q`` (..., n)."""
    return _ee_pose(robot, joint_frames(robot, q))


def jacobian(robot: HasChain, q: ArrayLike) -> FloatArray:
    """Geometric Jacobian of the end-effector, (..., 6, n), world axes, at the end-effector origin."""
    c = robot.chain
    batch, (Q,) = as_states(robot, q, names=("q",))
    J = evaluate(lane_kernel(c, "jacobian"), [to_chain(robot, Q, True)]).reshape(*batch, 6, c.n)
    return J if c.coupling is None else np.asarray(J @ c.coupling[0], dtype=np.float64)


class IKResult(NamedTuple):
    """Outcome of :func:`solve_ik` for a batch ``...`` of targets.

    ``q`` (..., n); ``position_error_m`` and ``rotation_error_rad`` (...) the residual
    norms; ``converged`` (...) bool; ``at_limit`` (..., n) joints pinned on a limit.
    """

    q: FloatArray
    position_error_m: FloatArray
    rotation_error_rad: FloatArray
    converged: NDArray[np.bool_]
    at_limit: NDArray[np.bool_]


def _residual(robot: HasChain, q: FloatArray, p_t: FloatArray, R_t: FloatArray | None) -> FloatArray:
    pose = forward_kinematics(robot, q)
    e = p_t - pose.position
    if R_t is None:
        return e
    er = rotation_vector(R_t @ np.swapaxes(pose.rotation, -1, -2)).reshape(e.shape)
    return np.concatenate([e, er], axis=-1)


def rotation_vector(R: ArrayLike) -> FloatArray:
    """The rotation vectors (..., 3) rad (axis times angle, angle in [0, π]) of rotation
    matrices (..., 3, 3), through the unit quaternion (Shepperd's branch choice), accurate
    near 0 and near π."""
    R = np.asarray(R, dtype=np.float64)
    tr = np.trace(R, axis1=-2, axis2=-1)
    d = np.stack([tr, R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]], axis=-1)
    k = np.argmax(d, axis=-1)  # the largest of w, x, y, z, for a well-conditioned division
    q = np.empty((*R.shape[:-2], 4))
    r = lambda i, j: R[..., i, j]  # noqa: E731
    with np.errstate(divide="ignore", invalid="ignore"):  # each branch is kept only where it was chosen
        _quaternion_branches(R, tr, k, q, r)
    q = np.where(q[..., :1] < 0, -q, q)  # w >= 0: angle in [0, π]
    s = np.linalg.norm(q[..., 1:], axis=-1)
    angle = 2.0 * np.arctan2(s, q[..., 0])
    with np.errstate(invalid="ignore", divide="ignore"):
        scale = np.where(s > 1e-12, angle / np.where(s > 1e-12, s, 1.0), 2.0 / np.maximum(q[..., 0], 1e-300))
    return np.asarray(q[..., 1:] * scale[..., None], dtype=np.float64)


def _quaternion_branches(R: FloatArray, tr: FloatArray, k: NDArray[np.intp], q: FloatArray,
                         r: Callable[[int, int], FloatArray]) -> None:
    for branch in range(4):
        m = k == branch
        if not m.any():
            continue
        if branch == 0:
            w = 0.5 * np.sqrt(np.maximum(1.0 + tr, 0.0))
            f = 0.25 / w
            q[m] = np.stack([w, (r(2, 1) - r(1, 2)) * f, (r(0, 2) - r(2, 0)) * f, (r(1, 0) - r(0, 1)) * f], -1)[m]
        else:
            i = branch - 1
            j, l = (i + 1) % 3, (i + 2) % 3
            x = 0.5 * np.sqrt(np.maximum(1.0 + 2.0 * R[..., i, i] - tr, 0.0))
            f = 0.25 / x
            v = np.empty((*R.shape[:-2], 4))
            v[..., 0] = (r(l, j) - r(j, l)) * f
            v[..., 1 + i] = x
            v[..., 1 + j] = (r(j, i) + r(i, j)) * f
            v[..., 1 + l] = (r(l, i) + r(i, l)) * f
            q[m] = v[m]


def solve_ik(robot: HasChain, position: ArrayLike, rotation: ArrayLike | None = None, *,
             q0: ArrayLike | None = None, tol_m: float = 1e-10, tol_rad: float = 1e-10,
             max_iter: int = 300) -> IKResult:
    """Damped least squares inverse kinematics, batched, respecting joint limits.

    ``position`` (..., 3) m and optional ``rotation`` (..., 3, 3) are the targets of the
    end-effector; ``q0`` (..., n) the start (default: the middle of finite limits).
    Steps are clipped to the limits; the damping adapts per target (Levenberg-
    Marquardt), ending with undamped steps that polish the solution to round-off.
    Never raises for an unreachable target: see ``converged``.
    """
    n = robot.chain.dof
    p_t = np.asarray(position, dtype=np.float64)
    if p_t.shape[-1:] != (3,) or not np.all(np.isfinite(p_t)):
        raise InvalidParameterError("position", p_t, "must be finite, shape (..., 3) m")
    R_t = None
    if rotation is not None:
        R_t = np.asarray(rotation, dtype=np.float64)
        if R_t.shape[-2:] != (3, 3) or not np.all(np.isfinite(R_t)):
            raise InvalidParameterError("rotation", R_t, "must be finite, shape (..., 3, 3)")
    lo, hi = robot.chain.lower, robot.chain.upper
    if q0 is None:
        mid = np.where(np.isfinite(lo) & np.isfinite(hi), 0.5 * (lo + hi), 0.0)
        q0 = mid
    batch = np.broadcast_shapes(p_t.shape[:-1], () if R_t is None else R_t.shape[:-2],
                                np.shape(q0)[:-1])
    p_t = np.broadcast_to(p_t, (*batch, 3)).reshape(-1, 3)
    if R_t is not None:
        R_t = np.broadcast_to(R_t, (*batch, 3, 3)).reshape(-1, 3, 3)
    q = np.clip(np.broadcast_to(np.asarray(q0, dtype=np.float64), (*batch, n)).reshape(-1, n), lo, hi)
    rows = slice(0, 3) if R_t is None else slice(0, 6)
    lam = np.full(q.shape[0], 1e-2)
    err = _residual(robot, q, p_t, R_t)
    cost = np.einsum("bi,bi->b", err, err)
    stall = np.zeros(q.shape[0], dtype=np.int64)
    for _ in range(max_iter):
        J = jacobian(robot, q)[:, rows, :]
        JJt = J @ np.swapaxes(J, -1, -2)
        m = JJt.shape[-1]
        damp = (lam**2)[:, None, None] * np.eye(m)
        dq = np.einsum("bij,bi->bj", J, np.linalg.solve(JJt + damp, err[..., None])[..., 0])
        q_new = np.clip(q + dq, lo, hi)
        err_new = _residual(robot, q_new, p_t, R_t)
        cost_new = np.einsum("bi,bi->b", err_new, err_new)
        better = cost_new < cost
        q = np.where(better[:, None], q_new, q)
        err = np.where(better[:, None], err_new, err)
        stall = np.where(better, 0, stall + 1)
        cost = np.where(better, cost_new, cost)
        lam = np.where(better, np.maximum(lam * 0.3, 1e-9), np.minimum(lam * 10.0, 1e3))
        if np.all(stall >= 4):
            break
    pos_err = np.linalg.norm(err[:, :3], axis=-1)
    rot_err = np.linalg.norm(err[:, 3:], axis=-1) if R_t is not None else np.zeros_like(pos_err)
    converged = (pos_err <= tol_m) & (rot_err <= tol_rad)
    span = np.maximum(hi - lo, 1.0)
    at_limit = (np.abs(q - lo) < 1e-9 * span) | (np.abs(q - hi) < 1e-9 * span)
    return IKResult(q.reshape(*batch, n), pos_err.reshape(batch), rot_err.reshape(batch),
                    converged.reshape(batch), at_limit.reshape(*batch, n))


def inverse_kinematics(robot: HasChain, position: ArrayLike, rotation: ArrayLike | None = None, *,
                       q0: ArrayLike | None = None, tol_m: float = 1e-10, tol_rad: float = 1e-10) -> FloatArray:
    """Like :func:`solve_ik` but returns ``q`` (..., n) and raises
    :class:`UnreachableTargetError` naming the first target that was not reached."""
    res = solve_ik(robot, position, rotation, q0=q0, tol_m=tol_m, tol_rad=tol_rad)
    bad = np.argwhere(~np.atleast_1d(res.converged))
    if bad.size:
        i = int(bad[0, 0])
        flat_lim = np.atleast_2d(res.at_limit.reshape(-1, robot.chain.dof))[i]
        target = np.atleast_2d(np.asarray(position, dtype=np.float64).reshape(-1, 3))
        target_i = target[min(i, target.shape[0] - 1)]
        pinned = [robot.chain.joint_names[j] for j in np.flatnonzero(flat_lim)]
        reason = (f"joint limit of {', '.join(pinned)} blocks it" if pinned
                  else "outside the workspace or at a singularity")
        raise UnreachableTargetError(target_i, float(np.ravel(res.position_error_m)[i]),
                                     float(np.ravel(res.rotation_error_rad)[i]), reason)
    return res.q
