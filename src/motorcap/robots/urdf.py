"""URDF robots, with an optional TOML sidecar for the drive data URDF lacks.

The URDF is parsed with ``defusedxml``: DTDs are tolerated but entities (internal,
recursive or external) are refused, so a hostile file cannot expand or fetch
anything.  The kinematic tree must have one root, every joint's parent and child
must exist, and every link but the root has exactly one parent joint.

motorcap models one serial chain, from the root to the end-effector link.  The
default end-effector is the end of the arm: the deepest link (most moving joints
above it) reached without crossing a *tool joint*, preferring a link named like a
tool frame or flange (``tcp``, ``tool``, ``flange``, ``ee``, ``eef``, ``end_effector``)
among the links rigidly attached there.  A tool joint is a gripper or hand joint:
one that is or has a ``<mimic>`` joint, or whose name has the word finger, gripper,
jaw, knuckle, thumb, claw or hand (unless it reads as a wrist: yaw, pitch, roll or wrist in
its name).  ``planar`` and ``floating`` joints (mobile
bases) are held fixed.  Pass an end-effector link to choose
another chain (a finger included).

Links on that chain's fixed joints are merged into the moving body they ride on;
side branches are merged likewise, their moving joints locked (at 0, a mimic joint
at its leader's locked value), all reported in ``Robot.notes``.  ``<mimic>`` joints on
the chain follow their leader (``q = multiplier q_leader + offset``): one degree of
freedom, the coupling carried into the kinematics and dynamics.  Physically invalid
inertias of links that ride the fixed base are a warning (they cannot move);
on a moving body they are an error naming the link.  Degenerate limits (``lower =
upper``) and zero effort or velocity limits are read as unknown, with a warning.

Sidecar ``NAME.motorcap.toml`` beside ``NAME.urdf`` (or given explicitly)::

    [robot]         name, source, gravity_m_s2
    [end_effector]  link, tool_xyz_m, tool_rpy_rad
    [joints.JOINT]  drive keys of :mod:`motorcap.robots._drive` (override the URDF)
    [configurations_rad] / [configurations_deg]   name = [q1, ..., qn]
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import defusedxml
import defusedxml.ElementTree as SafeET
import numpy as np

from motorcap._io import input_problem
from motorcap.exceptions import InvalidParameterError, MotorcapError, RobotFileError
from motorcap.geometry import xyz_rpy
from motorcap.robots._drive import drive_fields
from motorcap.robots._schema import Fields, read_toml
from motorcap.robots.dh import _configurations, inertia_matrix
from motorcap.robots.model import FloatArray, Frame, Joint, Link, Robot

_MAX_BYTES = 32 * 1024 * 1024
_MOVING = ("revolute", "continuous", "prismatic")
_TOOL_WORDS = {"finger", "fingers", "gripper", "jaw", "knuckle", "thumb", "claw", "hand", "fingertip"}
_WRIST_WORDS = {"yaw", "pitch", "roll", "wrist"}
_EE_WORDS = {"tcp", "tool", "tool0", "flange", "ee", "eef", "end", "effector", "endeffector", "attachment", "pinch",
             "grasp"}


def _words(name: str) -> set[str]:
    """Lower-case words of an identifier: ``panda_hand_tcp`` -> {panda, hand, tcp},
    ``jointGripper`` -> {joint, gripper}; digits and punctuation separate words."""
    return {w.lower() for w in re.findall(r"[A-Z]?[a-z]+|[A-Z]+(?![a-z])", name)}


@dataclass
class _UJoint:
    name: str
    type: str
    parent: str
    child: str
    origin: FloatArray
    axis: FloatArray
    attrs: dict[str, Any]


def _floats(path: Path, elem: ET.Element, attr: str, n: int, default: str) -> list[float]:
    text = elem.get(attr, default)
    try:
        vals = [float(x) for x in text.split()]
    except ValueError:
        vals = []
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise RobotFileError(path, f"<{elem.tag} {attr}={text!r}>: expected {n} finite numbers")
    return vals


def _origin(path: Path, parent: ET.Element) -> FloatArray:
    o = parent.find("origin")
    if o is None:
        return np.eye(4)
    return xyz_rpy(_floats(path, o, "xyz", 3, "0 0 0"), _floats(path, o, "rpy", 3, "0 0 0"))


def _number(path: Path, elem: ET.Element, attr: str, default: float | None) -> float:
    text = elem.get(attr)
    if text is None:
        if default is None:
            raise RobotFileError(path, f"<{elem.tag}> needs attribute {attr!r}")
        return default
    try:
        x = float(text)
    except ValueError:
        raise RobotFileError(path, f"<{elem.tag} {attr}={text!r}>: not a number") from None
    if not math.isfinite(x):
        raise RobotFileError(path, f"<{elem.tag} {attr}={text!r}>: must be finite")
    return x


def _parse(path: Path) -> ET.Element:
    problem = input_problem(path, _MAX_BYTES)
    if problem:
        raise RobotFileError(path, problem)
    try:
        root: ET.Element = SafeET.parse(str(path), forbid_dtd=False, forbid_entities=True,
                                         forbid_external=True).getroot()
        return root
    except FileNotFoundError:
        raise RobotFileError(path, "file not found") from None
    except IsADirectoryError:
        raise RobotFileError(path, "is a directory, expected a URDF file") from None
    except defusedxml.DefusedXmlException as exc:
        raise RobotFileError(path, f"refused XML entities or external references ({type(exc).__name__}); "
                                   "URDF files must not declare entities") from None
    except ET.ParseError as exc:
        if "unbound prefix" in str(exc):  # vendor extension attributes (drake:..., xacro:...) never declared
            return _parse_declaring_prefixes(path)
        raise RobotFileError(path, f"malformed XML: {exc}") from None
    except OSError as exc:
        raise RobotFileError(path, f"cannot read: {exc.strerror}") from None


def _parse_declaring_prefixes(path: Path) -> ET.Element:
    """Parse a URDF whose vendor extensions use namespace prefixes it never declares (as Pinocchio
    and pybullet accept): each undeclared prefix is declared on the root element, then ignored."""
    text = path.read_text(encoding="utf-8", errors="replace")
    used = set(re.findall(r"[<\s/]([A-Za-z_][\w.-]*):[A-Za-z_]", text)) - {"xmlns", "xml", "http", "https"}
    declared = set(re.findall(r"xmlns:([A-Za-z_][\w.-]*)\s*=", text))
    missing = sorted(used - declared)
    m = re.search(r"<robot\b", text)
    if not missing or m is None:
        raise RobotFileError(path, "malformed XML: an undeclared namespace prefix")
    decl = "".join(f' xmlns:{p}="urn:motorcap:undeclared:{p}"' for p in missing)
    text = text[:m.end()] + decl + text[m.end():]
    try:
        root: ET.Element = SafeET.fromstring(text, forbid_dtd=False, forbid_entities=True, forbid_external=True)
        return root
    except (ET.ParseError, defusedxml.DefusedXmlException) as exc:
        raise RobotFileError(path, f"malformed XML: {exc}") from None


def _links(path: Path, root: ET.Element) -> tuple[dict[str, Link], dict[str, str]]:
    """Every link (invalid inertial data replaced by a massless body) and, per invalid
    link, why it is invalid; the caller decides whether that matters."""
    links: dict[str, Link] = {}
    invalid: dict[str, str] = {}
    for el in root.findall("link"):
        name = el.get("name")
        if not name:
            raise RobotFileError(path, "<link> without a name")
        if name in links:
            raise RobotFileError(path, f"link {name!r} defined twice")
        inertial = el.find("inertial")
        if inertial is None:
            links[name] = Link(name, 0.0, np.zeros(3), np.zeros((3, 3)))
            continue
        T = _origin(path, inertial)
        m_el, i_el = inertial.find("mass"), inertial.find("inertia")
        mass = _number(path, m_el, "value", None) if m_el is not None else 0.0
        if i_el is None:
            inertia = np.zeros((3, 3))
        else:
            vals = [_number(path, i_el, k, 0.0) for k in ("ixx", "iyy", "izz", "ixy", "iyz", "ixz")]
            inertia = inertia_matrix(vals)
        try:
            link = Link(name, mass, np.zeros(3), inertia)
        except InvalidParameterError as exc:
            invalid[name] = str(exc)
            link = Link(name, 0.0, np.zeros(3), np.zeros((3, 3)))
        links[name] = link.moved(T)
    if not links:
        raise RobotFileError(path, "no <link> elements; not a URDF robot")
    return links, invalid


def _joints(path: Path, root: ET.Element, links: dict[str, Link],
            warnings: list[str]) -> dict[str, _UJoint]:
    joints: dict[str, _UJoint] = {}
    for el in root.findall("joint"):
        name, jtype = el.get("name"), el.get("type")
        if not name:
            raise RobotFileError(path, "<joint> without a name")
        if name in joints:
            raise RobotFileError(path, f"joint {name!r} defined twice")
        if jtype in ("planar", "floating"):  # a mobile base: the arm above it is what moves the end-effector
            warnings.append(f"{jtype} joint {name!r} (a mobile base) is held fixed; motorcap models hinge and "
                            "slide joints")
            jtype = "fixed"
        if jtype not in (*_MOVING, "fixed"):
            raise RobotFileError(path, f"joint {name!r}: type {jtype!r} not supported "
                                       "(revolute, continuous, prismatic, fixed)")
        p_el, c_el = el.find("parent"), el.find("child")
        parent = p_el.get("link") if p_el is not None else None
        child = c_el.get("link") if c_el is not None else None
        for role, link in (("parent", parent), ("child", child)):
            if link is None or link not in links:
                raise RobotFileError(path, f"joint {name!r}: {role} link {link!r} does not exist")
        ax_el = el.find("axis")
        axis = np.array(_floats(path, ax_el, "xyz", 3, "1 0 0") if ax_el is not None else [1.0, 0.0, 0.0])
        if jtype in _MOVING and np.linalg.norm(axis) < 1e-12:
            raise RobotFileError(path, f"joint {name!r}: zero axis")
        attrs: dict[str, Any] = {}
        lim = el.find("limit")
        if jtype in ("revolute", "prismatic"):
            if lim is None:
                raise RobotFileError(path, f"joint {name!r}: a {jtype} joint needs <limit lower upper effort velocity>")
            attrs["lower"] = _number(path, lim, "lower", 0.0)
            attrs["upper"] = _number(path, lim, "upper", 0.0)
            if attrs["lower"] > attrs["upper"]:
                raise RobotFileError(path, f"joint {name!r}: limit lower > upper")
            if attrs["lower"] == attrs["upper"]:
                warnings.append(f"joint {name!r}: limits lower = upper = {attrs['lower']:g} read as unknown")
                del attrs["lower"], attrs["upper"]
        if lim is not None and jtype in _MOVING:
            for attr, key in (("effort", "torque_limit"), ("velocity", "velocity_limit")):
                x = _number(path, lim, attr, 0.0)
                if x < 0:
                    raise RobotFileError(path, f"joint {name!r}: limit {attr} must be >= 0")
                if x > 0:
                    attrs[key] = x
                elif lim.get(attr) is not None:
                    warnings.append(f"joint {name!r}: limit {attr} = 0 read as unknown")
        mim = el.find("mimic")
        if mim is not None and jtype in _MOVING:
            leader = mim.get("joint")
            if not leader:
                raise RobotFileError(path, f"joint {name!r}: <mimic> needs a joint attribute")
            attrs["mimic"] = (leader, _number(path, mim, "multiplier", 1.0), _number(path, mim, "offset", 0.0))
        dyn = el.find("dynamics")
        if dyn is not None and jtype in _MOVING:
            damping, friction = _number(path, dyn, "damping", 0.0), _number(path, dyn, "friction", 0.0)
            if damping < 0 or friction < 0:
                raise RobotFileError(path, f"joint {name!r}: dynamics damping and friction must be >= 0")
            attrs.update(viscous=damping, coulomb_pos=friction, coulomb_neg=-friction)
        joints[name] = _UJoint(name, jtype, parent, child, _origin(path, el), axis, attrs)  # type: ignore[arg-type]
    _resolve_mimics(path, joints)
    return joints


def _resolve_mimics(path: Path, joints: dict[str, _UJoint]) -> None:
    """Point every mimic joint at an independent leader (a mimic of a mimic composes)."""
    for j in joints.values():
        if "mimic" not in j.attrs:
            continue
        leader, mult, off = j.attrs["mimic"]
        seen = {j.name}
        while True:
            lj = joints.get(leader)
            if lj is None or lj.type not in _MOVING:
                raise RobotFileError(path, f"joint {j.name!r}: <mimic joint={leader!r}> is not a moving joint "
                                           "of this URDF")
            if lj.name in seen:
                raise RobotFileError(path, f"joint {j.name!r}: <mimic> joints form a loop through {leader!r}")
            seen.add(lj.name)
            if "mimic" not in lj.attrs:
                break
            leader, m2, o2 = lj.attrs["mimic"]
            mult, off = mult * m2, mult * o2 + off
        j.attrs["mimic"] = (leader, mult, off)


def _motion(j: _UJoint, q: float) -> FloatArray:
    """The transform of joint ``j``'s motion by ``q`` (rad or m), after its origin."""
    T = np.eye(4)
    if q == 0.0:
        return T
    u = j.axis / np.linalg.norm(j.axis)
    if j.type == "prismatic":
        T[:3, 3] = q * u
    else:
        K = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
        T[:3, :3] = np.eye(3) + math.sin(q) * K + (1 - math.cos(q)) * (K @ K)
    return T


