"""Drive and limit data shared by the DH loader and the URDF sidecar.

Keys (all optional), per joint:
``gear_ratio``; ``motor_inertia_kgm2`` (motor side) or ``armature_kgm2`` (joint side);
``viscous_motor_nms`` (motor side B) or ``viscous_nms`` (joint side);
``coulomb_motor_nm = [Tc+, Tc-]`` (motor side) or ``coulomb_nm = [+, -]`` (joint side);
``limits_deg``/``limits_rad``/``limits_m`` = [lower, upper];
``velocity_limit_deg_s``/``velocity_limit_rad_s``/``velocity_limit_m_s``; ``torque_limit_nm``.
Motor-side values become joint side as docs/method.md §2: ``G² Jm``, ``G² B``, ``|G| Tc``.
"""

from __future__ import annotations

import math
from typing import Any

from motorcap.robots._schema import Fields


def drive_fields(f: Fields, base: dict[str, Any] | None = None) -> dict[str, Any]:
    """Joint keyword arguments from table ``f``, over defaults ``base`` (e.g. from a URDF)."""
    out: dict[str, Any] = dict(base or {})
    G = f.number("gear_ratio", out.get("gear_ratio", 1.0))
    if G == 0:
        f.fail(f.key("gear_ratio"), "must be non-zero")
    out["gear_ratio"] = G
    which = f.one_of("motor_inertia_kgm2", "armature_kgm2")
    if which == "motor_inertia_kgm2":
        out["motor_inertia"] = f.number(which, minimum=0.0)
    elif which == "armature_kgm2":
        out["motor_inertia"] = f.number(which, minimum=0.0) / G**2
    which = f.one_of("viscous_motor_nms", "viscous_nms")
    if which == "viscous_motor_nms":
        out["viscous"] = G**2 * f.number(which, minimum=0.0)
    elif which == "viscous_nms":
        out["viscous"] = f.number(which, minimum=0.0)
    which = f.one_of("coulomb_motor_nm", "coulomb_nm")
    if which is not None:
        pos, neg = f.vector(which, 2)
        if pos < 0 or neg > 0:
            f.fail(f.key(which), f"must be [positive-velocity >= 0, negative-velocity <= 0], got {[pos, neg]}")
        scale = abs(G) if which == "coulomb_motor_nm" else 1.0
        out["coulomb_pos"], out["coulomb_neg"] = scale * pos, scale * neg
    which = f.one_of("limits_deg", "limits_rad", "limits_m")
    if which is not None:
        lo, hi = f.vector(which, 2)
        if lo > hi:
            f.fail(f.key(which), f"lower must be <= upper, got {[lo, hi]}")
        k = math.pi / 180 if which == "limits_deg" else 1.0
        out["lower"], out["upper"] = lo * k, hi * k
    which = f.one_of("velocity_limit_deg_s", "velocity_limit_rad_s", "velocity_limit_m_s")
    if which is not None:
        k = math.pi / 180 if which == "velocity_limit_deg_s" else 1.0
        out["velocity_limit"] = f.number(which, positive=True) * k
    if f.has("torque_limit_nm"):
        out["torque_limit"] = f.number("torque_limit_nm", positive=True)
    else:
        f.raw("torque_limit_nm")
    return out
