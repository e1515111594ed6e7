"""Robot models: the :class:`Robot` value, built-in robots and the URDF/DH loaders."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from motorcap.exceptions import RobotFileError, UnknownNameError
from motorcap.robots.dh import DHTable, load_dh_toml, robot_from_dh, with_dh_error
from motorcap.robots.model import Frame, Joint, Link, Robot
from motorcap.robots.urdf import load_urdf

__all__ = ["DHTable", "Frame", "Joint", "Link", "Robot", "builtin_robots", "load_dh_toml", "load_robot",
           "load_urdf", "robot_from_dh", "with_dh_error"]


def builtin_robots() -> dict[str, str]:
    """Names of the built-in robots and their one-line descriptions."""
    out = {}
    for entry in sorted(resources.files("motorcap.robots.data").iterdir(), key=lambda e: e.name):
        if entry.name.endswith(".toml"):
            import tomllib

            meta = tomllib.loads(entry.read_text(encoding="utf-8")).get("robot", {})
            out[entry.name[:-5]] = str(meta.get("description", ""))
    return out


def load_robot(name_or_path: str | Path, *, end_effector: str | None = None) -> Robot:
    """A built-in robot by name (see :func:`builtin_robots`) or a robot file by path.

    Paths ending in ``.urdf`` (or ``.xml``) are URDF, with an optional TOML sidecar
    (``NAME.motorcap.toml`` beside it); ``.toml`` files are DH tables.  ``end_effector``
    selects a named frame (a URDF link, or a DH link ``link3``...); for URDF it also
    chooses the serial chain (root to that link; other branches are locked).
    """
    text = str(name_or_path)
    names = builtin_robots()
    if text in names:
        with resources.as_file(resources.files("motorcap.robots.data") / f"{text}.toml") as p:
            robot = load_dh_toml(p)
    else:
        path = Path(text)
        suffix = path.suffix.lower()
        if suffix in (".urdf", ".xml"):  # for URDF the end-effector also chooses the chain
            robot = load_urdf(path, end_effector=end_effector)
            if end_effector is not None and end_effector in robot.frames:
                return robot
        elif suffix == ".toml":
            robot = load_dh_toml(path)
        elif path.exists():
            raise RobotFileError(path, "unknown robot file type; use .urdf (URDF) or .toml (DH table)")
        else:
            raise UnknownNameError("robot", text, [*names, "or a path to a .urdf or .toml file"])
    if end_effector is not None:
        robot = robot.with_end_effector(end_effector)
    return robot
