"""Torque and velocity limits along a reaching motion: how fast the robot may move at all.
"""

from __future__ import annotations

import numpy as np

from motorcap.exceptions import InvalidParameterError
from motorcap.robots.model import Robot
from motorcap.task import ReachingTask


def trapezoid_states(task: ReachingTask, k: int, rho: np.ndarray, samples: int = 16) -> tuple[np.ndarray, ...]:
    """Joint states (len(rho), 2 samples + 1, n) along the default trapezoid of distance ``k``
    at path speeds ``rho`` (1/s): ``samples`` through the acceleration (its end with the full
    acceleration), the cruise at G, ``samples`` through the deceleration (ending at rest).

    Sampled by phase fraction, not by time (unlike the servo's reference, where a time on a
    boundary belongs to the phase that starts there): the worst torque at a boundary is on its
    accelerating side, and rest must be exactly zero speed (no Coulomb sign from round-off)."""
    m = task.margin
    if m <= 0:
        raise InvalidParameterError("margin", m, "the trapezoid needs a margin > 0 to accelerate in")
    rho = np.atleast_1d(np.asarray(rho, dtype=np.float64))[:, None]
    a = rho**2 / (2 * m)  # the gentlest acceleration reaching cruise at S (as the closed loop)
    f = np.linspace(0.0, 1.0, samples)[None, :]  # fraction of the phase's duration
    # written in f so that rest is exactly zero velocity (no Coulomb sign from round-off)
    shape = (rho.size, samples)
    s_acc, sd_acc, sdd_acc = np.broadcast_to(m * f**2, shape), rho * f, np.broadcast_to(a, shape)
    s_dec = np.broadcast_to(1 + m + m * (2 * f - f**2), shape)
    sd_dec, sdd_dec = rho * (1 - f), -np.broadcast_to(a, shape)
    rho = rho[:, 0]
    s = np.concatenate([s_acc, np.full((rho.size, 1), 1 + m), s_dec], axis=1)
    sd = np.concatenate([sd_acc, rho[:, None], sd_dec], axis=1)
    sdd = np.concatenate([sdd_acc, np.zeros((rho.size, 1)), sdd_dec], axis=1)
    th = task.theta_diff[k]
    return (task.q_pre[k] + s[..., None] * th, sd[..., None] * th, sdd[..., None] * th)


def limit_check(actual: Robot, task: ReachingTask, k: int, rho: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """Largest |τ|/τ_limit and |qd|/qd_limit over the motion of distance ``k`` at each ρ,
    and the binding limit named ('' where within limits)."""
    q, qd, qdd = trapezoid_states(task, k, rho)
    tau = actual.inverse_dynamics(q, qd, qdd)
    tr = np.abs(tau) / actual.torque_limits
    vr = np.abs(qd) / actual.velocity_limits
    worst_t, worst_v = tr.max(axis=1), vr.max(axis=1)  # (len(rho), n)
    names = []
    ratio = np.maximum(worst_t.max(axis=-1), worst_v.max(axis=-1))
    for i in range(ratio.size):
        if worst_v[i].max() > 1:
            j = int(np.argmax(worst_v[i]))
            names.append(f"velocity of {actual.joint_names[j]} ({worst_v[i, j] * actual.velocity_limits[j]:.3g} "
                         f"> {actual.velocity_limits[j]:.3g} rad/s)")
        elif worst_t[i].max() > 1:
            j = int(np.argmax(worst_t[i]))
            names.append(f"torque of {actual.joint_names[j]} ({worst_t[i, j] * actual.torque_limits[j]:.3g} "
                         f"> {actual.torque_limits[j]:.3g} N·m)")
        else:
            names.append("")
    return ratio, names
