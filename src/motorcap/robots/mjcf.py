"""MJCF robots (MuJoCo's format), read through MuJoCo's own compiler.

``mujoco.MjModel.from_xml_path`` resolves defaults, includes, ``<compiler>`` settings (angles,
``autolimits``, inertia from geoms) and meshes; motorcap reads the *compiled* model, so what it
holds is what MuJoCo simulates.  The kinematic tree becomes the links and joints of
:mod:`motorcap.robots.urdf`, and the same rules choose the chain and the end-effector:

* every body is a link; a body's joints become joints in order (hinge → revolute, or continuous
  when unlimited; slide → prismatic), through massless links when a body has several; the link
  frame sits on the last hinge's anchor (``jnt_pos``), and what the body carries is moved by it;
* every site is a link fixed to its body, so a tool site (``attachment_site``, ``pinch``...) can
  be the end-effector;
* a free joint on a body of the world is its base, held fixed; ball joints are locked (noted);
* ``<equality joint1 joint2 polycoef>`` couplings that are linear become mimic joints
  (``q1 = q1_0 + a0 + a1 (q2 - q2_0)``); others lock the follower (noted).

Drive data from the model: ``armature`` → the joint-side motor inertia; ``damping`` → viscous
friction; ``frictionloss`` → Coulomb friction of that size in both directions (MuJoCo enforces
it as a constraint, a force of at most that size that stops the joint in the band; motorcap's
law is the same force once the joint moves, smoothed by tanh over ``1e-4`` rad/s in the closed
loop); the torque limit from the joint's ``actuatorfrcrange`` and its actuators: the gear times
the smaller of the ``forcerange`` and, for a motor (fixed gain, no bias), ``ctrlrange`` times the
gain; joint ``range`` → limits; named keyframes → named configurations (``--q home``).  What is
not read is said in the robot's notes: tendons, position and velocity actuators' own gains
(motorcap's controller is its own; give ``--kp``), springs (``stiffness``), gravity compensation
(``gravcomp``), contacts.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from motorcap._io import input_problem
from motorcap.exceptions import RobotFileError, brief
from motorcap.robots.model import FloatArray, Link, Robot
from motorcap.robots.urdf import Tree, _UJoint, assemble

_MAX_BYTES = 32 * 1024 * 1024


def _mujoco() -> Any:
    try:
        import mujoco
    except ImportError:
        raise RobotFileError("MJCF", "reading MJCF needs MuJoCo: pip install 'motorcap[mjcf]'") from None
    return mujoco


def is_mjcf(path: Path) -> bool:
    """Whether the XML file's root element is ``<mujoco>`` (read from its first 64 KiB)."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(65536).decode("utf-8", errors="replace")
    except OSError:
        return False
    i = 0
    while True:  # skip the declaration, comments and doctype
        j = head.find("<", i)
        if j < 0:
            return False
        if head.startswith(("<?", "<!"), j):
            end = head.find("-->", j) + 3 if head.startswith("<!--", j) else head.find(">", j) + 1
            if end <= 0:
                return False
            i = end
            continue
        return head[j + 1:j + 7] == "mujoco" and not head[j + 7:j + 8].isalnum()


