"""Model errors: the *actual* robot as a changed copy of the *model* robot.

A model error is physics (the robot differs from the controller's model), not a
software exception.  Each function returns a new :class:`~motorcap.robots.Robot`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import ArrayLike

from motorcap.exceptions import InvalidParameterError
from motorcap.geometry import small_motion
from motorcap.robots.dh import with_dh_error
from motorcap.robots.model import Robot

__all__ = ["with_dh_error", "with_friction_error", "with_joint_placement_error", "with_link_mass_scale",
           "with_mass_error"]


def _check_delta(name: str, delta: ArrayLike, n: int) -> np.ndarray:
    d = np.broadcast_to(np.asarray(delta, dtype=np.float64), (n,))
    if not np.all(np.isfinite(d)):
        raise InvalidParameterError(name, delta, "must be finite")
    if np.any(d <= -1.0):
        raise InvalidParameterError(name, delta, "must be > -1 (a -100 % error would remove the mass)")
    return d


def with_link_mass_scale(robot: Robot, delta: ArrayLike) -> Robot:
    """Every link ``i``'s mass and inertia tensor times ``1 + delta[i]`` (COMs, drives unchanged).

    ``delta`` is a scalar or one value per chain link (``len(robot.links)``; the DOF ``n`` unless
    mimic joints follow their leaders), relative (``-0.01`` = -1 %), each > -1.
    """
    d = _check_delta("mass error", delta, len(robot.links))
    return robot.replace(links=tuple(link.scaled(1.0 + di) for link, di in zip(robot.links, d, strict=True)))


def with_mass_error(robot: Robot, delta: float) -> Robot:
    """The actual robot of docs/method.md §10: all link masses and inertia tensors times ``1 + delta``.

    Centres of mass, motor inertias and friction are unchanged, so
    ``g_actual = (1 + delta) g_model`` and ``h_actual = (1 + delta) h_model`` exactly.
    """
    if not isinstance(delta, int | float) or not math.isfinite(delta):
        raise InvalidParameterError("mass error", delta, "must be a finite number")
    return with_link_mass_scale(robot, float(delta))


def with_friction_error(robot: Robot, viscous: ArrayLike = 0.0, coulomb: ArrayLike = 0.0) -> Robot:
    """Joint viscous and Coulomb friction times ``1 + viscous`` and ``1 + coulomb`` (scalars or (n,))."""
    v = _check_delta("viscous friction error", viscous, len(robot.joints))
    c = _check_delta("Coulomb friction error", coulomb, len(robot.joints))
    joints = tuple(
        dataclasses.replace(j, viscous=j.viscous * (1 + vi), coulomb_pos=j.coulomb_pos * (1 + ci),
                            coulomb_neg=j.coulomb_neg * (1 + ci))
        for j, vi, ci in zip(robot.joints, v, c, strict=True)
    )
    return robot.replace(joints=joints)


def with_joint_placement_error(robot: Robot, translation: ArrayLike = 0.0, rotation: ArrayLike = 0.0) -> Robot:
    """Each joint placement followed by a small rigid error: ``translation`` (n, 3) m and
    rotation vector ``rotation`` (n, 3) rad (broadcast).  Links move with their joints."""
    n = len(robot.joints)
    dp = np.broadcast_to(np.asarray(translation, dtype=np.float64), (n, 3))
    dr = np.broadcast_to(np.asarray(rotation, dtype=np.float64), (n, 3))
    if not (np.all(np.isfinite(dp)) and np.all(np.isfinite(dr))):
        raise InvalidParameterError("placement error", (translation, rotation), "must be finite")
    joints = tuple(dataclasses.replace(j, placement=j.placement @ small_motion(dp[i], dr[i]))
                   for i, j in enumerate(robot.joints))
    return robot.replace(joints=joints)
