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
  its stiff slope near rest taken implicitly (see ``_friction``).

Trials run in groups of ``LANES`` (``L``) in lock step: the dynamics of a group's states are
one call of the robot's generated lane kernels (:mod:`motorcap.dynamics.lanes`), passed
in as C function pointers so this loop compiles once for every robot.  Groups run in
parallel (``prange``); noise comes from a counter-based hash of (seed, trial, tick,
joint), so results never depend on the grouping or the thread schedule.  Per-lane
state is stored joint-major, ``x[i, lane]``.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

_FAST = {"contract"}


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
    """Path position, speed and acceleration of the trapezoid at time t.

    A time on a phase boundary to round-off (1e-12 relative) belongs to the phase that starts
    there: the servo tick at the end of acceleration holds the cruise feedforward (acceleration
    0) over the tick that follows, which is the reference's own over that whole tick.
    """
    if t < t_acc * (1.0 - 1e-12):
        return 0.5 * accel * t * t, accel * t, accel
    s_acc = 0.5 * accel * t_acc * t_acc
    if t < t_dec * (1.0 - 1e-12):
        return s_acc + rho * (t - t_acc), rho, 0.0
    tau = t - t_dec
    s_dec = s_acc + rho * (t_dec - t_acc)
    if tau < rho / accel:
        return s_dec + rho * tau - 0.5 * accel * tau * tau, rho - accel * tau, -accel
    return s_dec + 0.5 * rho * rho / accel, 0.0, 0.0


@njit(fastmath=_FAST, cache=True, inline="always")
def _friction(visc, cpos, cneg, v_eps, v, h):
    """Smoothed friction force at velocity ``v`` and its implicit inertia ``h ∂F/∂v``.

    Coulomb friction ``F_c tanh(v / v_eps)`` is stiff near rest; adding ``h ∂F/∂v`` to the
    joint's inertia (as implicit damping does) keeps small ``v_eps`` stable and vanishes
    once ``|v| >> v_eps``.
    """
    x = v / v_eps
    fc = cpos if x > 0 else -cneg
    if x > 20.0 or x < -20.0:  # tanh(±20) is ±1 to round-off
        return visc * v + (fc if x > 0 else -fc), 0.0
    sm = np.tanh(x)
    return visc * v + fc * sm, h * fc * (1.0 - sm * sm) / v_eps


