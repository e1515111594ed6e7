"""Batched rigid-body dynamics of a chain (a :class:`~motorcap.dynamics.chain.HasChain`: a robot).

Every function takes arrays of shape ``(..., n)`` (broadcast against each other)
and returns ``(..., n)`` or ``(..., n, n)``.  SI units: rad, rad/s, rad/s², N·m.
Every call runs on the robot's generated lane kernels (:mod:`motorcap.dynamics.lanes`):
Newton-Euler for inverse dynamics and its parts, the articulated-body algorithm for forward
dynamics, composite bodies for the mass matrix.  ``gravity=False``, ``motor_inertia=False`` and
``friction=False`` zero their parameters of the same compiled code (nothing is computed and
then cancelled); friction is part of the Newton-Euler and articulated-body kernels, and
:func:`chain_friction` evaluates the same law on its own.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from motorcap.dynamics.algorithms import friction
from motorcap.dynamics.chain import HasChain
from motorcap.dynamics.lanes import evaluate, lane_kernel
from motorcap.dynamics.states import as_states, to_chain, to_dof
from motorcap.exceptions import InvalidParameterError

FloatArray = NDArray[np.float64]


def _rnea(robot: HasChain, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, gravity: bool,
          motor_inertia: bool, friction: bool) -> FloatArray:
    batch, (Q, QD, QDD) = as_states(robot, q, qd, qdd, names=("q", "qd", "qdd"))
    k = lane_kernel(robot.chain, "rnea")
    tau = evaluate(k, [to_chain(robot, Q, True), to_chain(robot, QD, False), to_chain(robot, QDD, False)],
                   k.switched(gravity, motor_inertia, friction))
    return to_dof(robot, tau).reshape(*batch, robot.chain.dof)


def inverse_dynamics(robot: HasChain, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, *, gravity: bool = True,
                     motor_inertia: bool = True, friction: bool = True) -> FloatArray:
    """Recursive Newton-Euler: ``tau = M(q) qdd + h(q, qd) + g(q) + F(qd)``, shape (..., n) N·m.

    ``gravity``, ``motor_inertia`` (the ``G² Jm qdd`` term) and ``friction`` switch
    their terms on or off.
    """
    return _rnea(robot, q, qd, qdd, gravity, motor_inertia, friction)


def gravity_torques(robot: HasChain, q: ArrayLike) -> FloatArray:
    """Gravity torques ``g(q)``, (..., n) N·m."""
    zero = np.zeros(robot.chain.dof)
    return _rnea(robot, q, zero, zero, True, False, False)


def velocity_product_torques(robot: HasChain, q: ArrayLike, qd: ArrayLike) -> FloatArray:
    """Coriolis and centrifugal torques ``h(q, qd)`` (no gravity, no friction), (..., n) N·m."""
    return _rnea(robot, q, qd, np.zeros(robot.chain.dof), False, False, False)


def chain_friction(robot: HasChain, qd_chain: FloatArray, coulomb: bool = True, viscous: bool = True) -> FloatArray:
    """Friction of every chain joint at chain velocities ``qd_chain`` (..., m), N·m or N:
    ``viscous qd + coulomb⁺ (qd > 0) + coulomb⁻ (qd < 0)`` (zero Coulomb at rest), the law of
    :func:`motorcap.dynamics.algorithms.friction` (the servo's plant smooths it, see ``docs/method.md``)."""
    c = robot.chain
    out = friction(qd_chain, c.viscous if viscous else 0.0, c.coulomb_pos if coulomb else 0.0,
                   c.coulomb_neg if coulomb else 0.0, lambda a, b, x, y: np.where(np.less(a, b), x, y))
    return np.asarray(out, dtype=np.float64)


def _friction(robot: HasChain, qd: ArrayLike, coulomb: bool, viscous: bool) -> FloatArray:
    batch, (QD,) = as_states(robot, qd, names=("qd",))
    F = chain_friction(robot, to_chain(robot, QD, False), coulomb, viscous)
    return to_dof(robot, F).reshape(*batch, robot.chain.dof)


def friction_torques(robot: HasChain, qd: ArrayLike) -> FloatArray:
    """Joint friction ``F(qd) = viscous qd + coulomb(sign qd)``, (..., n) N·m (zero Coulomb at rest)."""
    return _friction(robot, qd, True, True)


def coulomb_torques(robot: HasChain, qd: ArrayLike) -> FloatArray:
    """The Coulomb part of :func:`friction_torques`, (..., n) N·m (zero at rest)."""
    return _friction(robot, qd, True, False)


def viscous_torques(robot: HasChain, qd: ArrayLike) -> FloatArray:
    """The viscous part of :func:`friction_torques`, (..., n) N·m."""
    return _friction(robot, qd, False, True)


def mass_matrix(robot: HasChain, q: ArrayLike, *, motor_inertia: bool = True) -> FloatArray:
    """Joint-space inertia matrix ``M(q)``, (..., n, n) kg·m², with reflected motor inertia if asked."""
    c = robot.chain
    batch, (Q,) = as_states(robot, q, names=("q",))
    k = lane_kernel(c, "crba")
    M = evaluate(k, [to_chain(robot, Q, True)], k.switched(True, motor_inertia, True)).reshape(-1, c.n, c.n)
    if robot.chain.coupling is not None:
        G = robot.chain.coupling[0]
        M = G.T @ M @ G
    return M.reshape(*batch, robot.chain.dof, robot.chain.dof)


def forward_dynamics(robot: HasChain, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, *, gravity: bool = True,
                     motor_inertia: bool = True, friction: bool = True) -> FloatArray:
    """Joint accelerations ``qdd = M⁻¹ (tau - h - g - F)``, (..., n) rad/s², by the
    articulated-body algorithm (O(n)) of the generated lane kernels
    (:mod:`motorcap.dynamics.lanes`, compiled once per robot structure)."""
    c = robot.chain
    batch, (Q, QD, TAU) = as_states(robot, q, qd, tau, names=("q", "qd", "tau"))
    if robot.chain.coupling is not None:  # no ABA for coupled chains: solve the reduced M qdd = tau - bias
        zero = np.zeros_like(Q)
        bias = _rnea(robot, Q, QD, zero, gravity, False, friction)
        M = mass_matrix(robot, Q, motor_inertia=motor_inertia)
        try:
            qdd = np.linalg.solve(M, (TAU - bias)[..., None])[..., 0]
        except np.linalg.LinAlgError:
            raise InvalidParameterError("mass matrix", robot.chain.name, "singular at some states") from None
        return np.asarray(qdd.reshape(*batch, robot.chain.dof), dtype=np.float64)
    k = lane_kernel(c, "aba")
    out = evaluate(k, [Q, QD, TAU, (c.armature if motor_inertia else np.zeros(c.n))[None]],
                   k.switched(gravity, True, friction))
    qdd = out[:, :-1]
    bad = int(np.count_nonzero(~(out[:, -1] > 0)))
    if bad:
        raise InvalidParameterError("mass matrix", bad, "not positive definite at some states "
                                    "(a massless chain end without motor inertia?)")
    return qdd.reshape(*batch, c.n)