def _is_tool_joint(j: _UJoint, joints: dict[str, _UJoint]) -> bool:
    """A gripper or hand joint (see the module docstring).  A name alone does not make one of a
    joint that reads as a wrist (yaw, pitch, roll, wrist in its name): ``LeftGripperYaw``,
    revolute ±150°, turns the hand, it does not close it."""
    if "mimic" in j.attrs or any(o.attrs.get("mimic", ("",))[0] == j.name for o in joints.values()):
        return True
    words = _words(j.name)
    return bool(words & _TOOL_WORDS) and not words & _WRIST_WORDS


def _default_end_effector(links: dict[str, Link], joints: dict[str, _UJoint],
                          parent_of: dict[str, _UJoint]) -> str:
    """The end of the arm (see the module docstring)."""
    def arm_depth(link: str) -> int:
        path = _path(link, parent_of)
        if any(j.type in _MOVING and _is_tool_joint(j, joints) for j in path):
            return -1
        return sum(j.type in _MOVING for j in path)

    depth = {lk: arm_depth(lk) for lk in links}
    best = max(depth.values())
    if best <= 0:  # every moving joint is a tool joint: fall back to the deepest leaf
        leaves = [lk for lk in links if lk not in {j.parent for j in joints.values()}]
        return max(leaves, key=lambda lk: sum(j.type in _MOVING for j in _path(lk, parent_of)))
    deepest = [lk for lk in links if depth[lk] == best]

    def score(link: str) -> tuple[int, int]:
        fixed_below = 0
        for j in reversed(_path(link, parent_of)):
            if j.type in _MOVING:
                break
            fixed_below += 1
        return (1 if _words(link) & _EE_WORDS else 0, fixed_below)

    # first of the deepest arm chains in file order; along it, the tool frame or the flange
    first = deepest[0]
    arm_joint = next(j for j in reversed(_path(first, parent_of)) if j.type in _MOVING)
    same_body = [lk for lk in deepest if next(j for j in reversed(_path(lk, parent_of))
                                               if j.type in _MOVING) is arm_joint]
    return max(same_body, key=score)


