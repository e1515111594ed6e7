"""What ``motorcap info`` shows about a robot: a JSON-ready dict and its text rendering."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from motorcap.robots.model import Robot


def robot_info(robot: Robot) -> dict[str, Any]:
    """A description of ``robot`` with SI units in the key names."""
    joints = []
    for j, link in zip(robot.joints, robot.links, strict=True):
        angular = j.kind == "revolute"
        joints.append({
            "name": j.name,
            "kind": j.kind,
            ("limits_rad" if angular else "limits_m"): [j.lower, j.upper],
            ("velocity_limit_rad_s" if angular else "velocity_limit_m_s"): j.velocity_limit,
            ("torque_limit_nm" if angular else "force_limit_n"): j.torque_limit,
            "gear_ratio": j.gear_ratio,
            "motor_inertia_kgm2": j.motor_inertia,
            ("armature_kgm2" if angular else "armature_kg"): j.armature,
            ("viscous_nms" if angular else "viscous_ns_per_m"): j.viscous,
            ("coulomb_nm" if angular else "coulomb_n"): [j.coulomb_pos, j.coulomb_neg],
            "link": link.name,
            "link_mass_kg": link.mass,
            "link_com_m": link.com.tolist(),
            **({"mimic": {"leader": j.mimic_of, "multiplier": j.mimic_multiplier, "offset": j.mimic_offset}}
               if j.mimic_of else {}),
        })
    configs = {}
    for name, q in robot.configurations.items():
        pose = robot.forward_kinematics(q)
        configs[name] = {"q_rad": q.tolist(), "end_effector_position_m": pose.position.tolist()}
    ee = robot.end_effector
    assert ee is not None
    return {
        "name": robot.name,
        "source": robot.source,
        "dof": robot.dof,
        "total_mass_kg": float(np.sum(robot.masses)),
        "gravity_m_s2": robot.gravity.tolist(),
        "end_effector": {"frame": ee.name, "link_index": ee.link, "candidates": list(robot.ee_candidates)},
        "joints": joints,
        "configurations": configs,
        "notes": list(robot.notes),
    }


def _fmt(x: float, scale: float = 1.0, digits: int = 4) -> str:
    return "-" if not math.isfinite(x) else f"{x * scale + 0.0:.{digits}g}"  # + 0.0: no "-0"


def format_info(info: dict[str, Any]) -> str:
    """Human-readable rendering of :func:`robot_info` (degrees for angles)."""
    lines = [f"{info['name']}: {info['dof']} degrees of freedom, {info['total_mass_kg']:.4g} kg of links",
             f"source: {info['source']}" if info["source"] else "",
             f"end-effector: {info['end_effector']['frame']}", ""]
    w = max(8, *(len(j["name"]) for j in info["joints"]))
    head = (f"{'joint':{w}s} {'kind':9s} {'limits':>18s} {'vel lim':>9s} {'torque':>8s} {'gear':>9s} "
            f"{'armature':>9s} {'viscous':>9s} {'coulomb +/-':>16s} {'mass kg':>8s}")
    lines += [head, "-" * len(head)]
    for j in info["joints"]:
        rev = j["kind"] == "revolute"
        k = 180 / math.pi if rev else 1.0
        lo, hi = j["limits_rad" if rev else "limits_m"]
        lim = f"[{_fmt(lo, k)}, {_fmt(hi, k)}]{'deg' if rev else 'm'}"
        vel = j["velocity_limit_rad_s" if rev else "velocity_limit_m_s"]
        tq = j["torque_limit_nm" if rev else "force_limit_n"]
        cp, cn = j["coulomb_nm" if rev else "coulomb_n"]
        kind = "mimic" if "mimic" in j else j["kind"]
        lines.append(f"{j['name']:{w}s} {kind:9s} {lim:>18s} {_fmt(vel, k):>9s} {_fmt(tq):>8s} "
                     f"{_fmt(j['gear_ratio'], 1, 6):>9s} {_fmt(j['armature_kgm2' if rev else 'armature_kg']):>9s} "
                     f"{_fmt(j['viscous_nms' if rev else 'viscous_ns_per_m']):>9s} "
                     f"{_fmt(cp) + '/' + _fmt(cn):>16s} {_fmt(j['link_mass_kg']):>8s}")
    lines.append("(vel lim deg/s or m/s; torque N·m or N; armature kg·m² or kg; viscous N·m·s/rad or N·s/m; coulomb "
                 "N·m or N; joint side)")
    for j in info["joints"]:
        if "mimic" in j:
            m = j["mimic"]
            lines.append(f"mimic: {j['name']} = {m['multiplier']:g} · {m['leader']} + {m['offset']:g} (not a DOF)")
    if info["end_effector"]["candidates"]:
        lines.append("end-effector candidates (--ee LINK): " + ", ".join(info["end_effector"]["candidates"]))
    if info["configurations"]:
        lines += ["", "end-effector position at named configurations (m):"]
        for name, c in info["configurations"].items():
            p = c["end_effector_position_m"]
            qdeg = ", ".join(f"{v * 180 / math.pi:.4g}" for v in c["q_rad"])
            lines.append(f"  {name:6s} [{p[0]:8.4f}, {p[1]:8.4f}, {p[2]:8.4f}]   q = [{qdeg}] deg")
    for note in info["notes"]:
        lines.append(f"note: {note}")
    return "\n".join(line for line in lines if line is not None)
