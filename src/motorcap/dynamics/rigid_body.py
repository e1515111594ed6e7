"""Batched rigid-body dynamics of a :class:`~motorcap.robots.model.Robot`.

Every function takes arrays of shape ``(..., n)`` (broadcast against each other)
and returns ``(..., n)`` or ``(..., n, n)``.  SI units: rad, rad/s, rad/s², N·m.
The work is done by the numba kernels in :mod:`motorcap.dynamics._kernels`, forward
dynamics by the generated lane kernels of :mod:`motorcap.dynamics.lanes`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from motorcap.dynamics import _kernels as K
from motorcap.dynamics.lanes import lane_forward_dynamics
from motorcap.dynamics.threads import threads_for
from motorcap.exceptions import InvalidParameterError

if TYPE_CHECKING:
    from motorcap.robots.model import Robot

FloatArray = NDArray[np.float64]


def ro(*arrays: ArrayLike) -> list[FloatArray]:
    """Read-only views (no copy) of kernel inputs.

    Numba compiles one specialisation per mix of read-only and writable arrays; passing
    every input read-only (and every output writable) keeps it to one per kernel.
    """
    out = []
    for a in arrays:
        v = np.asarray(a).view()
        v.flags.writeable = False
        out.append(v)
    return out


def as_states(robot: Robot, *arrays: ArrayLike, names: tuple[str, ...]) -> tuple[tuple[int, ...], list[FloatArray]]:
    """Broadcast joint arrays to a common ``(..., n)`` and flatten them to ``(B, n)``.

    Returns the batch shape ``...`` and the C-contiguous float64 ``(B, n)`` arrays.
    Raises :class:`InvalidParameterError` for a wrong last dimension or non-finite values.
    """
    n = robot.dof
    arrs = []
    for name, a in zip(names, arrays, strict=True):
        arr = np.asarray(a, dtype=np.float64)
        if arr.ndim == 0 or arr.shape[-1] != n:
            raise InvalidParameterError(name, arr.shape, f"last dimension must be the {n} joints of {robot.name}")
        if not np.all(np.isfinite(arr)):
            raise InvalidParameterError(name, arr, "must be finite (no NaN or inf)")
        arrs.append(arr)
    try:
        shape = np.broadcast_shapes(*(a.shape for a in arrs))
    except ValueError as exc:
        raise InvalidParameterError(",".join(names), [a.shape for a in arrs], "shapes do not broadcast") from exc
    flat = [np.ascontiguousarray(a.reshape(-1, n)) if a.shape == shape
            else np.broadcast_to(a, shape).reshape(-1, n).copy() for a in arrs]
    return shape[:-1], flat


def to_chain(robot: Robot, X: FloatArray, position: bool) -> FloatArray:
    """DOF values ``X`` (B, n) as chain-joint values (B, m): mimic followers filled in
    (``q_chain = G q + offset``, velocities and accelerations without the offset)."""
    if robot.coupling is None:
        return X
    G, offset = robot.coupling
    out = X @ G.T
    return np.ascontiguousarray(out + offset if position else out)


def to_dof(robot: Robot, F: FloatArray) -> FloatArray:
    """Chain-joint generalised forces ``F`` (..., m) projected on the DOF, ``Gᵀ F`` (..., n)."""
    return F if robot.coupling is None else np.asarray(F @ robot.coupling[0], dtype=np.float64)


def _rnea(robot: Robot, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, gravity: bool,
          motor_inertia: bool, friction: bool) -> FloatArray:
    c = robot.chain
    batch, (Q, QD, QDD) = as_states(robot, q, qd, qdd, names=("q", "qd", "qdd"))
    Q, QD, QDD = to_chain(robot, Q, True), to_chain(robot, QD, False), to_chain(robot, QDD, False)
    zeros = np.zeros(c.n)
    a0 = -(c.base_R.T @ c.gravity) if gravity else np.zeros(3)
    tau = np.empty_like(Q)
    with threads_for(Q.shape[0]):
        K.rnea_batch(*ro(c.kind, c.place_R, c.place_p, c.axis, c.mass, c.com, c.inertia, a0,
                         c.armature if motor_inertia else zeros,
                         c.viscous if friction else zeros,
                         c.coulomb_pos if friction else zeros,
                         c.coulomb_neg if friction else zeros,
                         Q, QD, QDD), tau)
    return to_dof(robot, tau).reshape(*batch, robot.dof)


def inverse_dynamics(robot: Robot, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, *, gravity: bool = True,
                     motor_inertia: bool = True, friction: bool = True) -> FloatArray:
    """Recursive Newton-Euler: ``tau = M(q) qdd + h(q, qd) + g(q) + F(qd)``, shape (..., n) N·m.

    ``gravity``, ``motor_inertia`` (the ``G² Jm qdd`` term) and ``friction`` switch
    their terms on or off.
    """
    return _rnea(robot, q, qd, qdd, gravity, motor_inertia, friction)


def gravity_torques(robot: Robot, q: ArrayLike) -> FloatArray:
    """Gravity torques ``g(q)``, (..., n) N·m."""
    qa = np.asarray(q, dtype=np.float64)
    zero = np.zeros_like(qa)
    return _rnea(robot, qa, zero, zero, True, False, False)


def velocity_product_torques(robot: Robot, q: ArrayLike, qd: ArrayLike) -> FloatArray:
    """Coriolis and centrifugal torques ``h(q, qd)`` (no gravity, no friction), (..., n) N·m."""
    qa = np.asarray(q, dtype=np.float64)
    return _rnea(robot, qa, qd, np.zeros(qa.shape[-1:]), False, False, False)


def friction_torques(robot: Robot, qd: ArrayLike) -> FloatArray:
    """Joint friction ``F(qd) = viscous qd + coulomb(sign qd)``, (..., n) N·m (zero Coulomb at rest)."""
    return coulomb_torques(robot, qd) + viscous_torques(robot, qd)


def coulomb_torques(robot: Robot, qd: ArrayLike) -> FloatArray:
    """The Coulomb part of :func:`friction_torques`, (..., n) N·m (zero at rest)."""
    c = robot.chain
    batch, (QD,) = as_states(robot, qd, names=("qd",))
    QD = to_chain(robot, QD, False)
    coul = np.where(QD > 0, c.coulomb_pos, np.where(QD < 0, c.coulomb_neg, 0.0))
    return to_dof(robot, coul).reshape(*batch, robot.dof)


def viscous_torques(robot: Robot, qd: ArrayLike) -> FloatArray:
    """The viscous part of :func:`friction_torques`, (..., n) N·m."""
    c = robot.chain
    batch, (QD,) = as_states(robot, qd, names=("qd",))
    return to_dof(robot, c.viscous * to_chain(robot, QD, False)).reshape(*batch, robot.dof)


def kinetic_energy(robot: Robot, q: ArrayLike, qd: ArrayLike) -> FloatArray:
    """``½ qdᵀ M(q) qd`` (...) J, motor inertia included."""
    M = mass_matrix(robot, q)
    v = np.asarray(qd, dtype=np.float64)
    return np.asarray(0.5 * np.einsum("...i,...ij,...j->...", v, M, v), dtype=np.float64)


def potential_energy(robot: Robot, q: ArrayLike) -> FloatArray:
    """Gravitational potential ``-Σ m_i g·c_i`` (...) J of the links' centres of mass in the world."""
    from motorcap.dynamics.kinematics import joint_frames

    c = robot.chain
    frames = joint_frames(robot, q)
    com_world = frames.position + np.einsum("...kij,kj->...ki", frames.rotation, c.com)
    return np.asarray(-np.einsum("k,...ki,i->...", c.mass, com_world, c.gravity), dtype=np.float64)