def _transform(pos: Any, quat: Any) -> FloatArray:
    """The (4, 4) transform of a MuJoCo position (3,) and unit quaternion ``w x y z`` (4,)."""
    w, x, y, z = (float(v) for v in quat)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    T = np.eye(4)
    T[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                 [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                 [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]
    T[:3, 3] = np.asarray(pos, dtype=np.float64)
    return T


def _motion(axis: FloatArray, q: float, hinge: bool) -> FloatArray:
    """The transform of a hinge's rotation (rad) or a slide's travel (m) ``q`` about/along ``axis``."""
    u = axis / np.linalg.norm(axis)
    T = np.eye(4)
    if not hinge:
        T[:3, 3] = q * u
        return T
    K = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
    T[:3, :3] = np.eye(3) + math.sin(q) * K + (1 - math.cos(q)) * (K @ K)
    return T


def _shift(p: FloatArray) -> FloatArray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def compile_mjcf(path: Path) -> Any:
    """MuJoCo's compiled model of ``path``; its errors in one line."""
    problem = input_problem(path, _MAX_BYTES)
    if problem:
        raise RobotFileError(path, problem)
    mujoco = _mujoco()
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except (ValueError, RuntimeError) as exc:
        raise RobotFileError(path, f"MuJoCo cannot compile it: {brief(exc)}") from None


def load_mjcf(path: str | Path, *, end_effector: str | None = None, sidecar: str | Path | None = None) -> Robot:
    """Load an MJCF robot (see the module docstring); ``end_effector`` names a body or site."""
    path = Path(path)
    m = compile_mjcf(path)
    robot = assemble(path, mjcf_tree(path, m), end_effector=end_effector, sidecar=sidecar)
    keys = _keyframes(m, robot)
    return robot.replace(configurations={**keys, **robot.configurations}) if keys else robot


def _keyframes(m: Any, robot: Robot) -> dict[str, FloatArray]:
    """The model's named keyframes (``<key name="home" qpos=...>``) as configurations of the chain
    (rad or m, in its joint order): ``--q home`` then works."""
    mujoco = _mujoco()
    out: dict[str, FloatArray] = {}
    adr = []
    for name in robot.joint_names:
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        if j < 0:
            return {}
        adr.append(int(m.jnt_qposadr[j]))
    for k in range(m.nkey):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_KEY, k)
        q = np.asarray(m.key_qpos[k], dtype=np.float64)[adr]
        if name and np.all(np.isfinite(q)):
            out[name] = q
    return out


def _name(mujoco: Any, m: Any, kind: Any, i: int, fallback: str) -> str:
    return mujoco.mj_id2name(m, kind, i) or fallback


def mjcf_tree(path: Path, m: Any) -> Tree:
    """The links and joints of the compiled model ``m`` (see the module docstring)."""
    mujoco = _mujoco()
    obj = mujoco.mjtObj
    names: set[str] = set()

    def unique(name: str) -> str:
        base, k = name, 1
        while name in names:
            k += 1
            name = f"{base}_{k}"
        names.add(name)
        return name

    body_name = [unique(_name(mujoco, m, obj.mjOBJ_BODY, b, "world" if b == 0 else f"body{b}"))
                 for b in range(m.nbody)]
    links: dict[str, Link] = {body_name[0]: Link(body_name[0], 0.0, np.zeros(3), np.zeros((3, 3)))}
    joints: dict[str, _UJoint] = {}
    warnings: list[str] = []
    notes: list[str] = []
    offset = {0: np.zeros(3)}  # body → where its link frame sits in the body frame (the last hinge's anchor)
    limits = _torque_limits(mujoco, m)
    mimic, locked_by_equality = _couplings(mujoco, m, warnings)
    for b in range(1, m.nbody):
        parent = int(m.body_parentid[b])
        T = _shift(-offset[parent]) @ _transform(m.body_pos[b], m.body_quat[b])
        parent_link = body_name[parent]
        anchor = np.zeros(3)
        jids = [j for j in range(m.njnt) if int(m.jnt_bodyid[j]) == b]
        moving = []
        for j in jids:
            jname = _name(mujoco, m, obj.mjOBJ_JOINT, j, f"joint{j}")
            kind = int(m.jnt_type[j])
            if kind == mujoco.mjtJoint.mjJNT_FREE:
                what = "its base, held fixed" if parent == 0 else "locked"
                notes.append(f"free joint {jname!r} of body {body_name[b]!r}: {what}")
                continue
            if kind == mujoco.mjtJoint.mjJNT_BALL:
                warnings.append(f"ball joint {jname!r} is locked (motorcap models hinge and slide joints)")
                continue
            if jname in locked_by_equality:
                warnings.append(f"joint {jname!r} is locked: {locked_by_equality[jname]}")
                continue
            moving.append((j, jname, kind))
        for k, (j, jname, kind) in enumerate(moving):
            hinge = kind == mujoco.mjtJoint.mjJNT_HINGE
            p = np.asarray(m.jnt_pos[j], dtype=np.float64) if hinge else anchor
            origin = T @ _shift(p - anchor) if k == 0 else _shift(p - anchor)
            ref = float(m.qpos0[m.jnt_qposadr[j]])  # the angle (or travel) of the body's pose as written
            if ref != 0.0:
                origin = origin @ _motion(np.asarray(m.jnt_axis[j], dtype=np.float64), -ref, hinge)
            child = body_name[b] if k == len(moving) - 1 else unique(f"{body_name[b]}__{jname}")
            if child not in links:
                links[child] = Link(child, 0.0, np.zeros(3), np.zeros((3, 3)))
            joints[jname] = _UJoint(jname, _joint_type(m, j, hinge), parent_link, child, origin,
                                    np.asarray(m.jnt_axis[j], dtype=np.float64), _drive(m, j, jname, limits, mimic))
            parent_link, anchor = child, p
        if not moving:
            fixed = unique(f"{body_name[b]}__fixed")
            links.setdefault(body_name[b], Link(body_name[b], 0.0, np.zeros(3), np.zeros((3, 3))))
            joints[fixed] = _UJoint(fixed, "fixed", parent_link, body_name[b], T, np.array([1.0, 0.0, 0.0]), {})
        offset[b] = anchor
        inertia = np.diag(np.asarray(m.body_inertia[b], dtype=np.float64))
        body = Link(body_name[b], float(m.body_mass[b]), np.zeros(3), inertia)
        links[body_name[b]] = body.moved(_shift(-anchor) @ _transform(m.body_ipos[b], m.body_iquat[b]))
    for s in range(m.nsite):
        b = int(m.site_bodyid[s])
        sname = unique(_name(mujoco, m, obj.mjOBJ_SITE, s, f"site{s}"))
        links[sname] = Link(sname, 0.0, np.zeros(3), np.zeros((3, 3)))
        joint = unique(f"{sname}__site")
        joints[joint] = _UJoint(joint, "fixed", body_name[b], sname,
                                _shift(-offset[b]) @ _transform(m.site_pos[s], m.site_quat[s]), np.array([1.0, 0, 0]),
                                {})
    notes += _not_read(mujoco, m)
    g = tuple(float(x) for x in m.opt.gravity)
    return Tree(_model_name(path), "MJCF", links, {}, joints, warnings, (g[0], g[1], g[2]), tuple(notes))


def _model_name(path: Path) -> str:
    """The file's name, or its folder's for the generic names models ship under (``robot.xml``)."""
    generic = {"robot", "scene", "model", "main"}
    return path.parent.name if path.stem.lower() in generic and path.parent.name else path.stem


def _joint_type(m: Any, j: int, hinge: bool) -> str:
    if not hinge:
        return "prismatic"
    return "revolute" if bool(m.jnt_limited[j]) else "continuous"


def _drive(m: Any, j: int, name: str, limits: dict[int, float], mimic: dict[str, tuple[str, float, float]]
           ) -> dict[str, Any]:
    """The :class:`~motorcap.robots.model.Joint` keywords of joint ``j``."""
    dof = int(m.jnt_dofadr[j])
    attrs: dict[str, Any] = {"viscous": float(m.dof_damping[dof]), "motor_inertia": float(m.dof_armature[dof])}
    f = float(m.dof_frictionloss[dof])
    attrs.update(coulomb_pos=f, coulomb_neg=-f)
    if bool(m.jnt_limited[j]):
        lo, hi = (float(v) for v in m.jnt_range[j])
        if lo < hi:
            attrs.update(lower=lo, upper=hi)
    if j in limits:
        attrs["torque_limit"] = limits[j]
    if name in mimic:
        attrs["mimic"] = mimic[name]
    return attrs


def _torque_limits(mujoco: Any, m: Any) -> dict[int, float]:
    """Per joint id, the largest torque its actuators can apply (N·m or N, joint side)."""
    out: dict[int, float] = {}
    for j in range(m.njnt):
        if bool(m.jnt_actfrclimited[j]):
            out[j] = float(np.max(np.abs(m.jnt_actfrcrange[j])))
    by_joint: dict[int, float] = {}
    for a in range(m.nu):
        if int(m.actuator_trntype[a]) != mujoco.mjtTrn.mjTRN_JOINT:
            continue
        j = int(m.actuator_trnid[a][0])
        gear = abs(float(m.actuator_gear[a][0]))
        motor = (int(m.actuator_gaintype[a]) == mujoco.mjtGain.mjGAIN_FIXED
                 and int(m.actuator_biastype[a]) == mujoco.mjtBias.mjBIAS_NONE)
        bounds = []  # on the actuator's force, before the gear
        if bool(m.actuator_forcelimited[a]):
            bounds.append(float(np.max(np.abs(m.actuator_forcerange[a]))))
        if motor and bool(m.actuator_ctrllimited[a]):
            bounds.append(float(np.max(np.abs(m.actuator_ctrlrange[a]))) * abs(float(m.actuator_gainprm[a][0])))
        force = min(bounds) if bounds else None
        if force is not None and gear > 0:
            by_joint[j] = by_joint.get(j, 0.0) + force * gear
    for j, tau in by_joint.items():
        out[j] = min(out.get(j, math.inf), tau)
    return {j: t for j, t in out.items() if t > 0 and math.isfinite(t)}


def _couplings(mujoco: Any, m: Any, warnings: list[str]) -> tuple[dict[str, tuple[str, float, float]],
                                                                    dict[str, str]]:
    """Active joint equalities: linear ones as mimic joints ``{follower: (leader, a1, offset)}``,
    others (constant, polynomial) as locked followers ``{follower: why}``."""
    mimic: dict[str, tuple[str, float, float]] = {}
    locked: dict[str, str] = {}
    for e in range(m.neq):
        if int(m.eq_type[e]) != mujoco.mjtEq.mjEQ_JOINT or not bool(m.eq_active0[e]):
            continue
        j1, j2 = int(m.eq_obj1id[e]), int(m.eq_obj2id[e])
        n1 = _name(mujoco, m, mujoco.mjtObj.mjOBJ_JOINT, j1, f"joint{j1}")
        coef = [float(c) for c in m.eq_data[e][:5]]
        y0 = float(m.qpos0[m.jnt_qposadr[j1]])
        if j2 < 0:
            locked[n1] = "an equality holds it at a constant"
            continue
        n2 = _name(mujoco, m, mujoco.mjtObj.mjOBJ_JOINT, j2, f"joint{j2}")
        if any(abs(c) > 0 for c in coef[2:]):
            locked[n1] = f"its equality with {n2!r} is a polynomial, not a linear coupling"
            continue
        x0 = float(m.qpos0[m.jnt_qposadr[j2]])
        mimic[n1] = (n2, coef[1], y0 + coef[0] - coef[1] * x0)
    return mimic, locked


def _not_read(mujoco: Any, m: Any) -> list[str]:
    """What the model holds that motorcap does not use, in words."""
    out = []
    if m.ntendon:
        out.append(f"{m.ntendon} tendon(s) not read (their couplings and forces are not in the dynamics)")
    servo = [_name(mujoco, m, mujoco.mjtObj.mjOBJ_ACTUATOR, a, f"actuator{a}") for a in range(m.nu)
             if int(m.actuator_biastype[a]) != mujoco.mjtBias.mjBIAS_NONE]
    if servo:
        kp = sorted({round(float(m.actuator_gainprm[a][0]), 6) for a in range(m.nu)
                     if int(m.actuator_biastype[a]) != mujoco.mjtBias.mjBIAS_NONE})
        out.append(f"position/velocity actuators ({', '.join(servo[:4])}{'...' if len(servo) > 4 else ''}; gains "
                   f"{', '.join(f'{k:g}' for k in kp[:4])}): their own gains are not motorcap's controller "
                   "(give --kp/--kv to use them); their force ranges are read as torque limits")
    if np.any(np.asarray(m.jnt_stiffness) != 0):
        out.append("joint springs (stiffness) not read")
    grav = [_name(mujoco, m, mujoco.mjtObj.mjOBJ_BODY, b, f"body{b}") for b in range(m.nbody)
            if hasattr(m, "body_gravcomp") and float(m.body_gravcomp[b]) != 0.0]
    if grav:
        out.append(f"gravity compensation (gravcomp) of {', '.join(grav[:4])}{'...' if len(grav) > 4 else ''} not "
                   "read: motorcap's arm feels all of gravity, and its controller's model compensates it")
    out.append("contacts and joint-limit constraints not simulated")
    return out