@njit(fastmath=_FAST, cache=True, parallel=True)
def simulate_batch(aba, aba_P, a_arm, a_visc, a_cpos, a_cneg, tau_lim, vel_lim, group_robot, a_mdiag,
                   rnea, rnea_P, m_visc, m_cpos, m_cneg,
                   ctrl_kind, kp, kv, v_eps, quant, noise, seed, period, substeps, stiff_ratio, max_substeps,
                   trial_id, q_pre, theta_diff, rho, accel, t_read, t_stop, q_start, qd_start,
                   out_q, out_qd, out_qref, out_qdref, out_edot, out_sat, out_steps, out_vel, out_tau_ratio,
                   out_fail, traj, traj_every, L):
    """Run every trial until ``t_stop`` and read the state at ``t_read`` (interpolated).

    ``aba, rnea`` are the lane kernels of the actual robots and of the model (C function
    pointers, :class:`motorcap.dynamics.lanes.Kernel`).  There are R actual robots of
    one structure: ``aba_P`` (R, p) their parameter vectors, ``a_*`` (R, n) their armature,
    friction, torque and velocity limits; group ``g`` (trials ``g L .. g L + L - 1``, B a
    multiple of ``L``, the kernels' lane count) drives robot ``group_robot[g]``.  ``rnea_P`` (p,) and ``m_*`` (n,)
    are the model's parameters and friction.  Per trial ``b``:
    ``trial_id`` (B,) the noise key; ``q_pre, theta_diff`` (B, n) define the reference;
    ``q_start, qd_start`` (B, n) the actual robot's initial state; ``rho, accel, t_read,
    t_stop`` (B,).  The reference's cruise starts at ``rho / accel`` and ends at ``t_read`` (G).
    Outputs (B, n): actual ``q`` and ``qd`` and reference at ``t_read``, the joint error
    rate; (B,): saturated ticks, ticks run, velocity-limit breach (0/1); (B, 2): peak
    |τ|/limit commanded and applied (after clipping); (B,): failure (1 = non-positive
    articulated inertia or non-finite state; the trial stops there).
    ``traj`` (B, k, 2n) receives ``q, qd`` after every ``traj_every``-th tick if k > 0.
    """
    B, n = q_pre.shape
    na = 4 * n  # rows of the ABA inputs: q, qd, τ_net, armature; then qdd, min D
    nr = 3 * n  # rows of the RNEA inputs: q, qd, qdd; then τ
    exact = True
    for i in range(n):
        if noise[i] > 0.0 or quant[i] > 0.0:
            exact = False
    for grp in prange(B // L):
        g0 = grp * L
        rob = group_robot[grp]
        Pa = aba_P[rob]
        Wa = np.zeros((5 * n + 1, L))
        Wr = np.zeros((4 * n, L))
        q = np.empty((n, L))
        qd = np.empty((n, L))
        q0 = np.empty((n, L))
        v0 = np.empty((n, L))
        qm = np.empty((n, L))
        qm_prev = np.empty((n, L))
        qdm = np.empty((n, L))
        qr = np.empty((n, L))
        qdr = np.empty((n, L))
        tau = np.empty((n, L))
        rk_q = np.empty((4, n, L))  # RK4 stage derivatives of q and qd
        rk_v = np.empty((4, n, L))
        t_acc = np.empty(L)
        nsub = np.empty(L, dtype=np.int64)
        hl = np.empty(L)
        acc_last = np.zeros((n, L))  # each lane's last acceleration (rad/s²), for the substep rule
        ticks = np.empty(L, dtype=np.int64)
        live = np.ones(L, dtype=np.bool_)
        read = np.zeros(L, dtype=np.bool_)
        sat = np.zeros(L, dtype=np.int64)
        velx = np.zeros(L, dtype=np.int64)
        fail = np.zeros(L, dtype=np.int64)
        peak = np.zeros(L)
        applied = np.zeros(L)
        most = 0
        for l in range(L):
            b = g0 + l
            t_acc[l] = rho[b] / accel[b]
            ticks[l] = int(np.ceil(t_stop[b] / period - 1e-9))
            most = max(most, ticks[l])
            for i in range(n):
                q[i, l] = q_start[b, i]
                qd[i, l] = qd_start[b, i]
                qm_prev[i, l] = q_start[b, i]
        for k in range(most):
            t = k * period
            for l in range(L):
                live[l] = live[l] and k < ticks[l]
            # --- measure, reference and the controller's inputs
            for l in range(L):
                b = g0 + l
                for i in range(n):
                    x = q[i, l]
                    if noise[i] > 0.0:
                        x += noise[i] * _gauss(seed, trial_id[b], k, i)
                    if quant[i] > 0.0:
                        x = np.round(x / quant[i]) * quant[i]
                    qm[i, l] = x
                    if exact:
                        qdm[i, l] = qd[i, l]
                    elif k == 0:
                        qdm[i, l] = 0.0
                    else:
                        qdm[i, l] = (x - qm_prev[i, l]) / period
                    qm_prev[i, l] = x
                sp, sv, sa = _reference(t, accel[b], rho[b], t_acc[l], t_read[b])
                for i in range(n):
                    qr[i, l] = q_pre[b, i] + sp * theta_diff[b, i]
                    qdr[i, l] = sv * theta_diff[b, i]
                    if ctrl_kind == 0:  # PD + model feedforward at the reference
                        Wr[i, l] = qr[i, l]
                        Wr[n + i, l] = qdr[i, l]
                        Wr[2 * n + i, l] = sa * theta_diff[b, i]
                    else:  # computed torque on the measured state
                        Wr[i, l] = qm[i, l]
                        Wr[n + i, l] = qdm[i, l]
                        Wr[2 * n + i, l] = (sa * theta_diff[b, i] + kv[i] * (qdr[i, l] - qdm[i, l])
                                            + kp[i] * (qr[i, l] - qm[i, l]))
            if ctrl_kind != 2:
                rnea(rnea_P.ctypes, Wr.ctypes)
            # --- torque: model friction at the reference velocity (the sign of a measured
            # velocity near rest is noise: compensating it makes stationary joints drift)
            for l in range(L):
                clipped = False
                for i in range(n):
                    if ctrl_kind == 2:
                        x = 0.0
                    else:
                        v = qdr[i, l]
                        x = Wr[nr + i, l] + m_visc[i] * v
                        if v > 0.0:
                            x += m_cpos[i]
                        elif v < 0.0:
                            x += m_cneg[i]
                        if ctrl_kind == 0:
                            x += kp[i] * (qr[i, l] - qm[i, l]) + kv[i] * (v - qdm[i, l])
                    r = abs(x) / tau_lim[rob, i]
                    if r > peak[l] and live[l]:
                        peak[l] = r
                    if x > tau_lim[rob, i]:
                        x = tau_lim[rob, i]
                        clipped = True
                    elif x < -tau_lim[rob, i]:
                        x = -tau_lim[rob, i]
                        clipped = True
                    r = abs(x) / tau_lim[rob, i]
                    if r > applied[l] and live[l]:
                        applied[l] = r
                    tau[i, l] = x
                if clipped and live[l]:
                    sat[l] += 1
            # --- integrate the actual robot over the tick (RK4, torque held)
            for i in range(n):
                for l in range(L):
                    q0[i, l] = q[i, l]
                    v0[i, l] = qd[i, l]
            # substeps: at least ``substeps``; more while a moving joint is in (or crosses, at its
            # last acceleration) the stiff band of its Coulomb friction, so that the implicit
            # friction inertia h ∂F/∂v stays below ``stiff_ratio`` of the joint's inertia
            nmax = substeps
            for l in range(L):
                nsub[l] = substeps
                if not live[l]:
                    continue
                b = g0 + l
                for i in range(n):
                    if theta_diff[b, i] == 0.0:
                        continue  # a stationary joint rests in the band: its creep is quasi-static
                    fc = max(a_cpos[rob, i], -a_cneg[rob, i])
                    if fc == 0.0:
                        continue
                    slow = abs(qd[i, l]) - abs(acc_last[i, l]) * period
                    if slow < 20.0 * v_eps[i]:
                        need = int(np.ceil(period * fc / (v_eps[i] * a_mdiag[rob, i] * stiff_ratio)))
                        nsub[l] = max(nsub[l], min(need, max_substeps))
                hl[l] = period / nsub[l]
                nmax = max(nmax, nsub[l])
            # each lane takes its own nsub[l] steps (so a trial never depends on its lane
            # neighbours); a lane done early is held while the others finish
            for sstep in range(nmax):
                for st in range(4):
                    for i in range(n):
                        for l in range(L):
                            active = sstep < nsub[l]
                            cst = 0.0 if (st == 0 or not active) else (0.5 * hl[l] if st < 3 else hl[l])
                            if cst == 0.0:
                                qt = q[i, l]
                                vt = qd[i, l]
                            else:
                                qt = q[i, l] + cst * rk_q[st - 1, i, l]
                                vt = qd[i, l] + cst * rk_v[st - 1, i, l]
                            rk_q[st, i, l] = vt
                            f, stiff = _friction(a_visc[rob, i], a_cpos[rob, i], a_cneg[rob, i], v_eps[i], vt,
                                                 hl[l])
                            Wa[i, l] = qt
                            Wa[n + i, l] = vt
                            Wa[2 * n + i, l] = tau[i, l] - f
                            Wa[3 * n + i, l] = a_arm[rob, i] + stiff
                    aba(Pa.ctypes, Wa.ctypes)
                    for l in range(L):
                        if not Wa[5 * n, l] > 0.0 and live[l]:
                            fail[l] = 1
                    for i in range(n):
                        for l in range(L):
                            rk_v[st, i, l] = Wa[na + i, l]
                for i in range(n):
                    for l in range(L):
                        if sstep < nsub[l]:
                            acc_last[i, l] = rk_v[0, i, l]
                            q[i, l] += hl[l] / 6.0 * (rk_q[0, i, l] + 2.0 * rk_q[1, i, l] + 2.0 * rk_q[2, i, l]
                                                      + rk_q[3, i, l])
                            qd[i, l] += hl[l] / 6.0 * (rk_v[0, i, l] + 2.0 * rk_v[1, i, l] + 2.0 * rk_v[2, i, l]
                                                       + rk_v[3, i, l])
            # --- checks, recording, and the reading at t_read (cubic Hermite over the tick)
            t1 = t + period
            for l in range(L):
                if not live[l]:
                    continue
                b = g0 + l
                for i in range(n):
                    if not np.isfinite(q[i, l]) or not np.isfinite(qd[i, l]):
                        fail[l] = 1
                    if abs(qd[i, l]) > vel_lim[rob, i]:
                        velx[l] = 1
                if fail[l]:
                    live[l] = False
                    continue
                if traj.shape[1] > 0 and k % traj_every == 0 and k // traj_every < traj.shape[1]:
                    for i in range(n):
                        traj[b, k // traj_every, i] = q[i, l]
                        traj[b, k // traj_every, n + i] = qd[i, l]
                if not read[l] and t1 >= t_read[b]:
                    th = (t_read[b] - t) / period
                    h00 = 2 * th**3 - 3 * th**2 + 1
                    h10 = th**3 - 2 * th**2 + th
                    h01 = -2 * th**3 + 3 * th**2
                    h11 = th**3 - th**2
                    d00 = (6 * th**2 - 6 * th) / period
                    d10 = 3 * th**2 - 4 * th + 1
                    d01 = (-6 * th**2 + 6 * th) / period
                    d11 = 3 * th**2 - 2 * th
                    spr, svr, _ = _reference(t_read[b], accel[b], rho[b], t_acc[l], t_read[b])
                    for i in range(n):
                        out_q[b, i] = h00 * q0[i, l] + h10 * period * v0[i, l] + h01 * q[i, l] + h11 * period * qd[i, l]
                        out_qd[b, i] = d00 * q0[i, l] + d10 * v0[i, l] + d01 * q[i, l] + d11 * qd[i, l]
                        out_qref[b, i] = q_pre[b, i] + spr * theta_diff[b, i]
                        out_qdref[b, i] = svr * theta_diff[b, i]
                        out_edot[b, i] = out_qdref[b, i] - out_qd[b, i]
                    read[l] = True
        for l in range(L):
            b = g0 + l
            out_sat[b] = sat[l]
            out_steps[b] = ticks[l]
            out_vel[b] = velx[l]
            out_tau_ratio[b, 0] = peak[l]
            out_tau_ratio[b, 1] = applied[l]
            out_fail[b] = fail[l]
