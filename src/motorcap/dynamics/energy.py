"""Kinetic and potential energy of a chain: the checks of a passive simulation (SI units, J)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from motorcap.dynamics.chain import HasChain
from motorcap.dynamics.kinematics import joint_frames
from motorcap.dynamics.rigid_body import mass_matrix

FloatArray = NDArray[np.float64]


def kinetic_energy(robot: HasChain, q: ArrayLike, qd: ArrayLike) -> FloatArray:
    """``½ qdᵀ M(q) qd`` (...) J, motor inertia included."""
    M = mass_matrix(robot, q)
    v = np.asarray(qd, dtype=np.float64)
    return np.asarray(0.5 * np.einsum("...i,...ij,...j->...", v, M, v), dtype=np.float64)


def potential_energy(robot: HasChain, q: ArrayLike) -> FloatArray:
    """Gravitational potential ``-Σ m_i g·c_i`` (...) J of the links' centres of mass in the world."""
    c = robot.chain
    frames = joint_frames(robot, q)
    com_world = frames.position + np.einsum("...kij,kj->...ki", frames.rotation, c.com)
    return np.asarray(-np.einsum("k,...ki,i->...", c.mass, com_world, c.gravity), dtype=np.float64)