def _tree(path: Path, links: dict[str, Link], joints: dict[str, _UJoint]) -> tuple[str, dict[str, _UJoint]]:
    """The root link and each non-root link's parent joint; rejects loops and forests."""
    parent_of: dict[str, _UJoint] = {}
    for j in joints.values():
        if j.child in parent_of:
            raise RobotFileError(path, f"link {j.child!r} has two parent joints "
                                       f"({parent_of[j.child].name!r}, {j.name!r}): kinematic loop, not a tree")
        parent_of[j.child] = j
    roots = [name for name in links if name not in parent_of]
    if len(roots) != 1:
        what = "no root link (every link has a parent: a loop)" if not roots else f"several root links {roots}"
        raise RobotFileError(path, f"{what}; a URDF must be a single tree")
    for name in links:  # walk up: a loop never reaches the root
        seen = set()
        cur = name
        while cur in parent_of:
            if cur in seen:
                raise RobotFileError(path, f"kinematic loop through link {cur!r}")
            seen.add(cur)
            cur = parent_of[cur].parent
    return roots[0], parent_of


def _path(link: str, parent_of: dict[str, _UJoint]) -> list[_UJoint]:
    out = []
    while link in parent_of:
        out.append(parent_of[link])
        link = parent_of[link].parent
    return out[::-1]


