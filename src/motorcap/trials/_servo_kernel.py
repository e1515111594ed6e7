"""Numba kernel of the closed-loop experiment: many trials, each its own servo loop.

Each trial drives the *actual* robot along a joint-interpolated trapezoid with a
digital controller that only knows the *model*:

* the reference ``q_d(t) = q_pre + s(t) θ_diff`` with path speed ``ṡ`` rising at ``accel``
  to ``ρ`` (cruise), falling at ``-accel`` after ``t_dec``;
* every servo tick (period ``T``) the controller measures the position (optional
  quantisation and seeded noise; velocity then by backward difference), computes the
  torque, clips it to the torque limits and holds it (zero-order hold);
* the actual robot integrates ``M(q) qdd = τ - h - g - F(qd)`` with ``substeps`` RK4
  steps per tick (ABA); Coulomb friction is ``tanh(qd / v_eps)``-smoothed through zero,
  its stiff slope near rest taken implicitly (see ``_fd``).

Trials run in parallel (``prange``); noise comes from a counter-based hash of
(seed, trial, tick, joint), so results never depend on the thread schedule.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from motorcap.dynamics._kernels import _aba_one, _rnea_one, rnea_scratch

_FAST = {"contract"}
# separate (not inlined) compiled copies keep the servo kernel's compile time reasonable
_rnea = njit(fastmath=_FAST, cache=True)(_rnea_one.py_func)


@njit(fastmath=_FAST, cache=True, inline="always")
def _splitmix(x):
    x = (x + np.uint64(0x9E3779B97F4A7C15)) & np.uint64(0xFFFFFFFFFFFFFFFF)
    z = x
    z = ((z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)) & np.uint64(0xFFFFFFFFFFFFFFFF)
    z = ((z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)) & np.uint64(0xFFFFFFFFFFFFFFFF)
    return z ^ (z >> np.uint64(31))


@njit(fastmath=_FAST, cache=True)
def _gauss(seed, trial, tick, joint):
    """A standard normal number fixed by its four integer coordinates (Box-Muller)."""
    key = _splitmix(np.uint64(seed) * np.uint64(1000003) + np.uint64(trial))
    key = _splitmix(key ^ (np.uint64(tick) * np.uint64(0x632BE59BD9B4E019)))
    a = _splitmix(key ^ np.uint64(2 * joint + 1))
    b = _splitmix(a)
    u1 = ((a >> np.uint64(11)) + np.uint64(1)) * (1.0 / 9007199254740993.0)
    u2 = (b >> np.uint64(11)) * (1.0 / 9007199254740992.0)
    return np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)


@njit(fastmath=_FAST, cache=True, inline="always")
def _reference(t, accel, rho, t_acc, t_dec):
    """Path position, speed and acceleration of the trapezoid at time t."""
    if t < t_acc:
        return 0.5 * accel * t * t, accel * t, accel
    s_acc = 0.5 * accel * t_acc * t_acc
    if t < t_dec:
        return s_acc + rho * (t - t_acc), rho, 0.0
    tau = t - t_dec
    s_dec = s_acc + rho * (t_dec - t_acc)
    if tau < rho / accel:
        return s_dec + rho * tau - 0.5 * accel * tau * tau, rho - accel * tau, -accel
    return s_dec + 0.5 * rho * rho / accel, 0.0, 0.0


@njit(fastmath=_FAST, cache=True, inline="always")
def _fd(a_kind, a_R, a_p, a_axis, a_mass, a_com, a_inertia, a_arm, a_visc, a_cpos, a_cneg, v_eps, a0, q, qd, tau,
        out, s, h):
    """Actual robot's accelerations (ABA) with smoothed Coulomb friction; ``s`` is a scratch tuple.

    Coulomb friction ``F_c tanh(qd / v_eps)`` is stiff near rest; its slope is taken
    implicitly over the step ``h`` (``h ∂F/∂qd`` joins the joint's inertia, as implicit
    damping does), which keeps small ``v_eps`` stable and vanishes once ``|qd| >> v_eps``.
    """
    E, r, v, c, A, Bm, C, pA, U, D, u, a, W, pa, net, arm = s
    n = q.shape[0]
    for i in range(n):
        x = qd[i] / v_eps[i]
        fc = a_cpos[i] if x > 0 else -a_cneg[i]
        if x > 20.0 or x < -20.0:  # tanh(±20) is ±1 to round-off
            sm = 1.0 if x > 0 else -1.0
            arm[i] = a_arm[i]
        else:
            sm = np.tanh(x)
            arm[i] = a_arm[i] + h * fc * (1.0 - sm * sm) / v_eps[i]
        net[i] = tau[i] - a_visc[i] * qd[i] - fc * sm
    return _aba_one(a_kind, a_R, a_p, a_axis, a_mass, a_com, a_inertia, a0, arm, q, qd, net, out,
                    E, r, v, c, A, Bm, C, pA, U, D, u, a, W, pa)


@njit(fastmath=_FAST, cache=True, parallel=True)
def simulate_batch(a_kind, a_R, a_p, a_axis, a_mass, a_com, a_inertia, a_arm, a_visc, a_cpos, a_cneg, a_a0,
                   base_R, base_p,
                   m_kind, m_R, m_p, m_axis, m_mass, m_com, m_inertia, m_arm, m_visc, m_cpos, m_cneg, m_a0,
                   m_base_R, m_base_p,
                   ctrl_kind, kp, kv, tau_lim, vel_lim, v_eps, quant, noise, seed, period, substeps,
                   q_pre, theta_diff, rho, accel, t_read, t_stop, q_start, qd_start,
                   out_q, out_qd, out_qref, out_qdref, out_edot, out_sat, out_steps, out_vel, out_tau_ratio,
                   out_fail, traj, traj_every):
    """Run every trial until ``t_stop`` and read the state at ``t_read`` (interpolated).

    Per trial ``b``: ``q_pre, theta_diff`` (B, n) define the reference; ``q_start, qd_start``
    (B, n) the actual robot's initial state; ``rho, accel, t_read, t_stop`` (B,).
    The reference's cruise starts at ``rho / accel`` and ends at ``t_read`` (G).
    Outputs (B, n): actual ``q`` and ``qd`` and reference at ``t_read``, the joint
    error rate; (B,): saturated ticks, ticks run, velocity-limit breach (0/1); (B, 2): peak
    |τ|/limit commanded and applied (after clipping); (B,): failure (1 = non-positive-definite mass matrix or non-finite state).
    ``traj`` (B, k, 2n) receives ``q, qd`` after every ``traj_every``-th tick if k > 0.
    """
    B = q_pre.shape[0]
    n = q_pre.shape[1]
    for b in prange(B):
        R, p, w, dw, acc, F, N = rnea_scratch(n)
        s = (np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 6)), np.empty((n, 6)), np.empty((n, 3, 3)),
             np.empty((n, 3, 3)), np.empty((n, 3, 3)), np.empty((n, 6)), np.empty((n, 6)), np.empty(n), np.empty(n),
             np.empty((n, 6)), np.empty((7, 3, 3)), np.empty(6), np.empty(n), np.empty(n))
        q = q_start[b].copy()
        qd = qd_start[b].copy()
        q_prev_meas = q.copy()
        qm = np.empty(n)
        qdm = np.empty(n)
        qr = np.empty(n)
        qdr = np.empty(n)
        qddr = np.empty(n)
        tau = np.empty(n)
        u = np.empty(n)
        no_friction = np.zeros(n)
        rk_q = np.empty((4, n))  # RK4 stage derivatives of q and qd
        rk_v = np.empty((4, n))
        qt = np.empty(n)
        vt = np.empty(n)
        q0 = np.empty(n)
        v0 = np.empty(n)
        t_acc = rho[b] / accel[b]
        t_dec = t_read[b]
        h = period / substeps
        n_ticks = int(np.ceil(t_stop[b] / period - 1e-9))
        sat = 0
        velx = 0
        peak = 0.0
        applied_peak = 0.0
        fail = 0
        read = False
        for k in range(n_ticks):
            t = k * period
            # --- measure
            for i in range(n):
                x = q[i]
                if noise[i] > 0.0:
                    x += noise[i] * _gauss(seed, b, k, i)
                if quant[i] > 0.0:
                    x = np.round(x / quant[i]) * quant[i]
                qm[i] = x
            exact = True
            for i in range(n):
                if noise[i] > 0.0 or quant[i] > 0.0:
                    exact = False
            for i in range(n):
                if exact:
                    qdm[i] = qd[i]
                elif k == 0:
                    qdm[i] = 0.0
                else:
                    qdm[i] = (qm[i] - q_prev_meas[i]) / period
                q_prev_meas[i] = qm[i]
            # --- reference and control law
            sp, sv, sa = _reference(t, accel[b], rho[b], t_acc, t_dec)
            for i in range(n):
                qr[i] = q_pre[b, i] + sp * theta_diff[b, i]
                qdr[i] = sv * theta_diff[b, i]
                qddr[i] = sa * theta_diff[b, i]
            if ctrl_kind == 0:  # PD + model feedforward
                _rnea(m_kind, m_R, m_p, m_axis, m_mass, m_com, m_inertia, m_a0, m_arm, m_visc, m_cpos, m_cneg,
                      qr, qdr, qddr, tau, R, p, w, dw, acc, F, N)
                for i in range(n):
                    tau[i] += kp[i] * (qr[i] - qm[i]) + kv[i] * (qdr[i] - qdm[i])
            elif ctrl_kind == 1:  # computed torque on the measured state
                for i in range(n):
                    u[i] = qddr[i] + kv[i] * (qdr[i] - qdm[i]) + kp[i] * (qr[i] - qm[i])
                _rnea(m_kind, m_R, m_p, m_axis, m_mass, m_com, m_inertia, m_a0, m_arm, no_friction, no_friction,
                      no_friction, qm, qdm, u, tau, R, p, w, dw, acc, F, N)
                # friction is compensated at the reference velocity (the sign of a measured velocity
                # near rest is noise: compensating it would push stationary joints into a drift)
                for i in range(n):
                    tau[i] += m_visc[i] * qdr[i]
                    if qdr[i] > 0.0:
                        tau[i] += m_cpos[i]
                    elif qdr[i] < 0.0:
                        tau[i] += m_cneg[i]
            else:  # passive: no torque
                for i in range(n):
                    tau[i] = 0.0
            clipped = False
            for i in range(n):
                r = abs(tau[i]) / tau_lim[i]
                if r > peak:
                    peak = r
                if tau[i] > tau_lim[i]:
                    tau[i] = tau_lim[i]
                    clipped = True
                elif tau[i] < -tau_lim[i]:
                    tau[i] = -tau_lim[i]
                    clipped = True
                r = abs(tau[i]) / tau_lim[i]
                if r > applied_peak:
                    applied_peak = r
            if clipped:
                sat += 1
            # --- integrate the actual robot over the tick (RK4, torque held)
            for i in range(n):
                q0[i] = q[i]
                v0[i] = qd[i]
            for _ in range(substeps):
                ok = True
                for st in range(4):  # the four RK4 stages share one (inlined) call site
                    cst = 0.0 if st == 0 else (0.5 * h if st < 3 else h)
                    for i in range(n):
                        qt[i] = q[i] + cst * rk_q[st - 1, i] if st > 0 else q[i]
                        vt[i] = qd[i] + cst * rk_v[st - 1, i] if st > 0 else qd[i]
                        rk_q[st, i] = vt[i]
                    ok &= _fd(a_kind, a_R, a_p, a_axis, a_mass, a_com, a_inertia, a_arm, a_visc, a_cpos, a_cneg,
                              v_eps, a_a0, qt, vt, tau, rk_v[st], s, h)
                for i in range(n):
                    q[i] += h / 6.0 * (rk_q[0, i] + 2.0 * rk_q[1, i] + 2.0 * rk_q[2, i] + rk_q[3, i])
                    qd[i] += h / 6.0 * (rk_v[0, i] + 2.0 * rk_v[1, i] + 2.0 * rk_v[2, i] + rk_v[3, i])
                if not ok:
                    fail = 1
            for i in range(n):
                if not np.isfinite(q[i]) or not np.isfinite(qd[i]):
                    fail = 1
                if abs(qd[i]) > vel_lim[i]:
                    velx = 1
            if fail:
                break
            if traj.shape[1] > 0 and k % traj_every == 0 and k // traj_every < traj.shape[1]:
                for i in range(n):
                    traj[b, k // traj_every, i] = q[i]
                    traj[b, k // traj_every, n + i] = qd[i]
            # --- read at t_read: cubic Hermite between the tick's ends
            t1 = t + period
            if not read and t1 >= t_read[b]:
                th = (t_read[b] - t) / period
                h00 = 2 * th**3 - 3 * th**2 + 1
                h10 = th**3 - 2 * th**2 + th
                h01 = -2 * th**3 + 3 * th**2
                h11 = th**3 - th**2
                d00 = (6 * th**2 - 6 * th) / period
                d10 = 3 * th**2 - 4 * th + 1
                d01 = (-6 * th**2 + 6 * th) / period
                d11 = 3 * th**2 - 2 * th
                spr, svr, _ = _reference(t_read[b], accel[b], rho[b], t_acc, t_dec)
                for i in range(n):
                    out_q[b, i] = h00 * q0[i] + h10 * period * v0[i] + h01 * q[i] + h11 * period * qd[i]
                    out_qd[b, i] = d00 * q0[i] + d10 * v0[i] + d01 * q[i] + d11 * qd[i]
                    out_qref[b, i] = q_pre[b, i] + spr * theta_diff[b, i]
                    out_qdref[b, i] = svr * theta_diff[b, i]
                    out_edot[b, i] = out_qdref[b, i] - out_qd[b, i]
                read = True
        out_sat[b] = sat
        out_steps[b] = n_ticks
        out_vel[b] = velx
        out_tau_ratio[b, 0] = peak
        out_tau_ratio[b, 1] = applied_peak
        out_fail[b] = fail
