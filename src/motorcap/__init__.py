"""motorcap: a robot's motor capability (speed-accuracy trade-off) in bits per second.

Implements Lin and Lee's pseudo index of performance pI_p for serial robots.  The
public API is re-exported here; see the README for a tour and ``docs/architecture.md``
for where each part lives.  Names are imported on first use, so ``import motorcap`` stays
cheap (the numerical kernels load only when a robot is first computed with).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

_WHERE = {
    "IKResult": "motorcap.dynamics.kinematics", "Pose": "motorcap.dynamics.kinematics",
    "solve_ik": "motorcap.dynamics.kinematics", "Prepared": "motorcap.dynamics.prepared",
    "InvalidParameterError": "motorcap.exceptions", "MotorcapError": "motorcap.exceptions",
    "RobotFileError": "motorcap.exceptions", "SingularConfigurationError": "motorcap.exceptions",
    "TableError": "motorcap.exceptions", "UnknownNameError": "motorcap.exceptions",
    "UnreachableTargetError": "motorcap.exceptions",
    "DHTable": "motorcap.robots", "Frame": "motorcap.robots", "Joint": "motorcap.robots", "Link": "motorcap.robots",
    "Robot": "motorcap.robots", "builtin_robots": "motorcap.robots", "load_dh_toml": "motorcap.robots",
    "load_robot": "motorcap.robots", "load_urdf": "motorcap.robots", "published_robots": "motorcap.robots",
    "with_dh_error": "motorcap.robots.errors", "with_friction_error": "motorcap.robots.errors",
    "with_joint_placement_error": "motorcap.robots.errors", "with_link_mass_scale": "motorcap.robots.errors",
    "with_mass_error": "motorcap.robots.errors",
    "Table": "motorcap.tables", "read_table": "motorcap.tables",
}

__all__ = [
    "DHTable", "Frame", "IKResult", "InvalidParameterError", "Joint", "Link", "MotorcapError", "Pose", "Prepared",
    "Robot", "RobotFileError", "SingularConfigurationError", "Table", "TableError", "UnknownNameError",
    "UnreachableTargetError", "builtin_robots", "load_dh_toml", "load_robot", "load_urdf", "published_robots",
    "read_table", "solve_ik", "with_dh_error",
    "with_friction_error", "with_joint_placement_error", "with_link_mass_scale", "with_mass_error",
]


def __getattr__(name: str) -> Any:
    """The public names, imported on first use (PEP 562); submodules as attributes too."""
    if name in _WHERE:
        value = getattr(importlib.import_module(_WHERE[name]), name)
        globals()[name] = value
        return value
    try:
        return importlib.import_module(f"motorcap.{name}")
    except ModuleNotFoundError:
        raise AttributeError(f"module 'motorcap' has no attribute {name!r}") from None


def __dir__() -> list[str]:
    return [*__all__, "__version__"]


if TYPE_CHECKING:  # the same names, for type checkers and IDEs
    from motorcap.dynamics.kinematics import IKResult, Pose, solve_ik
    from motorcap.dynamics.prepared import Prepared
    from motorcap.exceptions import (
        InvalidParameterError,
        MotorcapError,
        RobotFileError,
        SingularConfigurationError,
        TableError,
        UnknownNameError,
        UnreachableTargetError,
    )
    from motorcap.robots import (
        DHTable,
        Frame,
        Joint,
        Link,
        Robot,
        builtin_robots,
        load_dh_toml,
        load_robot,
        load_urdf,
        published_robots,
    )
    from motorcap.robots.errors import (
        with_dh_error,
        with_friction_error,
        with_joint_placement_error,
        with_link_mass_scale,
        with_mass_error,
    )
    from motorcap.tables import Table, read_table