def _merge(parts: list[tuple[Link, FloatArray]], name: str) -> Link:
    """One link equivalent to ``parts`` (each re-expressed by its transform)."""
    moved = [link.moved(T) for link, T in parts]
    m = sum(link.mass for link in moved)
    if m == 0.0:
        inertia = np.sum([link.inertia for link in moved], axis=0)
        return Link(name, 0.0, np.zeros(3), inertia)
    c = np.sum([link.mass * link.com for link in moved], axis=0) / m
    inertia = np.zeros((3, 3))
    for link in moved:
        r = link.com - c
        inertia = inertia + link.inertia + link.mass * (r @ r * np.eye(3) - np.outer(r, r))
    return Link(name, m, c, 0.5 * (inertia + inertia.T))


def _sidecar(urdf: Path) -> Path | None:
    cand = urdf.with_suffix(".motorcap.toml")
    return cand if cand.is_file() else None


def load_urdf(path: str | Path, *, end_effector: str | None = None, sidecar: str | Path | None = None) -> Robot:
    """Load a URDF robot (see the module docstring for the rules and the sidecar)."""
    path = Path(path)
    root_el = _parse(path)
    if root_el.tag != "robot":
        raise RobotFileError(path, f"root element is <{root_el.tag}>, expected <robot>")
    warnings: list[str] = []
    links, invalid = _links(path, root_el)
    joints = _joints(path, root_el, links, warnings)
    return assemble(path, Tree(root_el.get("name") or path.stem, "URDF", links, invalid, joints, warnings),
                    end_effector=end_effector, sidecar=sidecar)


