"""How close a configuration is to a singularity: the position Jacobian's condition number
(docs/method.md §5), over the robot's generic rank.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from motorcap.arrays import spread_points
from motorcap.dynamics.lanes import evaluate, matrix_kernel
from motorcap.dynamics.threads import in_parts
from motorcap.exceptions import SingularConfigurationError
from motorcap.robots.model import Robot

FloatArray = NDArray[np.float64]


SVD_S_EACH = 2e-6  # numpy's SVD of one 3 × n Jacobian
SINGULAR_CONDITION = 100.0  # position-Jacobian condition number beyond which a configuration is (near) singular


def position_jacobian(robot: Robot, q: ArrayLike) -> FloatArray:
    """The position rows (..., 3, n) of the end-effector's world Jacobian at ``q`` (..., n)."""
    return robot.jacobian(q)[..., :3, :]


KERNEL_CONDITION = 30.0  # below it J⁺ comes from the generated kernel (within 2e-14 of numpy's pinv)


def pseudo_inverse(J: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``J⁺`` (..., n, 3) and the singular values (..., min(3, n)) of ``J`` (..., 3, n).

    Where ``J`` is well conditioned (condition number below :data:`KERNEL_CONDITION`) both come
    from the generated one-sided Jacobi kernel (:func:`motorcap.dynamics.algorithms.pinv`, 17×
    numpy's batched SVD): within 2e-14 (relative to the largest entry) of
    :func:`numpy.linalg.pinv`.  Near-singular or rank-deficient matrices (a planar arm's, all),
    and any the rotations left unconverged, get numpy's SVD, and ``J⁺`` as ``pinv`` computes it
    to the bit (singular values below 1e-15 of the largest dropped)."""
    J = np.asarray(J, dtype=np.float64)
    n = J.shape[-1]
    if n < 3 or J.ndim < 2 or J.shape[-2] != 3:
        return _svd_pseudo_inverse(J)
    flat = J.reshape(-1, 3, n)
    out = evaluate(matrix_kernel("pinv", n), [np.ascontiguousarray(flat[:, r]) for r in range(3)])
    J_plus, s, off = out[:, :3 * n].reshape(-1, n, 3), out[:, 3 * n:3 * n + 3], out[:, -1]
    redo = ~(KERNEL_CONDITION * s[:, 2] > s[:, 0]) | ~(off <= 1e-14) | ~np.all(np.isfinite(out), axis=-1)
    if redo.any():
        J_plus[redo], s[redo] = _svd_pseudo_inverse(flat[redo])
    return J_plus.reshape(*J.shape[:-2], n, 3), s.reshape(*J.shape[:-2], 3)


def _svd_pseudo_inverse(J: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``J⁺`` and the singular values from one SVD: ``J⁺`` numpy's ``pinv``'s to the bit."""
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
