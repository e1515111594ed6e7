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
  its stiff slope near rest taken implicitly, by an L-stable Rosenbrock step in the band
  (see ``_friction`` and ``_integrate``).

Trials run in groups of ``LANES`` (``L``) in lock step: the dynamics of a group's states are
one call of the robot's generated lane kernels (:mod:`motorcap.dynamics.lanes`), passed
in as C function pointers so this loop compiles once for every robot.  Groups run in
parallel (handed to threads as they free up, :func:`run_groups`); noise comes from a counter-based hash of (seed, trial, tick,
joint), so results never depend on the grouping or the thread schedule.  Per-lane
state is stored joint-major, ``x[i, lane]``.
"""

from __future__ import annotations

from typing import NamedTuple

import llvmlite.binding as llvm
import numpy as np
from llvmlite import ir
from numba import carray, njit, types

from motorcap.dynamics._intrinsics import allocate, call_kernel, double_of_bits, doubles, flags, ints, release
from motorcap.dynamics.native import target_machine
from motorcap.exceptions import MotorcapError
from motorcap.trials.servo_words import (
    FLOAT,
    FLOATS,
    INT,
    INTS,
    LAYOUT,
    NO_MEMORY,
    RAISED,
    Model,
    Plant,
    Results,
    Servo,
    Trials,
)

_FAST = {"contract"}


@njit(fastmath=_FAST, error_model="numpy", cache=True, inline="always")
def _splitmix(x):
    x = (x + np.uint64(0x9E3779B97F4A7C15)) & np.uint64(0xFFFFFFFFFFFFFFFF)
    z = x
    z = ((z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)) & np.uint64(0xFFFFFFFFFFFFFFFF)
    z = ((z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)) & np.uint64(0xFFFFFFFFFFFFFFFF)
    return z ^ (z >> np.uint64(31))


@njit(fastmath=_FAST, error_model="numpy", cache=True)
def _gauss(seed, trial, tick, joint):
    """A standard normal number fixed by its four integer coordinates (Box-Muller)."""
    key = _splitmix(np.uint64(seed) * np.uint64(1000003) + np.uint64(trial))
    key = _splitmix(key ^ (np.uint64(tick) * np.uint64(0x632BE59BD9B4E019)))
    a = _splitmix(key ^ np.uint64(2 * joint + 1))
    b = _splitmix(a)
    u1 = ((a >> np.uint64(11)) + np.uint64(1)) * (1.0 / 9007199254740993.0)
    u2 = (b >> np.uint64(11)) * (1.0 / 9007199254740992.0)
    return np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)


@njit(fastmath=_FAST, error_model="numpy", cache=True, inline="always")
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


@njit(fastmath=_FAST, error_model="numpy", cache=True, inline="always")
def _friction(visc, cpos, cneg, v_eps, v, h):
    """Smoothed friction force at velocity ``v`` and its implicit inertia ``h ∂F/∂v``.

    Coulomb friction ``F_c tanh(v / v_eps)`` is stiff near rest; adding ``h ∂F/∂v`` to the
    joint's inertia (as implicit damping does) keeps small ``v_eps`` stable and vanishes
    once ``|v| >> v_eps``.
    """
    if cpos == 0.0 and cneg == 0.0:  # no Coulomb part (the same numbers, without a tanh)
        return visc * v, 0.0
    x = v / v_eps
    fc = cpos if x > 0 else -cneg
    if x > 20.0 or x < -20.0:  # tanh(±20) is ±1 to round-off
        return visc * v + (fc if x > 0 else -fc), 0.0
    sm = np.tanh(x)
    return visc * v + fc * sm, h * fc * (1.0 - sm * sm) / v_eps


class Lanes(NamedTuple):
    """One group's state, joint-major ``x[i, lane]`` (the scratch of one call, never shared)."""

    Wa: np.ndarray  # ABA buffer (5n + 1, L)
    Wr: np.ndarray  # RNEA buffer (4n, L)
    q: np.ndarray
    qd: np.ndarray
    q0: np.ndarray  # the state at the tick's start
    v0: np.ndarray
    qm: np.ndarray  # measured position and velocity
    qm_prev: np.ndarray
    qdm: np.ndarray
    qr: np.ndarray  # reference position and velocity
    qdr: np.ndarray
    tau: np.ndarray
    rk_q: np.ndarray  # (4, n, L) RK4 stage derivatives of q and qd
    rk_v: np.ndarray
    acc_last: np.ndarray  # each lane's last acceleration (rad/s²), for the substep rule
    t_acc: np.ndarray  # (L,)
    nsub: np.ndarray
    hl: np.ndarray
    ticks: np.ndarray
    live: np.ndarray
    read: np.ndarray
    sat: np.ndarray
    velx: np.ndarray
    fail: np.ndarray
    peak: np.ndarray
    applied: np.ndarray
    band: np.ndarray  # (L,) the lane is in the friction band this tick
    wd: np.ndarray  # (n, L) γ h ∂F/∂v, the band's implicit inertia
    evals: np.ndarray  # (L,) ABA evaluations so far