@dataclass
class Tree:
    """A robot file read into links and joints, before the chain is chosen: ``links`` by name (inertia
    in each link's frame), ``joints`` by name (parent and child links, origin, axis, the drive data
    as :class:`Joint` keywords in ``attrs``), links whose inertial data are ``invalid`` and why,
    ``warnings`` on what was read; ``gravity`` (3,) m/s²; ``notes`` on what the format holds that
    was not read."""

    name: str
    kind: str
    links: dict[str, Link]
    invalid: dict[str, str]
    joints: dict[str, _UJoint]
    warnings: list[str]
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    notes: tuple[str, ...] = ()


def assemble(path: Path, tree: Tree, *, end_effector: str | None = None, sidecar: str | Path | None = None) -> Robot:
    """The :class:`Robot` of a tree read from ``path`` (URDF or MJCF) and its optional sidecar: the
    chain to the end-effector (the default's rule in the module docstring), the bodies it carries,
    the joints off it locked."""
    links, invalid, joints, warnings = tree.links, tree.invalid, tree.joints, tree.warnings
    root, parent_of = _tree(path, links, joints)
    side_path = Path(sidecar) if sidecar is not None else _sidecar(path)
    side: dict[str, Any] = read_toml(side_path) if side_path is not None else {}
    sp = side_path or path
    top = Fields(sp, "", side)
    rf = Fields(sp, "robot", top.raw("robot", {}))
    name = rf.string("name", tree.name)
    gravity = rf.vector("gravity_m_s2", 3, list(tree.gravity))
    source = rf.string("source", f"{tree.kind} {path.name}" + (f" + {side_path.name}" if side_path else ""))
    rf.done()
    ef = Fields(sp, "end_effector", top.raw("end_effector", {}))
    ee_link = end_effector or (ef.string("link") if ef.has("link") else None)
    tool = xyz_rpy(ef.vector("tool_xyz_m", 3, [0, 0, 0]), ef.vector("tool_rpy_rad", 3, [0, 0, 0]))
    ef.raw("link")
    ef.done()
    chose_ee = ee_link is None
    if ee_link is None:
        ee_link = _default_end_effector(links, joints, parent_of)
    elif ee_link not in links:
        raise RobotFileError(path, f"end-effector link {ee_link!r} does not exist; links: {', '.join(links)}")
    chain = _chain(path, root, ee_link, parent_of)
    owner, locked, follows_chain = _owners(links, chain, parent_of)
    for lk, why in invalid.items():
        if owner[lk][0] >= 0:
            raise RobotFileError(path, f"{why}; the link moves with joint {chain[owner[lk][0]].name!r}, so its "
                                       "inertia matters: fix its <inertial>")
        warnings.append(f"link {lk!r} rides the fixed base and is ignored: {why}")
    out_joints, out_links = _bodies(path, sp, top, links, joints, chain, owner)
    for key in ("configurations_rad", "configurations_deg"):
        top.raw(key)
    top.done()
    frames = {lk: Frame(lk, k, T) for lk, (k, T) in owner.items()}
    k, T = owner[ee_link]
    index = {j.name for j in chain}
    rigid = [lk for lk in links if owner[lk][0] == k and all(
        j.type == "fixed" or j.name in index for j in _path(lk, parent_of))]
    has_child = {j.parent for j in joints.values()}
    ends = [lk for lk in links if lk not in has_child and lk not in rigid
            and any(j.type in _MOVING for j in _path(lk, parent_of))]
    ee = Frame(ee_link if np.allclose(tool, np.eye(4)) else f"{ee_link}+tool", k, T @ tool)
    notes = _notes(ee_link, chose_ee, locked, follows_chain, chain, side_path is None and tree.kind == "URDF",
                   warnings) + list(tree.notes)
    try:
        return Robot(name=name, joints=tuple(out_joints), links=tuple(out_links), gravity=np.array(gravity),
                     end_effector=ee, frames=frames, source=source, notes=tuple(notes),
                     ee_candidates=(*rigid, *ends),
                     configurations=_configurations(sp, side, sum(1 for j in chain if "mimic" not in j.attrs)))
    except MotorcapError as exc:
        raise RobotFileError(path, str(exc)) from None


