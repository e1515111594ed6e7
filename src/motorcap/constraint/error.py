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

from motorcap.arrays import inverse_abs
from motorcap.constraint.conditioning import position_jacobian, regular_condition
from motorcap.control.controller import Controller
from motorcap.dynamics.kinematics import same_kinematics
from motorcap.dynamics.rigid_body import coulomb_torques, viscous_torques
from motorcap.exceptions import InvalidParameterError
from motorcap.robots.model import Robot

FloatArray = NDArray[np.float64]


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


def pseudo_index(model: Robot, actual: Robot, controller: Controller, q: ArrayLike, qd0: ArrayLike, *,
                 allow_singular: bool = False, jacobian: FloatArray | None = None,
                 singular_values: FloatArray | None = None) -> PseudoIndex:
    """Intercept ``a'``, linear and quadratic coefficients and pI_p (Eqs. 8-9) at ``q`` for ``qd0``.

    Raises :class:`SingularConfigurationError` where the position Jacobian's condition
    number exceeds :data:`SINGULAR_CONDITION` (100; the PUMA's stretched ``qs`` has 108,
    its exact elbow singularity is at θ3 = -87.3°), unless ``allow_singular``.
    """
    q = np.asarray(q, dtype=np.float64)
    J = position_jacobian(actual, q) if jacobian is None else jacobian
    cond = regular_condition(actual, q, allow_singular, jacobian=J, singular_values=singular_values)
    t = error_terms(model, actual, controller, q, qd0, jacobian=J)
    intercept = t.kinematic + t.gravity + t.coulomb
    return PseudoIndex(intercept, t.viscous, t.velocity_product, inverse_abs(t.velocity_product), t, cond)