def mass_matrix(robot: Robot, q: ArrayLike, *, motor_inertia: bool = True) -> FloatArray:
    """Joint-space inertia matrix ``M(q)``, (..., n, n) kg·m², with reflected motor inertia if asked."""
    c = robot.chain
    batch, (Q,) = as_states(robot, q, names=("q",))
    M = np.empty((Q.shape[0], c.n, c.n))
    with threads_for(Q.shape[0]):
        K.mass_matrix_batch(*ro(c.kind, c.place_R, c.place_p, c.axis, c.mass, c.com, c.inertia,
                                c.armature if motor_inertia else np.zeros(c.n), c.base_R, c.base_p,
                                to_chain(robot, Q, True)), M)
    if robot.coupling is not None:
        G = robot.coupling[0]
        M = G.T @ M @ G
    return M.reshape(*batch, robot.dof, robot.dof)


def forward_dynamics(robot: Robot, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, *, gravity: bool = True,
                     motor_inertia: bool = True, friction: bool = True) -> FloatArray:
    """Joint accelerations ``qdd = M⁻¹ (tau - h - g - F)``, (..., n) rad/s², by the
    articulated-body algorithm (O(n)) of the generated lane kernels
    (:mod:`motorcap.dynamics.lanes`, compiled once per robot structure)."""
    c = robot.chain
    batch, (Q, QD, TAU) = as_states(robot, q, qd, tau, names=("q", "qd", "tau"))
    if robot.coupling is not None:  # no ABA for coupled chains: solve the reduced M qdd = tau - bias
        zero = np.zeros_like(Q)
        bias = _rnea(robot, Q, QD, zero, gravity, False, friction)
        M = mass_matrix(robot, Q, motor_inertia=motor_inertia)
        try:
            qdd = np.linalg.solve(M, (TAU - bias)[..., None])[..., 0]
        except np.linalg.LinAlgError:
            raise InvalidParameterError("mass matrix", robot.name, "singular at some states") from None
        return np.asarray(qdd.reshape(*batch, robot.dof), dtype=np.float64)
    net = TAU
    if friction:
        net = net - friction_torques(robot, QD)
    if not gravity:  # M qdd + h + g = (tau + g) - g - ...: the kernel's gravity cancels
        net = net + gravity_torques(robot, Q)
    qdd = lane_forward_dynamics(c, Q, QD, net, None if motor_inertia else np.zeros_like(Q))
    bad = int(np.isnan(qdd).any(axis=-1).sum())
    if bad:
        raise InvalidParameterError("mass matrix", bad, "not positive definite at some states "
                                    "(a massless chain end without motor inertia?)")
    return qdd.reshape(*batch, c.n)
