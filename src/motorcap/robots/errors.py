"""Model errors: the *actual* robot as a changed copy of the *model* robot.

A model error is physics (the robot differs from the controller's model), not a
software exception.  Each function returns a new :class:`~motorcap.robots.model.Robot`; every
relative error is checked by :func:`motorcap.arrays.relative_errors` (finite, > -1).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import ArrayLike

from motorcap.arrays import relative_errors
from motorcap.exceptions import InvalidParameterError
from motorcap.geometry import small_motion
from motorcap.robots.dh import with_dh_error
from motorcap.robots.model import Robot

__all__ = ["with_dh_error", "with_friction_error", "with_joint_placement_error", "with_link_mass_scale",
           "with_mass_error"]


def with_link_mass_scale(robot: Robot, delta: ArrayLike) -> Robot:
    """See :meth:`Robot.with_link_mass_scale`: link masses and inertias times ``1 + delta[i]``."""
    return robot.with_link_mass_scale(delta)


def with_mass_error(robot: Robot, delta: float) -> Robot:
    """See :meth:`Robot.with_mass_error`: all link masses and inertias times ``1 + delta``."""
    return robot.with_mass_error(delta)


def with_friction_error(robot: Robot, viscous: ArrayLike = 0.0, coulomb: ArrayLike = 0.0) -> Robot:
    """Joint viscous and Coulomb friction times ``1 + viscous`` and ``1 + coulomb`` (scalars or (n,))."""
    v = relative_errors("viscous friction error", viscous, len(robot.joints))
    c = relative_errors("Coulomb friction error", coulomb, len(robot.joints))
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
