"""The speed-accuracy constraint (paper Eq. 3) and the pseudo index of performance (Eqs. 8-9).

For a target configuration ``q`` (..., n) rad and a joint velocity ``qd`` (..., n) rad/s,
the quasi-static Cartesian error of the end-effector (``d = p_actual - p_desired``, m) is

    d = C(q) - J(q) K [ΔG(q) + ΔV(sign qd) + ΔB qd + Δh(q, qd)]

with ``Δ = actual - model``, ``K`` the controller's compliance and ``J`` the position
rows of the actual robot's world Jacobian.  With ``qd = ρ qd0`` every term is a
polynomial in ρ: ``d = a' + b ρ + c ρ²`` and ``pI_p = 1 / |u·c|`` (docs/method.md §5).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from motorcap.control import Controller
from motorcap.dynamics.kinematics import same_kinematics
from motorcap.dynamics.rigid_body import coulomb_torques, viscous_torques
from motorcap.exceptions import InvalidParameterError, SingularConfigurationError
from motorcap.robots.model import Robot

FloatArray = NDArray[np.float64]
AXES = ("x", "y", "z")
SINGULAR_CONDITION = 100.0  # position-Jacobian condition number beyond which a configuration is (near) singular


class ErrorTerms(NamedTuple):
    """Signed parts of the Cartesian error (each (..., 3) m); they add up to ``total``."""

    kinematic: FloatArray
    gravity: FloatArray
    coulomb: FloatArray
    viscous: FloatArray
    velocity_product: FloatArray
    total: FloatArray
    joint_error: FloatArray  # (..., n) rad, e = q_d - q = K Δτ (kinematics excluded)


def _check_pair(model: Robot, actual: Robot) -> None:
    if model.dof != actual.dof:
        raise InvalidParameterError("actual robot", actual.dof, f"must have the model's {model.dof} joints")


def position_jacobian(robot: Robot, q: ArrayLike) -> FloatArray:
    """The position rows (..., 3, n) of the end-effector's world Jacobian at ``q`` (..., n)."""
    return robot.jacobian(q)[..., :3, :]


def kinematic_error(model: Robot, actual: Robot, q: FloatArray) -> FloatArray:
    """``C(q)``: the actual end-effector position minus the model's (..., 3) m; exactly 0
    without a kinematic error (only masses or friction differ)."""
    if same_kinematics(model, actual):
        return np.zeros((*np.shape(q)[:-1], 3))
    return actual.forward_kinematics(q).position - model.forward_kinematics(q).position


def error_terms(model: Robot, actual: Robot, controller: Controller, q: ArrayLike, qd: ArrayLike, *,
                jacobian: FloatArray | None = None) -> ErrorTerms:
    """The terms of Eq. 3 at ``q`` (..., n) and ``qd`` (..., n); ``jacobian`` is the actual
    robot's :func:`position_jacobian` at ``q`` when the caller has it already."""
    _check_pair(model, actual)
    q = np.asarray(q, dtype=np.float64)
    qd = np.asarray(qd, dtype=np.float64)
    q, qd = np.broadcast_arrays(q, qd)
    J = position_jacobian(actual, q) if jacobian is None else jacobian
    dtau = {
        "gravity": actual.gravity_torques(q) - model.gravity_torques(q),
        "coulomb": coulomb_torques(actual, qd) - coulomb_torques(model, qd),
        "viscous": viscous_torques(actual, qd) - viscous_torques(model, qd),
        "velocity_product": actual.velocity_product_torques(q, qd) - model.velocity_product_torques(q, qd),
    }
    joint = {k: controller.joint_error(model, q, v) for k, v in dtau.items()}
    cart = {k: -np.einsum("...ij,...j->...i", J, v) for k, v in joint.items()}
    kin = kinematic_error(model, actual, q)
    total = kin + cart["gravity"] + cart["coulomb"] + cart["viscous"] + cart["velocity_product"]
    return ErrorTerms(kin, cart["gravity"], cart["coulomb"], cart["viscous"], cart["velocity_product"], total,
                      sum(joint.values()))  # type: ignore[arg-type]


