"""How close a configuration is to a singularity: the position Jacobian's condition number
(docs/method.md §5), over the robot's generic rank.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from motorcap.arrays import spread_points
from motorcap.dynamics.threads import in_parts
from motorcap.exceptions import SingularConfigurationError
from motorcap.robots.model import Robot

FloatArray = NDArray[np.float64]


SVD_S_EACH = 2e-6  # numpy's SVD of one 3 × n Jacobian
SINGULAR_CONDITION = 100.0  # position-Jacobian condition number beyond which a configuration is (near) singular


def position_jacobian(robot: Robot, q: ArrayLike) -> FloatArray:
    """The position rows (..., 3, n) of the end-effector's world Jacobian at ``q`` (..., n)."""
    return robot.jacobian(q)[..., :3, :]


def pseudo_inverse(J: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``J⁺`` (..., n, 3) and the singular values (..., 3) of ``J`` (..., 3, n) from one SVD;
    ``J⁺`` as :func:`numpy.linalg.pinv` computes it (singular values below 1e-15 of the largest
    dropped), to the bit."""
    parts = in_parts(lambda x: np.linalg.svd(x, full_matrices=False), J, SVD_S_EACH)  # the same bits, on idle cores
    u, s, vt = (np.concatenate(p) for p in zip(*parts, strict=True))
    large = s > 1e-15 * np.amax(s, axis=-1, keepdims=True)
    inv = np.divide(1, s, where=large, out=np.zeros_like(s))
    return np.matmul(np.swapaxes(vt, -1, -2), np.multiply(inv[..., None], np.swapaxes(u, -1, -2))), s


def position_condition_number(robot: Robot, q: ArrayLike, *, jacobian: FloatArray | None = None,
                              singular_values: FloatArray | None = None) -> FloatArray:
    """Condition number (...) of the position Jacobian over its generic rank (``jacobian``: the
    :func:`position_jacobian` at ``q``, ``singular_values``: its singular values, when the caller
    has them already).

    A planar arm's Jacobian never spans 3 directions; its generic rank (at random
    configurations) is what a regular configuration reaches.
    """
    if singular_values is None:
        J = position_jacobian(robot, q) if jacobian is None else jacobian
        s = np.concatenate(in_parts(lambda x: np.linalg.svd(x, compute_uv=False), J, SVD_S_EACH))
    else:
        s = singular_values
    rank = generic_position_rank(robot)
    with np.errstate(divide="ignore", invalid="ignore"):  # a zero Jacobian is infinitely ill-conditioned
        cond = s[..., 0] / s[..., rank - 1]
    return np.asarray(np.where(np.isnan(cond), np.inf, cond), dtype=np.float64)


_RANKS: dict[int, tuple[object, int]] = {}  # by chain identity: the rank is asked on every call


def generic_position_rank(robot: Robot) -> int:
    """Rank of the position Jacobian at generic configurations (1..3), once per chain."""
    chain = robot.chain
    hit = _RANKS.get(id(chain))
    if hit is not None and hit[0] is chain:
        return hit[1]
    if len(_RANKS) > 256:
        _RANKS.clear()
    lo = np.where(np.isfinite(robot.lower_limits), robot.lower_limits, -np.pi)
    hi = np.where(np.isfinite(robot.upper_limits), robot.upper_limits, np.pi)
    J = robot.jacobian(lo + (hi - lo) * spread_points(8, robot.dof))[..., :3, :]
    s = np.linalg.svd(J, compute_uv=False)
    rank = max(1, int(np.max(np.sum(s > 1e-9 * s[..., :1], axis=-1))))
    _RANKS[id(chain)] = (chain, rank)
    return rank


def regular_condition(robot: Robot, q: FloatArray, allow_singular: bool = False, *,
                      jacobian: FloatArray | None = None, singular_values: FloatArray | None = None) -> FloatArray:
    """Position-Jacobian condition numbers (...) at ``q`` (..., n); raises
    :class:`SingularConfigurationError` for the first above :data:`SINGULAR_CONDITION` unless
    ``allow_singular``."""
    cond = position_condition_number(robot, q, jacobian=jacobian, singular_values=singular_values)
    if not allow_singular and np.any(~(cond <= SINGULAR_CONDITION)):
        i = int(np.argmax(np.ravel(~(cond <= SINGULAR_CONDITION))))
        raise SingularConfigurationError(np.reshape(q, (-1, q.shape[-1]))[i], float(np.ravel(cond)[i]),
                                         SINGULAR_CONDITION)
    return cond