@njit(fastmath=_FAST, error_model="numpy", cache=True, inline="always")
def _lanes_bytes(n, L):
    """The bytes of one group's :class:`Lanes`: (29 n + 5) L float64, 6 L int64, 3 L flags."""
    return 8 * ((29 * n + 5) * L + 6 * L) + 3 * L


@njit(fastmath=_FAST, error_model="numpy", cache=True, inline="always")
def _rows(block, at, rows, L):
    """The (rows, L) float64 array at word ``at`` of ``block``, and the word after it."""
    return carray(doubles(block + 8 * at), (rows, L)), at + rows * L


@njit(fastmath=_FAST, error_model="numpy", cache=True, inline="always")
def _lanes(block, n, L):
    """One group's state in the :func:`_lanes_bytes` bytes at the address ``block`` (memory of
    the C library's, not numba's: the servo loop needs nothing of numba's at run time), zeroed
    but for ``live``."""
    nf, ni = (29 * n + 5) * L, 6 * L
    F = carray(doubles(block), (nf,))
    I = carray(ints(block + 8 * nf), (6, L))
    Z = carray(flags(block + 8 * (nf + ni)), (3, L))
    F[:] = 0.0
    I[:] = 0
    Z[:] = False
    Z[0] = True
    Wa, at = _rows(block, 0, 5 * n + 1, L)
    Wr, at = _rows(block, at, 4 * n, L)
    q, at = _rows(block, at, n, L)
    qd, at = _rows(block, at, n, L)
    q0, at = _rows(block, at, n, L)
    v0, at = _rows(block, at, n, L)
    qm, at = _rows(block, at, n, L)
    qm_prev, at = _rows(block, at, n, L)
    qdm, at = _rows(block, at, n, L)
    qr, at = _rows(block, at, n, L)
    qdr, at = _rows(block, at, n, L)
    tau, at = _rows(block, at, n, L)
    rk_q = carray(doubles(block + 8 * at), (4, n, L))
    rk_v = carray(doubles(block + 8 * (at + 4 * n * L)), (4, n, L))
    acc_last, at = _rows(block, at + 8 * n * L, n, L)
    wd, at = _rows(block, at, n, L)
    S, _ = _rows(block, at, 4, L)  # t_acc, hl, peak, applied
    return Lanes(Wa, Wr, q, qd, q0, v0, qm, qm_prev, qdm, qr, qdr, tau, rk_q, rk_v, acc_last, S[0], I[0], S[1], I[1],
                 Z[0], Z[1], I[2], I[3], I[4], S[2], S[3], Z[2], wd, I[5])


@njit(fastmath=_FAST, error_model="numpy", cache=True, inline="always")
def _start(s, tr, servo, g0, L):
    """Each lane's initial state and tick count; returns the group's largest tick count."""
    n = s.q.shape[0]
    most = 0
    for l in range(L):
        b = g0 + l
        s.t_acc[l] = tr.rho[b] / tr.accel[b]
        s.ticks[l] = int(np.ceil(tr.t_stop[b] / servo.period - 1e-9))
        most = max(most, s.ticks[l])
        for i in range(n):
            s.q[i, l] = tr.q_start[b, i]
            s.qd[i, l] = tr.qd_start[b, i]
            s.qm_prev[i, l] = tr.q_start[b, i]
    return most


