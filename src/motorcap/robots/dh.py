"""Robots described by Denavit-Hartenberg tables (standard or modified), and their TOML files.

Standard DH (Corke, Paul): link frame ``i`` is ``Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i)``
from frame ``i - 1``.  Modified DH (Craig): ``Rx(α_{i-1}) Tx(a_{i-1}) Rz(θ_i) Tz(d_i)``,
the row of joint ``i`` holding ``α_{i-1}, a_{i-1}``.  ``θ`` of a revolute joint is
the joint variable plus ``theta_rad`` (an offset); ``d`` of a prismatic joint likewise.
Link inertial data in a DH file are in the DH link frame, as in Corke's toolbox.

File schema (keys carry units; unknown keys are errors)::

    [robot]            name, description, source, convention = "standard"|"modified",
                       gravity_m_s2 = [0, 0, -9.81], base_xyz_m, base_rpy_rad
    [[joints]]         name, type = "revolute"|"prismatic", d_m, a_m, alpha_rad|alpha_deg,
                       theta_rad|theta_deg, mass_kg, com_m = [x, y, z],
                       inertia_kgm2 = [Ixx, Iyy, Izz, Ixy, Iyz, Ixz], and the drive keys of
                       :mod:`motorcap.robots._drive`
    [end_effector]     name, tool_xyz_m, tool_rpy_rad
    [configurations_rad] / [configurations_deg]   name = [q1, ..., qn]
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from motorcap.arrays import FloatArray
from motorcap.exceptions import InvalidParameterError, RobotFileError
from motorcap.geometry import xyz_rpy
from motorcap.robots._drive import drive_fields
from motorcap.robots._schema import Fields, read_toml
from motorcap.robots.dh_table import DHTable
from motorcap.robots.model import Frame, Joint, Link, Robot


def robot_from_dh(name: str, table: DHTable, joints: list[dict[str, Any]], links: list[Link], *,
                  tool: FloatArray | None = None, **robot_fields: Any) -> Robot:
    """Build a :class:`Robot` from a DH table, per-joint drive/limit data and links whose
    inertial data are in the DH link frames."""
    place, link_off, flange = table.placements()
    tool_T = np.eye(4) if tool is None else tool
    js, ls, frames = [], [], {}
    for i, (P, off, link, jd) in enumerate(zip(place, link_off, links, joints, strict=True)):
        js.append(Joint(placement=P, axis=np.array([0.0, 0.0, 1.0]),
                        kind="prismatic" if table.prismatic[i] else "revolute", **jd))
        ls.append(link.moved(off))
        frames[link.name] = Frame(link.name, i, off)
    ee = Frame("tool" if tool is not None else links[-1].name, len(js) - 1, flange @ tool_T)
    frames[ee.name] = ee
    return Robot(name=name, joints=tuple(js), links=tuple(ls), end_effector=ee, frames=frames,
                 dh=table, **robot_fields)


def with_dh_error(robot: Robot, d: ArrayLike = 0.0, a: ArrayLike = 0.0, alpha: ArrayLike = 0.0,
                  theta: ArrayLike = 0.0) -> Robot:
    """The robot whose DH parameters are off by the given amounts (m, rad; scalars or (n,)).

    Links stay rigidly attached to their DH link frames; the end-effector stays at its
    offset from the last link frame.  Only robots built from a DH table have one.
    """
    if robot.dh is None:
        raise InvalidParameterError("robot", robot.name, "has no DH table; use with_joint_placement_error")
    new = robot.dh.perturbed(d, a, alpha, theta)
    _, old_off, _ = robot.dh.placements()
    new_place, new_off, _ = new.placements()
    joints, links = [], []
    for j, link, P, o0, o1 in zip(robot.joints, robot.links, new_place, old_off, new_off, strict=True):
        joints.append(dataclasses.replace(j, placement=P))
        links.append(link.moved(o1 @ np.linalg.inv(o0)))
    frames = {}
    for name, fr in robot.frames.items():
        if fr.link >= 0:
            fr = dataclasses.replace(fr, offset=new_off[fr.link] @ np.linalg.inv(old_off[fr.link]) @ fr.offset)
        frames[name] = fr
    ee = robot.end_effector
    assert ee is not None
    if ee.link >= 0:
        ee = dataclasses.replace(ee, offset=new_off[ee.link] @ np.linalg.inv(old_off[ee.link]) @ ee.offset)
    return robot.replace(joints=tuple(joints), links=tuple(links), frames=frames, end_effector=ee, dh=new)


def _angle(f: Fields, stem: str, default: float | None = 0.0) -> float:
    which = f.one_of(f"{stem}_rad", f"{stem}_deg")
    if which is None:
        if default is None:
            f.fail(f.key(f"{stem}_rad"), f"is required ({stem}_rad or {stem}_deg)")
        return float(default)  # type: ignore[arg-type]
    x = f.number(which)
    return math.radians(x) if which.endswith("_deg") else x


def inertia_matrix(values: list[float]) -> FloatArray:
    """(3, 3) from ``[Ixx, Iyy, Izz, Ixy, Iyz, Ixz]``."""
    ixx, iyy, izz, ixy, iyz, ixz = values
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def _configurations(path: Path, data: dict[str, Any], n: int) -> dict[str, FloatArray]:
    out: dict[str, FloatArray] = {}
    for key, scale in (("configurations_rad", 1.0), ("configurations_deg", math.pi / 180)):
        if key not in data:
            continue
        f = Fields(path, key, data[key])
        for name in f.table:
            if name in out:
                f.fail(f.key(name), "defined twice")
            out[name] = np.array(f.vector(name, n)) * scale
    return out


def load_dh_toml(path: str | Path) -> Robot:
    """Load a DH-table robot from a TOML file (schema in the module docstring)."""
    path = Path(path)
    data = read_toml(path)
    top = Fields(path, "", data)
    rf = Fields(path, "robot", top.raw("robot", {}))
    name = rf.string("name", path.stem)
    convention = rf.string("convention", "standard")
    if convention not in ("standard", "modified"):
        rf.fail(rf.key("convention"), f"must be 'standard' or 'modified', got {convention!r}")
    robot_kw: dict[str, Any] = {
        "gravity": rf.vector("gravity_m_s2", 3, [0.0, 0.0, -9.81]),
        "base": xyz_rpy(rf.vector("base_xyz_m", 3, [0, 0, 0]), rf.vector("base_rpy_rad", 3, [0, 0, 0])),
        "source": rf.string("source", ""),
    }
    rf.string("description", "")
    rf.done()
    rows = top.raw("joints")
    if not isinstance(rows, list) or not rows:
        top.fail("joints", "a DH file needs a non-empty [[joints]] array of tables")
    d, a, alpha, theta, prismatic, joints, links = [], [], [], [], [], [], []
    for i, row in enumerate(rows):
        f = Fields(path, f"joints[{i}]", row)
        jname = f.string("name", f"joint{i + 1}")
        kind = f.string("type", "revolute")
        if kind not in ("revolute", "prismatic"):
            f.fail(f.key("type"), f"must be 'revolute' or 'prismatic', got {kind!r}")
        d.append(f.number("d_m", 0.0))
        a.append(f.number("a_m", 0.0))
        alpha.append(_angle(f, "alpha"))
        theta.append(_angle(f, "theta"))
        prismatic.append(kind == "prismatic")
        links.append(_link(f, f"link{i + 1}" if not f.has("link_name") else f.string("link_name")))
        joints.append({"name": jname, **drive_fields(f)})
        f.done()
    table = DHTable("modified" if convention == "modified" else "standard", np.array(d), np.array(a),
                    np.array(alpha), np.array(theta), tuple(prismatic))
    tool = None
    if "end_effector" in data:
        ef = Fields(path, "end_effector", top.raw("end_effector"))
        tool = xyz_rpy(ef.vector("tool_xyz_m", 3, [0, 0, 0]), ef.vector("tool_rpy_rad", 3, [0, 0, 0]))
        ee_name = ef.string("name", "tool")
        ef.done()
    for key in ("configurations_rad", "configurations_deg"):
        top.raw(key)
    top.done()
    robot_kw["configurations"] = _configurations(path, data, len(rows))
    try:
        robot = robot_from_dh(name, table, joints, links, tool=tool, **robot_kw)
    except InvalidParameterError as exc:
        raise RobotFileError(path, str(exc)) from None
    if tool is not None and ee_name != "tool":
        frames = dict(robot.frames)
        ee = dataclasses.replace(frames.pop("tool"), name=ee_name)
        frames[ee_name] = ee
        robot = robot.replace(end_effector=ee, frames=frames)
    return robot


def _link(f: Fields, name: str) -> Link:
    f.raw("link_name")
    try:
        return Link(name, f.number("mass_kg", 0.0), np.array(f.vector("com_m", 3, [0, 0, 0])),
                    inertia_matrix(f.vector("inertia_kgm2", 6, [0] * 6)))
    except InvalidParameterError as exc:
        raise RobotFileError(f.path, f"{f.where}: {exc}") from None