def _chain(path: Path, root: str, ee_link: str, parent_of: dict[str, _UJoint]) -> list[_UJoint]:
    """The moving joints from the root to ``ee_link``; a mimic joint whose leader is off the chain
    is locked with its leader (left out)."""
    on_path = [j for j in _path(ee_link, parent_of) if j.type in _MOVING]
    path_names = {j.name for j in on_path}
    chain = [j for j in on_path if "mimic" not in j.attrs or j.attrs["mimic"][0] in path_names]
    if not any("mimic" not in j.attrs for j in chain):
        raise RobotFileError(path, f"no moving joint between root {root!r} and end-effector {ee_link!r}")
    return chain


def _locked_value(j: _UJoint) -> float:
    """Where a joint off the chain is held: 0, so its mimics at their offset."""
    return float(j.attrs["mimic"][2]) if "mimic" in j.attrs else 0.0


def _owners(links: dict[str, Any], chain: list[_UJoint], parent_of: dict[str, _UJoint]
            ) -> tuple[dict[str, tuple[int, FloatArray]], list[str], list[str]]:
    """Each link rides on the last chain joint above it (index, -1 for the base) at a fixed offset,
    every other joint locked; also the locked joints, and the side-branch mimics of chain joints."""
    index = {j.name: i for i, j in enumerate(chain)}
    owner: dict[str, tuple[int, FloatArray]] = {}
    locked: list[str] = []
    follows_chain: list[str] = []
    for lk in links:
        k, T = -1, np.eye(4)
        for j in _path(lk, parent_of):
            if j.name in index:
                k, T = index[j.name], np.eye(4)
                continue
            T = T @ j.origin
            if j.type in _MOVING:
                T = T @ _motion(j, _locked_value(j))
                if j.name not in locked:
                    locked.append(j.name)
                    if "mimic" in j.attrs and j.attrs["mimic"][0] in index:
                        follows_chain.append(f"{j.name} (mimics {j.attrs['mimic'][0]})")
        owner[lk] = (k, T)
    return owner, locked, follows_chain


