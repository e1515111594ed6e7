"""Homogeneous transforms (4, 4) used to describe robots, and task directions. Angles in rad,
lengths in m."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from motorcap.exceptions import InvalidParameterError

FloatArray = NDArray[np.float64]


def transform(R: ArrayLike | None = None, p: ArrayLike | None = None) -> FloatArray:
    """The (4, 4) transform with rotation ``R`` (3, 3) and translation ``p`` (3,)."""
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    if p is not None:
        T[:3, 3] = p
    return T


def rot_x(angle: float) -> FloatArray:
    c, s = np.cos(angle), np.sin(angle)
    return transform(np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]))


def rot_z(angle: float) -> FloatArray:
    c, s = np.cos(angle), np.sin(angle)
    return transform(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]))


def trans(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> FloatArray:
    return transform(p=[x, y, z])


def rpy_matrix(rpy: ArrayLike) -> FloatArray:
    """URDF roll-pitch-yaw (fixed axes x, y, z): ``Rz(yaw) Ry(pitch) Rx(roll)``, (3, 3)."""
    r, p, y = np.asarray(rpy, dtype=np.float64)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def xyz_rpy(xyz: ArrayLike, rpy: ArrayLike) -> FloatArray:
    """The transform of a URDF ``<origin xyz rpy>``."""
    return transform(rpy_matrix(rpy), xyz)


def small_motion(dp: ArrayLike, drot: ArrayLike) -> FloatArray:
    """A rigid perturbation: translation ``dp`` (3,) m and rotation vector ``drot`` (3,) rad
    (Rodrigues' formula; sin θ/θ and (1 - cos θ)/θ² by their series below θ = 1e-4 rad)."""
    w = np.array(drot, dtype=np.float64)
    theta2 = float(w @ w)
    if theta2 < 1e-8:
        a, b = 1.0 - theta2 / 6.0 * (1.0 - theta2 / 20.0), 0.5 - theta2 / 24.0 * (1.0 - theta2 / 30.0)
    else:
        theta = np.sqrt(theta2)
        a, b = np.sin(theta) / theta, 0.5 * (np.sin(0.5 * theta) / (0.5 * theta)) ** 2  # no 1 - cos θ to cancel
    K = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    return transform(np.eye(3) + a * K + b * (K @ K), dp)


# --- directions ---------------------------------------------------------------------------------
AXES = ("x", "y", "z")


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