@njit(fastmath=_FAST, error_model="numpy", cache=True, inline="always")
def _measure(s, tr, servo, g0, k, t, L):
    """Measure (noise, quantisation; velocity by backward difference), evaluate the reference,
    and fill the model's RNEA inputs with what the controller law feeds forward."""
    # locals: no reference counting in the loops
    q, qd, qm, qm_prev, qdm, qr, qdr, Wr, t_acc = s.q, s.qd, s.qm, s.qm_prev, s.qdm, s.qr, s.qdr, s.Wr, s.t_acc
    n = q.shape[0]
    for l in range(L):
        b = g0 + l
        for i in range(n):
            x = q[i, l]
            if servo.noise[i] > 0.0:
                x += servo.noise[i] * _gauss(servo.seed, tr.trial_id[b], k, i)
            if servo.quantization[i] > 0.0:
                x = np.round(x / servo.quantization[i]) * servo.quantization[i]
            qm[i, l] = x
            if servo.exact:
                qdm[i, l] = qd[i, l]
            elif k == 0:
                qdm[i, l] = 0.0
            else:
                qdm[i, l] = (x - qm_prev[i, l]) / servo.period
            qm_prev[i, l] = x
        sp, sv, sa = _reference(t, tr.accel[b], tr.rho[b], t_acc[l], tr.t_read[b])
        for i in range(n):
            qr[i, l] = tr.q_pre[b, i] + sp * tr.theta_diff[b, i]
            qdr[i, l] = sv * tr.theta_diff[b, i]
            if servo.kind == 0:  # PD + model feedforward at the reference
                Wr[i, l] = qr[i, l]
                Wr[n + i, l] = qdr[i, l]
                Wr[2 * n + i, l] = sa * tr.theta_diff[b, i]
            else:  # computed torque on the measured state
                Wr[i, l] = qm[i, l]
                Wr[n + i, l] = qdm[i, l]
                Wr[2 * n + i, l] = (sa * tr.theta_diff[b, i] + servo.kv[i] * (qdr[i, l] - qdm[i, l])
                                      + servo.kp[i] * (qr[i, l] - qm[i, l]))


@njit(fastmath=_FAST, error_model="numpy", cache=True, inline="always")
def _torques(s, plant, model, servo, rob, L):
    """The commanded torque, clipped to the limits: the model's RNEA output, model friction at the
    reference velocity (a measured velocity's sign near rest is noise: compensating it makes
    stationary joints drift), and the PD terms."""
    # locals: no reference counting in the loops
    q, qdr, Wr, qr, qm, qdm, peak, applied = s.q, s.qdr, s.Wr, s.qr, s.qm, s.qdm, s.peak, s.applied
    live, tau, sat = s.live, s.tau, s.sat
    n = q.shape[0]
    for l in range(L):
        clipped = False
        for i in range(n):
            if servo.kind == 2:
                x = 0.0
            else:
                v = qdr[i, l]
                x = Wr[3 * n + i, l] + model.viscous[i] * v
                if v > 0.0:
                    x += model.coulomb_pos[i]
                elif v < 0.0:
                    x += model.coulomb_neg[i]
                if servo.kind == 0:
                    x += servo.kp[i] * (qr[i, l] - qm[i, l]) + servo.kv[i] * (v - qdm[i, l])
            lim = plant.torque_limit[rob, i]
            r = abs(x) / lim
            if r > peak[l] and live[l]:
                peak[l] = r
            if x > lim:
                x = lim
                clipped = True
            elif x < -lim:
                x = -lim
                clipped = True
            r = abs(x) / lim
            if r > applied[l] and live[l]:
                applied[l] = r
            tau[i, l] = x
        if clipped and live[l]:
            sat[l] += 1


