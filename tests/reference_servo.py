"""An independent closed-loop reference: Pinocchio's plant, scipy's adaptive DOP853 between
servo ticks, and the servo law written from its description (not motorcap's kernel).

PD + model feedforward at the reference: ``τ = rnea_model(q_d, q̇_d, q̈_d) + F_model(q̇_d) +
Kp (q_d − q) + Kv (q̇_d − q̇)``, clipped to the torque limits and held over the tick; the plant
is ``M(q) q̈ = τ − h − g − B q̇ − Tc tanh(q̇ / v_eps)`` of the actual robot (masses and
inertias × (1 + δ)); the start is the servo's static equilibrium at the first reference point.
The error is read where the reference passes G.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from tests.conftest import pin_puma, puma_table


def puma_models(delta: float, armature: np.ndarray | None = None):
    """(model, actual) Pinocchio PUMA models, the actual one with masses and inertias × (1 + δ);
    ``armature`` (n,) in place of the PUMA's rotor inertias."""
    import pinocchio as pin

    model, _ = pin_puma()
    actual, _ = pin_puma()
    if armature is not None:
        model.armature = actual.armature = np.asarray(armature, dtype=float)
    for i in range(1, actual.njoints):
        I = actual.inertias[i]
        actual.inertias[i] = pin.Inertia(I.mass * (1 + delta), I.lever, I.inertia * (1 + delta))
    return model, actual


def puma_friction():
    """Joint-side (B, Tc+, Tc−), (n,) each, from the raw table."""
    rows = puma_table()["joints"]
    G = np.array([r["gear_ratio"] for r in rows])
    B = G**2 * np.array([r["viscous_motor_nms"] for r in rows])
    tc = np.array([r["coulomb_motor_nm"] for r in rows])
    return B, np.abs(G) * tc[:, 0], np.abs(G) * tc[:, 1]


def trapezoid(t: float, accel: float, rho: float, t_acc: float, t_dec: float) -> tuple[float, float, float]:
    """Path position, speed and acceleration (s runs 0 → 1 + 2 margin), phases by time."""
    if t < t_acc * (1 - 1e-12):
        return 0.5 * accel * t * t, accel * t, accel
    s_acc = 0.5 * accel * t_acc**2
    if t < t_dec * (1 - 1e-12):
        return s_acc + rho * (t - t_acc), rho, 0.0
    tau = t - t_dec
    return s_acc + rho * (t_dec - t_acc) + rho * tau - 0.5 * accel * tau * tau, rho - accel * tau, -accel


def run_trial(delta: float, q_pre: np.ndarray, theta: np.ndarray, t_mt: float, kp: np.ndarray, kv: np.ndarray,
              tau_limit: np.ndarray, *, margin: float = 0.3, rate: float = 1000.0, v_eps: float = 1e-4,
              friction: bool = True, rtol: float = 1e-10, viscous: np.ndarray | None = None,
              armature: np.ndarray | None = None, method: str = "DOP853") -> np.ndarray:
    """The actual robot's joint positions (n,) when the reference passes G; ``viscous`` and
    ``armature`` (n,) in place of the PUMA's viscous friction and rotor inertias, ``method``
    scipy's integrator between ticks (``"Radau"``, implicit, for a stiff plant)."""
    import pinocchio as pin

    model, actual = puma_models(delta, armature)
    dm, da = model.createData(), actual.createData()
    B, cpos, cneg = puma_friction() if friction else (np.zeros(6), np.zeros(6), np.zeros(6))
    B = B if viscous is None else np.asarray(viscous, dtype=float)
    rho = 1.0 / t_mt
    accel = rho**2 / (2 * margin)
    t_acc = rho / accel
    t_read = t_acc + (1.0 + margin - 0.5 * accel * t_acc**2) / rho

    q = q_pre.copy()  # static equilibrium: Kp (q_pre - q) = g_actual(q) - g_model(q_pre)
    g_ref = pin.computeGeneralizedGravity(model, dm, q_pre).copy()
    for _ in range(100):
        q_new = q_pre - (pin.computeGeneralizedGravity(actual, da, q) - g_ref) / kp
        if np.max(np.abs(q_new - q)) < 1e-16:
            break
        q = q_new
    x = np.r_[q, np.zeros(6)]

    def rhs(_t: float, y: np.ndarray, tau: np.ndarray) -> np.ndarray:
        qq, vv = y[:6], y[6:]
        f = B * vv + np.where(vv > 0, cpos, -cneg) * np.tanh(vv / v_eps)
        return np.r_[vv, pin.aba(actual, da, qq, vv, tau - f)]

    period = 1.0 / rate
    k = 0
    while True:
        t0 = k * period
        s, sd, sdd = trapezoid(t0, accel, rho, t_acc, t_read)
        qd_r, qdd_r = sd * theta, sdd * theta
        q_r = q_pre + s * theta
        ff = pin.rnea(model, dm, q_r, qd_r, qdd_r) + B * qd_r + np.where(qd_r > 0, cpos, np.where(qd_r < 0, cneg, 0))
        tau = np.clip(ff + kp * (q_r - x[:6]) + kv * (qd_r - x[6:]), -tau_limit, tau_limit)
        t1 = t0 + period
        sol = solve_ivp(rhs, (t0, t1), x, method=method, rtol=rtol, atol=1e-14, args=(tau,),
                        dense_output=t0 <= t_read <= t1)
        if t0 <= t_read <= t1:
            return np.asarray(sol.sol(t_read)[:6])
        x = sol.y[:, -1]
        k += 1
