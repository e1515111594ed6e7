"""motorcap: a robot's motor capability (speed-accuracy trade-off) in bits per second.

Implements Lin and Lee's pseudo index of performance pI_p for serial robots.  The
public API is re-exported here; see the README for a tour.
"""

from __future__ import annotations

from motorcap.dynamics.kinematics import IKResult, Pose, solve_ik
from motorcap.exceptions import (
    InvalidParameterError,
    MotorcapError,
    RobotFileError,
    SingularConfigurationError,
    TableError,
    UnknownNameError,
    UnreachableTargetError,
)
from motorcap.robots import DHTable, Frame, Joint, Link, Robot, builtin_robots, load_dh_toml, load_robot, load_urdf
from motorcap.uncertainty import (
    with_dh_error,
    with_friction_error,
    with_joint_placement_error,
    with_link_mass_scale,
    with_mass_error,
)

__version__ = "0.1.0"

__all__ = [
    "DHTable", "Frame", "IKResult", "InvalidParameterError", "Joint", "Link", "MotorcapError", "Pose",
    "Robot", "RobotFileError", "SingularConfigurationError", "TableError", "UnknownNameError",
    "UnreachableTargetError", "builtin_robots", "load_dh_toml", "load_robot", "load_urdf", "solve_ik",
    "with_dh_error", "with_friction_error", "with_joint_placement_error", "with_link_mass_scale",
    "with_mass_error",
]