@njit(fastmath=_FAST, error_model="numpy", cache=True, inline="always")
def _substeps(s, plant, tr, servo, rob, g0, L):
    """Each lane's steps this tick (returns the most): ``substeps`` RK4 steps (or, on a stiff
    plant, ``stiff_substeps`` steps of the L-stable Rosenbrock method, see :func:`_integrate`),
    and while a moving joint is in (or crosses, at its last acceleration) the stiff band of its
    Coulomb friction, ``band_substeps`` Rosenbrock steps."""
    n = s.q.shape[0]
    stiff = servo.stiff_substeps > 0
    nmax = servo.stiff_substeps if stiff else servo.substeps
    for l in range(L):
        s.nsub[l] = servo.stiff_substeps if stiff else servo.substeps
        s.band[l] = stiff  # a Rosenbrock tick
        if not s.live[l]:
            continue
        b = g0 + l
        coulomb = False
        for i in range(n):
            if tr.theta_diff[b, i] == 0.0:
                continue  # a stationary joint rests in the band: its creep is quasi-static
            fc = max(plant.coulomb_pos[rob, i], -plant.coulomb_neg[rob, i])
            if fc == 0.0:
                continue
            # the friction slope at the slowest the joint may get this tick (at its last acceleration)
            x = max(abs(s.qd[i, l]) - abs(s.acc_last[i, l]) * servo.period, 0.0) / servo.v_eps[i]
            if x < 20.0:
                slope = fc * (1.0 - np.tanh(x) ** 2) / servo.v_eps[i]
                if servo.period * slope > servo.substeps * plant.inertia_diag[rob, i]:
                    coulomb = True  # RK4 with the implicit friction inertia would be inaccurate here
        if coulomb:
            s.band[l] = True
            s.nsub[l] = max(s.nsub[l], servo.band_substeps)
        s.evals[l] += s.nsub[l] * (2 if s.band[l] else 4)
        s.hl[l] = servo.period / s.nsub[l]
        nmax = max(nmax, s.nsub[l])
    return nmax


_GAMMA = 1.0 + 1.0 / np.sqrt(2.0)  # ROS2's γ: L-stable