def quasi_static_error(model: Robot, actual: Robot, controller: Controller, q: ArrayLike,
                       qd: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """The paper's simulation: ``e = K (rne_actual - rne_model)`` at ``qdd = 0`` and
    ``d = C - J e``.  Returns ``(d (..., 3) m, e (..., n) rad)``; computed from whole
    inverse-dynamics calls, independently of :func:`error_terms`."""
    _check_pair(model, actual)
    q, qd = np.broadcast_arrays(np.asarray(q, dtype=np.float64), np.asarray(qd, dtype=np.float64))
    zero = np.zeros(q.shape[-1])
    dtau = actual.inverse_dynamics(q, qd, zero) - model.inverse_dynamics(q, qd, zero)
    e = controller.joint_error(model, q, dtau)
    J = position_jacobian(actual, q)
    return kinematic_error(model, actual, q) - np.einsum("...ij,...j->...i", J, e), e


class PseudoIndex(NamedTuple):
    """Eq. 8 coefficients at ``q``, for ``qd = ρ qd0`` (each (..., 3) per axis x, y, z):
    ``d = intercept + linear ρ + quadratic ρ²`` (m, with ρ in the unit that ``qd0`` is
    per), and ``pIp = 1 / |quadratic|`` (inf where the velocity-product error vanishes)."""

    intercept: FloatArray
    linear: FloatArray
    quadratic: FloatArray
    pIp: FloatArray
    terms: ErrorTerms  # at ρ = 1
    condition_number: FloatArray  # (...) of the position Jacobian on the robot's generic rank


def inverse_abs(c: ArrayLike) -> FloatArray:
    """``1 / |c|`` with ``inf`` where ``c == 0``."""
    c = np.abs(np.asarray(c, dtype=np.float64))
    with np.errstate(divide="ignore"):
        return np.where(c > 0, 1.0 / np.where(c > 0, c, 1.0), np.inf)


def position_condition_number(robot: Robot, q: ArrayLike, *, jacobian: FloatArray | None = None) -> FloatArray:
    """Condition number (...) of the position Jacobian over its generic rank (``jacobian``: the
    :func:`position_jacobian` at ``q`` when the caller has it already).

    A planar arm's Jacobian never spans 3 directions; its generic rank (at random
    configurations) is what a regular configuration reaches.
    """
    J = position_jacobian(robot, q) if jacobian is None else jacobian
    s = np.linalg.svd(J, compute_uv=False)
    rank = generic_position_rank(robot)
    with np.errstate(divide="ignore", invalid="ignore"):  # a zero Jacobian is infinitely ill-conditioned
        cond = s[..., 0] / s[..., rank - 1]
    return np.asarray(np.where(np.isnan(cond), np.inf, cond), dtype=np.float64)


def generic_position_rank(robot: Robot) -> int:
    """Rank of the position Jacobian at generic configurations (1..3)."""
    rng = np.random.default_rng(12345)
    lo = np.where(np.isfinite(robot.lower_limits), robot.lower_limits, -np.pi)
    hi = np.where(np.isfinite(robot.upper_limits), robot.upper_limits, np.pi)
    J = robot.jacobian(rng.uniform(lo, hi, (8, robot.dof)))[..., :3, :]
    s = np.linalg.svd(J, compute_uv=False)
    return max(1, int(np.max(np.sum(s > 1e-9 * s[..., :1], axis=-1))))


def pseudo_index(model: Robot, actual: Robot, controller: Controller, q: ArrayLike, qd0: ArrayLike, *,
                 allow_singular: bool = False, jacobian: FloatArray | None = None) -> PseudoIndex:
    """Intercept ``a'``, linear and quadratic coefficients and pI_p (Eqs. 8-9) at ``q`` for ``qd0``.

    Raises :class:`SingularConfigurationError` where the position Jacobian's condition
    number exceeds :data:`SINGULAR_CONDITION` (100; the PUMA's stretched ``qs`` has 108,
    its exact elbow singularity is at θ3 = -87.3°), unless ``allow_singular``.
    """
    q = np.asarray(q, dtype=np.float64)
    J = position_jacobian(actual, q) if jacobian is None else jacobian
    cond = regular_condition(actual, q, allow_singular, jacobian=J)
    t = error_terms(model, actual, controller, q, qd0, jacobian=J)
    intercept = t.kinematic + t.gravity + t.coulomb
    return PseudoIndex(intercept, t.viscous, t.velocity_product, inverse_abs(t.velocity_product), t, cond)


def regular_condition(robot: Robot, q: FloatArray, allow_singular: bool = False, *,
                      jacobian: FloatArray | None = None) -> FloatArray:
    """Position-Jacobian condition numbers (...) at ``q`` (..., n); raises
    :class:`SingularConfigurationError` for the first above :data:`SINGULAR_CONDITION` unless
    ``allow_singular``."""
    cond = position_condition_number(robot, q, jacobian=jacobian)
    if not allow_singular and np.any(~(cond <= SINGULAR_CONDITION)):
        i = int(np.argmax(np.ravel(~(cond <= SINGULAR_CONDITION))))
        raise SingularConfigurationError(np.reshape(q, (-1, q.shape[-1]))[i], float(np.ravel(cond)[i]),
                                         SINGULAR_CONDITION)
    return cond


def along(vectors: FloatArray, direction: ArrayLike) -> FloatArray:
    """Components ``u·v`` (...) of vectors (..., 3) along the unit ``direction`` (3,)."""
    return np.asarray(np.einsum("...i,i->...", vectors, unit_direction(direction)), dtype=np.float64)


def unit_direction(direction: ArrayLike | str) -> FloatArray:
    """A unit 3-vector from ``'x'``, ``'-y'``... or three numbers; zero length is an error."""
    if isinstance(direction, str):
        text = direction.strip().lower()
        sign = -1.0 if text.startswith("-") else 1.0
        name = text.lstrip("+-")
        if name in AXES:
            u = np.zeros(3)
            u[AXES.index(name)] = sign
            return u
        raise InvalidParameterError("direction", direction, "must be x, y, z (optionally signed) or ux,uy,uz")
    u = np.asarray(direction, dtype=np.float64)
    if u.shape != (3,) or not np.all(np.isfinite(u)):
        raise InvalidParameterError("direction", direction, "must be 3 finite numbers")
    if np.abs(u).max() > 0:
        u = u / np.abs(u).max()  # no overflow in the norm of 1e308-sized components
    norm = float(np.linalg.norm(u))
    if norm < 1e-12:
        raise InvalidParameterError("direction", direction, "must have non-zero length")
    return np.asarray(u / norm, dtype=np.float64)


def index_of_difficulty(distance: ArrayLike, tolerance: ArrayLike) -> FloatArray:
    """Robot index of difficulty ``I_d^r = log2(2 D / ε)`` (bits), Eq. 4; D, ε > 0 in one unit."""
    D = np.asarray(distance, dtype=np.float64)
    eps = np.asarray(tolerance, dtype=np.float64)
    if np.any(~(D > 0)) or np.any(~np.isfinite(D)):
        raise InvalidParameterError("distance", distance, "must be finite and > 0")
    if np.any(~(eps > 0)) or np.any(~np.isfinite(eps)):
        raise InvalidParameterError("tolerance", tolerance, "must be finite and > 0")
    return np.asarray(np.log2(2.0 * D / eps), dtype=np.float64)


def index_of_performance(distance: ArrayLike, tolerance: ArrayLike, t_mt: ArrayLike) -> FloatArray:
    """Robot index of performance ``I_p^r = I_d^r / T_mt`` (bits/s), Eq. 5; ``T_mt`` > 0 s."""
    T = np.asarray(t_mt, dtype=np.float64)
    if np.any(~(T > 0)) or np.any(~np.isfinite(T)):
        raise InvalidParameterError("T_mt", t_mt, "movement time must be finite and > 0 s")
    return index_of_difficulty(distance, tolerance) / T
