"""JSON and text views of a pseudo-index result (``motorcap pip``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from motorcap.arrays import inverse_abs
from motorcap.constraint.error import PseudoIndex
from motorcap.control.controller import Controller
from motorcap.geometry import AXES, along


def _xyz(v: np.ndarray) -> dict[str, float]:
    return {a: float(v[i]) for i, a in enumerate(AXES)}


def pip_summary(robot: str, q: np.ndarray, qdot0: np.ndarray, mass_error: float, controller: Controller,
                result: PseudoIndex, direction: np.ndarray | None) -> dict[str, Any]:
    """SI, JSON-ready: ρ is dimensionless here (``qd = ρ qdot0``), so coefficients are in m
    and pI_p in 1/m."""
    t = result.terms
    out: dict[str, Any] = {
        "robot": robot,
        "q": q.tolist(),
        "qdot0": qdot0.tolist(),
        "mass_error": mass_error,
        "controller": controller.kind,
        "kp": controller.kp.tolist(),
        "kv": controller.kv.tolist(),
        "gain_units": ("kp N·m/rad, kv N·m·s/rad" if controller.kind == "pd-feedforward" else "kp 1/s², kv 1/s"),
        "intercept_m": _xyz(result.intercept),
        "linear_coefficient_m": _xyz(result.linear),
        "quadratic_coefficient_m": _xyz(result.quadratic),
        "pIp_per_m": _xyz(result.pIp),
        "pIp_unit": "1/m: qd = rho * qdot0 with rho dimensionless, d = intercept + linear rho + quadratic rho^2 "
                    "(not the task's pIp_per_m_s2, whose rho = 1/T_mt)",
        "terms_m": {name: getattr(t, name).tolist() for name in
                    ("kinematic", "gravity", "coulomb", "viscous", "velocity_product", "total")},
        "joint_error_rad": t.joint_error.tolist(),
        "position_jacobian_condition_number": float(result.condition_number),
        "notes": [],
    }
    if direction is not None:
        c = float(along(result.quadratic, direction))
        out["direction"] = {"u": direction.tolist(), "intercept_m": float(along(result.intercept, direction)),
                            "linear_coefficient_m": float(along(result.linear, direction)),
                            "quadratic_coefficient_m": c, "pIp_per_m": float(inverse_abs(c))}
    if np.all(result.quadratic == 0):
        out["notes"].append("the velocity-product error is zero (no mass error?): pI_p is infinite, null in JSON")
    return out


def format_pip(s: dict[str, Any]) -> str:
    def num(x: float) -> str:
        return "inf" if not np.isfinite(x) else f"{x + 0.0:.6g}"  # + 0.0: no "-0"

    lines = [f"{s['robot']}  controller {s['controller']}  mass error {s['mass_error']:+g}",
             f"q = {np.round(s['q'], 6).tolist()} rad   qdot0 = {np.round(s['qdot0'], 6).tolist()} rad/s",
             "", f"{'axis':6s} {'intercept m':>15s} {'linear m':>13s} {'quadratic c m':>15s} {'pI_p 1/m':>13s}"]
    for a in AXES:
        lines.append(f"{a:6s} {num(s['intercept_m'][a]):>15s} {num(s['linear_coefficient_m'][a]):>13s} "
                     f"{num(s['quadratic_coefficient_m'][a]):>15s} {num(s['pIp_per_m'][a]):>13s}")
    if "direction" in s:
        d = s["direction"]
        u = np.round(d["u"], 4).tolist()
        lines.append(f"{'u':6s} {num(d['intercept_m']):>15s} {num(d['linear_coefficient_m']):>13s} "
                     f"{num(d['quadratic_coefficient_m']):>15s} {num(d['pIp_per_m']):>13s}   u = {u}")
    lines += ["", "terms of d at rho = 1 (m):"]
    for name, v in s["terms_m"].items():
        lines.append(f"  {name:17s} [{', '.join(f'{x:+.4e}' for x in v)}]")
    lines += [f"position Jacobian condition number {s['position_jacobian_condition_number']:.4g}"]
    lines += [f"note: {n}" for n in s["notes"]]
    return "\n".join(lines)