@njit(fastmath=_FAST, error_model="numpy", cache=True, inline="always")
def _integrate(aba, s, plant, servo, rob, nmax, L):
    """The actual robot over one tick, torque held: each lane takes its own ``nsub[l]`` steps
    (so a trial never depends on its lane neighbours); a lane done early is held meanwhile.

    Out of the friction band a step is classical RK4, the Coulomb slope ``h ∂F/∂v`` added to the
    joint inertia (implicit damping; it vanishes once ``|v| >> v_eps``).  In the band (``band[l]``)
    a step is the two-stage Rosenbrock method ROS2 (Verwer et al. 1999; second order for any
    matrix W, L-stable with the exact one) with ``W = M + γ h D``, ``D`` the friction slope
    ``∂F/∂v`` at the step's start: both stages are one ABA call each with the armature raised by
    ``γ h D``, so the stiff friction mode is damped exactly instead of resolved by tiny steps.
    """
    Pa = plant.params[rob]
    q, qd, q0, v0, rk_q, rk_v, Wa, tau = s.q, s.qd, s.q0, s.v0, s.rk_q, s.rk_v, s.Wa, s.tau  # locals: no
    nsub, hl, live, fail, acc_last = s.nsub, s.hl, s.live, s.fail, s.acc_last  # reference counting in loops
    band, wd = s.band, s.wd
    n = q.shape[0]
    visc, cpos, cneg, arm = plant.viscous, plant.coulomb_pos, plant.coulomb_neg, plant.armature
    v_eps = servo.v_eps
    for i in range(n):
        for l in range(L):
            q0[i, l] = q[i, l]
            v0[i, l] = qd[i, l]
    for sstep in range(nmax):
        rk_lanes = False
        for l in range(L):
            rk_lanes = rk_lanes or (sstep < nsub[l] and not band[l])
        for st in range(4 if rk_lanes else 2):
            for i in range(n):
                for l in range(L):
                    active = sstep < nsub[l]
                    h = hl[l]
                    if band[l]:
                        if st == 0 or not active:
                            qt = q[i, l]
                            vt = qd[i, l]
                        else:  # the second stage at y + h k1 (q's own W is the identity)
                            qt = q[i, l] + h * qd[i, l]
                            vt = qd[i, l] + h * rk_v[0, i, l]
                        f, slope = _friction(visc[rob, i], cpos[rob, i], cneg[rob, i], v_eps[i], vt, 1.0)
                        if st == 0:
                            wd[i, l] = _GAMMA * h * (visc[rob, i] + slope)
                        Wa[i, l] = qt
                        Wa[n + i, l] = vt
                        Wa[2 * n + i, l] = tau[i, l] - f + (2.0 * wd[i, l] * rk_v[0, i, l] if st == 1 else 0.0)
                        Wa[3 * n + i, l] = arm[rob, i] + wd[i, l]
                        continue
                    cst = 0.0 if (st == 0 or not active) else (0.5 * h if st < 3 else h)
                    if cst == 0.0:
                        qt = q[i, l]
                        vt = qd[i, l]
                    else:
                        qt = q[i, l] + cst * rk_q[st - 1, i, l]
                        vt = qd[i, l] + cst * rk_v[st - 1, i, l]
                    rk_q[st, i, l] = vt
                    f, stiff = _friction(visc[rob, i], cpos[rob, i], cneg[rob, i], v_eps[i], vt, h)
                    Wa[i, l] = qt
                    Wa[n + i, l] = vt
                    Wa[2 * n + i, l] = tau[i, l] - f
                    Wa[3 * n + i, l] = arm[rob, i] + stiff
            call_kernel(aba, Pa, Wa)
            for l in range(L):
                if not Wa[5 * n, l] > 0.0 and live[l]:
                    fail[l] = 1
            for i in range(n):
                for l in range(L):
                    # ROS2's second stage: W k2 = f(y + h k1) - 2 k1, W⁻¹ f from the ABA call
                    rk_v[st, i, l] = Wa[4 * n + i, l] - (2.0 * rk_v[0, i, l] if band[l] and st == 1 else 0.0)
        for i in range(n):
            for l in range(L):
                if sstep < nsub[l]:
                    h = hl[l]
                    acc_last[i, l] = rk_v[0, i, l]
                    if band[l]:
                        q[i, l] += h * qd[i, l] + 0.5 * h * h * rk_v[0, i, l]
                        qd[i, l] += h * (1.5 * rk_v[0, i, l] + 0.5 * rk_v[1, i, l])
                        continue
                    q[i, l] += h / 6.0 * (rk_q[0, i, l] + 2.0 * rk_q[1, i, l] + 2.0 * rk_q[2, i, l] + rk_q[3, i, l])
                    qd[i, l] += h / 6.0 * (rk_v[0, i, l] + 2.0 * rk_v[1, i, l] + 2.0 * rk_v[2, i, l] + rk_v[3, i, l])


@njit(fastmath=_FAST, error_model="numpy", cache=True, inline="always")
def _read(s, tr, out, servo, b, l, t):
    """The state at ``t_read`` (inside the tick that starts at ``t``) by cubic Hermite
    interpolation between the tick's ends, and the reference there."""
    n = s.q.shape[0]
    period = servo.period
    th = (tr.t_read[b] - t) / period
    h00 = 2 * th**3 - 3 * th**2 + 1
    h10 = th**3 - 2 * th**2 + th
    h01 = -2 * th**3 + 3 * th**2
    h11 = th**3 - th**2
    d00 = (6 * th**2 - 6 * th) / period
    d10 = 3 * th**2 - 4 * th + 1
    d01 = (-6 * th**2 + 6 * th) / period
    d11 = 3 * th**2 - 2 * th
    spr, svr, _ = _reference(tr.t_read[b], tr.accel[b], tr.rho[b], s.t_acc[l], tr.t_read[b])
    for i in range(n):
        out.q[b, i] = h00 * s.q0[i, l] + h10 * period * s.v0[i, l] + h01 * s.q[i, l] + h11 * period * s.qd[i, l]
        out.qd[b, i] = d00 * s.q0[i, l] + d10 * s.v0[i, l] + d01 * s.q[i, l] + d11 * s.qd[i, l]
        out.qref[b, i] = tr.q_pre[b, i] + spr * tr.theta_diff[b, i]
        out.qdref[b, i] = svr * tr.theta_diff[b, i]
        out.edot[b, i] = out.qdref[b, i] - out.qd[b, i]
    s.read[l] = True