def _bodies(path: Path, sp: Path, top: Fields, links: dict[str, Any], joints: dict[str, _UJoint],
            chain: list[_UJoint], owner: dict[str, tuple[int, FloatArray]]) -> tuple[list[Joint], list[Link]]:
    """The chain's joints (with the sidecar's drive data) and the bodies they carry (the links
    riding on each, merged)."""
    jt = Fields(sp, "joints", top.raw("joints", {}))
    moving_names = {j.name for j in joints.values() if j.type in _MOVING}
    for key in jt.table:
        if key not in moving_names:
            jt.fail(jt.key(key), "no moving joint of that name in the URDF; moving joints: "
                    + ", ".join(sorted(moving_names)))
        jt.raw(key)
    out_joints, out_links = [], []
    try:
        for i, j in enumerate(chain):
            k, T_parent = owner[j.parent]
            assert k == i - 1
            kw = dict(j.attrs)
            mimic = kw.pop("mimic", None)
            if mimic is not None:
                kw.update(mimic_of=mimic[0], mimic_multiplier=mimic[1], mimic_offset=mimic[2])
            if j.name in jt.table:
                f = Fields(sp, f"joints.{j.name}", jt.table[j.name])
                kw = drive_fields(f, kw)
                f.done()
            out_joints.append(Joint(name=j.name, kind="prismatic" if j.type == "prismatic" else "revolute",
                                    placement=T_parent @ j.origin, axis=j.axis, **kw))
            parts = [(links[lk], T) for lk, (kk, T) in owner.items() if kk == i]
            out_links.append(_merge(parts, j.child))
    except InvalidParameterError as exc:
        raise RobotFileError(path, str(exc)) from None
    return out_joints, out_links


def _notes(ee_link: str, chose_ee: bool, locked: list[str], follows_chain: list[str], chain: list[_UJoint],
           no_sidecar: bool, warnings: list[str]) -> list[str]:
    """What a user should know about how the file was read."""
    notes = []
    if chose_ee:
        notes.append(f"end-effector {ee_link!r}: the end of the arm, before any gripper joint "
                     "(choose another with --ee LINK; `motorcap info` lists them)")
    if locked:
        notes.append(f"joints off the chain to {ee_link!r} are locked: {', '.join(locked)}")
    if follows_chain:
        notes.append("warning: mimic joints on a side branch are held at their leader's zero, not coupled: "
                     + ", ".join(follows_chain))
    coupled = [f"{j.name} = {j.attrs['mimic'][1]:g}·{j.attrs['mimic'][0]} + {j.attrs['mimic'][2]:g}"
               for j in chain if "mimic" in j.attrs]
    if coupled:
        notes.append("mimic joints follow their leaders: " + "; ".join(coupled))
    if no_sidecar:
        notes.append("no sidecar: no motor inertia, gear ratio or friction beyond URDF <dynamics>")
    return notes + [f"warning: {w}" for w in warnings]