@njit(fastmath=_FAST, error_model="numpy", cache=True, inline="always")
def _after_tick(s, plant, tr, out, servo, rob, g0, k, t, L):
    """Checks (finite state, velocity limit), the recorded trajectory, and the reading at t_read."""
    n = s.q.shape[0]
    t1 = t + servo.period
    for l in range(L):
        if not s.live[l]:
            continue
        b = g0 + l
        for i in range(n):
            if not np.isfinite(s.q[i, l]) or not np.isfinite(s.qd[i, l]):
                s.fail[l] = 1
            if abs(s.qd[i, l]) > plant.velocity_limit[rob, i]:
                s.velx[l] = 1
        if s.fail[l]:
            s.live[l] = False
            continue
        every = out.traj_every
        if out.traj.shape[1] > 0 and k % every == 0 and k // every < out.traj.shape[1]:
            for i in range(n):
                out.traj[b, k // every, i] = s.q[i, l]
                out.traj[b, k // every, n + i] = s.qd[i, l]
        if not s.read[l] and t1 >= tr.t_read[b]:
            _read(s, tr, out, servo, b, l, t)


@njit(fastmath=_FAST, error_model="numpy", cache=True, inline="always")
def _results(s, out, g0, L):
    """A finished group's counts and peaks into ``out``."""
    for l in range(L):
        b = g0 + l
        out.saturated[b] = s.sat[l]
        out.ticks[b] = s.ticks[l]
        out.velocity[b] = s.velx[l]
        out.tau_ratio[b, 0] = s.peak[l]
        out.tau_ratio[b, 1] = s.applied[l]
        out.failed[b] = s.fail[l]
        out.evaluations[b] = s.evals[l]


@njit(fastmath=_FAST, error_model="numpy", nogil=True)
def run_groups(aba, rnea, plant, model, servo, tr, out, first, step, L):
    """Every trial of groups ``first, first + step, ...`` (group ``g`` is lanes ``g L .. g L + L - 1``),
    each until its ``t_stop``; returns 0, or :data:`~motorcap.trials.servo_words.NO_MEMORY`.

    ``aba, rnea`` are the addresses of the lane kernels of the actual robots and of the model
    (:class:`motorcap.dynamics.native.NativeKernel`); ``plant`` (:class:`Plant`), ``model``
    (:class:`Model`), ``servo`` (:class:`Servo`) and ``trials`` (:class:`Trials`, B a multiple
    of the lane count ``L``) describe the experiment, ``out`` (:class:`Results`) receives it.
    Groups are independent: the caller hands one group to each call (``first = g``, ``step`` the
    group count) to threads as they free up, longest first.
    """
    n = tr.q_pre.shape[1]
    block = allocate(_lanes_bytes(n, L))
    if block == 0:
        return NO_MEMORY
    for grp in range(first, tr.q_pre.shape[0] // L, step):
        g0 = grp * L
        rob = plant.group_robot[grp]
        s = _lanes(block, n, L)
        most = _start(s, tr, servo, g0, L)
        for k in range(most):
            t = k * servo.period
            for l in range(L):
                s.live[l] = s.live[l] and k < s.ticks[l]
            _measure(s, tr, servo, g0, k, t, L)
            if servo.kind != 2:
                call_kernel(rnea, model.params, s.Wr)
            _torques(s, plant, model, servo, rob, L)
            nmax = _substeps(s, plant, tr, servo, rob, g0, L)
            _integrate(aba, s, plant, servo, rob, nmax, L)
            _after_tick(s, plant, tr, out, servo, rob, g0, k, t, L)
        _results(s, out, g0, L)
    release(block)
    return 0


# -- the entry point of the compiled servo loop: everything behind one address ----------------


@njit
def _scalar(D, c, code):
    """The scalar word of ``code`` at ``D[c]`` and the cursor past it (past ``D``'s end when the
    word there is not one of ``code``: every read after it fails too)."""
    ok = c + 2 <= D.size and D[c] == code
    return (D[c + 1] if ok else 0), (c + 2 if ok else D.size + 1)


@njit
def _shape(D, c, code, ndim):
    """Whether an array of ``code`` and ``ndim`` dimensions is described at ``D[c]``; its address."""
    ok = c + 2 + ndim <= D.size and D[c] == code
    return ok, (D[c + 1] if ok else 0)


@njit
def _next(D, c, ok, ndim):
    return c + 2 + ndim if ok else D.size + 1


@njit
def _floats1(D, c):
    ok, a = _shape(D, c, FLOATS + 1, 1)
    return carray(doubles(a), (D[c + 2] if ok else 0,)), _next(D, c, ok, 1)


@njit
def _floats2(D, c):
    ok, a = _shape(D, c, FLOATS + 2, 2)
    return carray(doubles(a), (D[c + 2] if ok else 0, D[c + 3] if ok else 0)), _next(D, c, ok, 2)


@njit
def _floats3(D, c):
    ok, a = _shape(D, c, FLOATS + 3, 3)
    shape = (D[c + 2] if ok else 0, D[c + 3] if ok else 0, D[c + 4] if ok else 0)
    return carray(doubles(a), shape), _next(D, c, ok, 3)


@njit
def _ints1(D, c):
    ok, a = _shape(D, c, INTS + 1, 1)
    return carray(ints(a), (D[c + 2] if ok else 0,)), _next(D, c, ok, 1)


@njit(fastmath=_FAST, error_model="numpy", nogil=True)
def run_described(address, first, step):
    """:func:`run_groups` on the experiment described at ``address`` (int64 words, written by
    :func:`motorcap.trials.servo_words.describe`: the lane count, the two kernels' addresses, then
    the fields of :class:`Plant`, :class:`Model`, :class:`Servo`, :class:`Trials` and
    :class:`Results` in order); :data:`~motorcap.trials.servo_words.LAYOUT` when the words are not
    that description, and nothing is run."""
    D = carray(ints(address), (ints(address)[0],))
    L, c = _scalar(D, 1, INT)
    aba, c = _scalar(D, c, INT)
    rnea, c = _scalar(D, c, INT)
    params, c = _floats2(D, c)
    armature, c = _floats2(D, c)
    viscous, c = _floats2(D, c)
    cpos, c = _floats2(D, c)
    cneg, c = _floats2(D, c)
    torque_limit, c = _floats2(D, c)
    velocity_limit, c = _floats2(D, c)
    group_robot, c = _ints1(D, c)
    inertia_diag, c = _floats2(D, c)
    plant = Plant(params, armature, viscous, cpos, cneg, torque_limit, velocity_limit, group_robot, inertia_diag)
    m_params, c = _floats1(D, c)
    m_viscous, c = _floats1(D, c)
    m_cpos, c = _floats1(D, c)
    m_cneg, c = _floats1(D, c)
    model = Model(m_params, m_viscous, m_cpos, m_cneg)
    kind, c = _scalar(D, c, INT)
    kp, c = _floats1(D, c)
    kv, c = _floats1(D, c)
    v_eps, c = _floats1(D, c)
    quantization, c = _floats1(D, c)
    noise, c = _floats1(D, c)
    seed, c = _scalar(D, c, INT)
    period, c = _scalar(D, c, FLOAT)
    substeps, c = _scalar(D, c, INT)
    band_substeps, c = _scalar(D, c, INT)
    stiff_substeps, c = _scalar(D, c, INT)
    exact, c = _scalar(D, c, INT)
    servo = Servo(kind, kp, kv, v_eps, quantization, noise, seed, double_of_bits(period), substeps, band_substeps,
                  stiff_substeps, exact != 0)
    trial_id, c = _ints1(D, c)
    q_pre, c = _floats2(D, c)
    theta_diff, c = _floats2(D, c)
    rho, c = _floats1(D, c)
    accel, c = _floats1(D, c)
    t_read, c = _floats1(D, c)
    t_stop, c = _floats1(D, c)
    q_start, c = _floats2(D, c)
    qd_start, c = _floats2(D, c)
    tr = Trials(trial_id, q_pre, theta_diff, rho, accel, t_read, t_stop, q_start, qd_start)
    q, c = _floats2(D, c)
    qd, c = _floats2(D, c)
    qref, c = _floats2(D, c)
    qdref, c = _floats2(D, c)
    edot, c = _floats2(D, c)
    saturated, c = _ints1(D, c)
    ticks, c = _ints1(D, c)
    velocity, c = _ints1(D, c)
    tau_ratio, c = _floats2(D, c)
    failed, c = _ints1(D, c)
    evaluations, c = _ints1(D, c)
    traj, c = _floats3(D, c)
    traj_every, c = _scalar(D, c, INT)
    out = Results(q, qd, qref, qdref, edot, saturated, ticks, velocity, tau_ratio, failed, evaluations, traj,
                  traj_every)
    if c != D.size:
        return LAYOUT
    return run_groups(aba, rnea, plant, model, servo, tr, out, first, step, L)


def entry_ir(symbol: str) -> str:
    """The LLVM IR of :func:`run_described` as the C function ``int64 symbol(int64 address,
    int64 first, int64 step)`` (:data:`~motorcap.trials.servo_words.RAISED` had it raised, which
    nothing in it does), everything it calls inlined or internal to the module: what
    :mod:`motorcap.trials.servo_code` compiles and caches as object code."""
    signature = (types.int64, types.int64, types.int64)
    run_described.compile(signature)
    compiled = run_described.overloads[signature]
    context, fndesc = compiled.target_context, compiled.fndesc
    i64 = ir.IntType(64)
    module = context.create_module(symbol)
    callee = ir.Function(module, context.call_conv.get_function_type(fndesc.restype, fndesc.argtypes),
                         fndesc.llvm_func_name)
    entry = ir.Function(module, ir.FunctionType(i64, [i64, i64, i64]), symbol)
    builder = ir.IRBuilder(entry.append_basic_block("entry"))
    status, value = context.call_conv.call_function(builder, callee, fndesc.restype, fndesc.argtypes, entry.args)
    builder.ret(builder.select(status.is_error, ir.Constant(i64, RAISED), value))
    linked = llvm.parse_assembly(compiled.library.get_llvm_str())  # the loop, optimised and linked by numba
    linked.link_in(llvm.parse_assembly(str(module)))
    linked.link_in(llvm.parse_assembly(_NO_DESTRUCTOR))
    for item in (*linked.functions, *linked.global_variables):
        if not item.is_declaration and item.name != symbol:
            item.linkage = "internal"
    _drop_unused(linked)  # numba's Python wrappers of the loop, and what only they call
    needs = {f.name for f in linked.functions if f.is_declaration and not f.name.startswith("llvm.")}
    if needs - _RUN_TIME or any(g.is_declaration for g in linked.global_variables):
        raise MotorcapError(f"the compiled servo loop would need {sorted(needs - _RUN_TIME)} of numba at run time "
                            "(a motorcap bug with this numba: please report it)")
    return str(linked)


def _drop_unused(module: llvm.ModuleRef) -> None:
    """Remove the functions, globals and declarations nothing reachable from the module's
    external functions uses (LLVM's global dead-code elimination)."""
    passes = llvm.create_new_module_pass_manager()
    passes.add_global_dead_code_eliminate_pass()
    passes.add_strip_dead_prototype_pass()
    passes.run(module, llvm.create_pass_builder(target_machine(), llvm.create_pipeline_tuning_options()))


# What the loop may call at run time: the C library's.  numba's destructor of reference-counted
# memory, which its reference counting names but never reaches here (every array of the loop
# is a view of memory it does not own, whose meminfo is null), the module defines itself, as a trap.
_RUN_TIME = {"malloc", "free", "tanh", "sqrt"}
_NO_DESTRUCTOR = """
declare void @llvm.trap()
define void @NRT_MemInfo_call_dtor(ptr %0) {
  call void @llvm.trap()
  unreachable
}
"""
