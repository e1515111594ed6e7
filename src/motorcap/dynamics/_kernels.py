"""Numba kernels for serial chains: one state per call, batch drivers over chunks.

The chain is described by plain arrays (see :class:`motorcap.dynamics.chain.Chain`):
joint ``i`` sits at ``place_R[i], place_p[i]`` in the frame of body ``i - 1`` (the
base frame for ``i = 0``), moves about/along ``axis[i]`` (unit vector in its own
frame; ``kind[i]`` 0 = revolute, 1 = prismatic) and carries body ``i`` with mass
``mass[i]``, centre of mass ``com[i]`` and rotational inertia ``inertia[i]`` about
the centre of mass, both in the joint frame after motion.

Everything is SI.  Kernels never allocate per state: scratch is allocated once
per chunk of states, and chunks run in parallel (``prange``).  States are
independent, so results do not depend on the number of threads.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

_CACHE = True
_FAST = {"contract"}  # allow fused multiply-add only: no reassociation, NaN/inf semantics kept


@njit(fastmath=_FAST, error_model="numpy", cache=_CACHE, inline="always")
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(fastmath=_FAST, error_model="numpy", cache=_CACHE, inline="always")
def _joint_pose(kind, place_R, place_p, axis, qi, R, p):
    """Rotation ``R`` (parent <- joint) and origin ``p`` (in parent) of one joint."""
    ux, uy, uz = axis[0], axis[1], axis[2]
    if kind == 0 and ux == 0.0 and uy == 0.0:  # about ±z (every DH joint): R = P Rz(±q)
        c = np.cos(qi)
        s = np.sin(qi) * uz
        for a in range(3):
            pa0 = place_R[a, 0]
            pa1 = place_R[a, 1]
            R[a, 0] = pa0 * c + pa1 * s
            R[a, 1] = pa1 * c - pa0 * s
            R[a, 2] = place_R[a, 2]
            p[a] = place_p[a]
    elif kind == 0:
        c = np.cos(qi)
        s = np.sin(qi)
        t = 1.0 - c
        r00 = c + ux * ux * t
        r01 = ux * uy * t - uz * s
        r02 = ux * uz * t + uy * s
        r10 = uy * ux * t + uz * s
        r11 = c + uy * uy * t
        r12 = uy * uz * t - ux * s
        r20 = uz * ux * t - uy * s
        r21 = uz * uy * t + ux * s
        r22 = c + uz * uz * t
        for a in range(3):
            pa0 = place_R[a, 0]
            pa1 = place_R[a, 1]
            pa2 = place_R[a, 2]
            R[a, 0] = pa0 * r00 + pa1 * r10 + pa2 * r20
            R[a, 1] = pa0 * r01 + pa1 * r11 + pa2 * r21
            R[a, 2] = pa0 * r02 + pa1 * r12 + pa2 * r22
            p[a] = place_p[a]
    else:
        for a in range(3):
            R[a, 0] = place_R[a, 0]
            R[a, 1] = place_R[a, 1]
            R[a, 2] = place_R[a, 2]
            p[a] = place_p[a] + (place_R[a, 0] * ux + place_R[a, 1] * uy + place_R[a, 2] * uz) * qi


@njit(fastmath=_FAST, error_model="numpy", cache=_CACHE)
def _world_frames(kind, place_R, place_p, axis, base_R, base_p, q, Rw, ow, R, p):
    """World rotation ``Rw[i]`` and origin ``ow[i]`` of every joint frame (after motion)."""
    n = kind.shape[0]
    for i in range(n):
        _joint_pose(kind[i], place_R[i], place_p[i], axis[i], q[i], R[i], p[i])
        if i == 0:
            PR = base_R
            Pp = base_p
        else:
            PR = Rw[i - 1]
            Pp = ow[i - 1]
        for a in range(3):
            for b in range(3):
                Rw[i, a, b] = PR[a, 0] * R[i, 0, b] + PR[a, 1] * R[i, 1, b] + PR[a, 2] * R[i, 2, b]
            ow[i, a] = Pp[a] + PR[a, 0] * p[i, 0] + PR[a, 1] * p[i, 1] + PR[a, 2] * p[i, 2]


@njit(fastmath=_FAST, error_model="numpy", cache=_CACHE, inline="always")
def _rnea_one(kind, place_R, place_p, axis, mass, com, inertia, a0, armature, visc,
              coul_pos, coul_neg, q, qd, qdd, tau, R, p, w, dw, acc, F, N):
    """Recursive Newton-Euler for one state, in joint frames.

    ``a0`` is the base-frame acceleration of the base origin (``-g`` for gravity).
    ``tau`` receives the joint torques/forces, including ``armature * qdd`` and
    friction ``visc * qd + coul(sign qd)``.
    """
    n = kind.shape[0]
    for i in range(n):
        _joint_pose(kind[i], place_R[i], place_p[i], axis[i], q[i], R[i], p[i])
        if i == 0:
            wp0 = 0.0
            wp1 = 0.0
            wp2 = 0.0
            dp0 = 0.0
            dp1 = 0.0
            dp2 = 0.0
            ap0 = a0[0]
            ap1 = a0[1]
            ap2 = a0[2]
        else:
            wp0, wp1, wp2 = w[i - 1, 0], w[i - 1, 1], w[i - 1, 2]
            dp0, dp1, dp2 = dw[i - 1, 0], dw[i - 1, 1], dw[i - 1, 2]
            ap0, ap1, ap2 = acc[i - 1, 0], acc[i - 1, 1], acc[i - 1, 2]
        px, py, pz = p[i, 0], p[i, 1], p[i, 2]
        # acceleration of the new origin, parent frame
        t0, t1, t2 = _cross(dp0, dp1, dp2, px, py, pz)
        u0, u1, u2 = _cross(wp0, wp1, wp2, px, py, pz)
        v0, v1, v2 = _cross(wp0, wp1, wp2, u0, u1, u2)
        b0 = ap0 + t0 + v0
        b1 = ap1 + t1 + v1
        b2 = ap2 + t2 + v2
        Ri = R[i]
        # rotate into the joint frame (R^T x)
        wi0 = Ri[0, 0] * wp0 + Ri[1, 0] * wp1 + Ri[2, 0] * wp2
        wi1 = Ri[0, 1] * wp0 + Ri[1, 1] * wp1 + Ri[2, 1] * wp2
        wi2 = Ri[0, 2] * wp0 + Ri[1, 2] * wp1 + Ri[2, 2] * wp2
        di0 = Ri[0, 0] * dp0 + Ri[1, 0] * dp1 + Ri[2, 0] * dp2
        di1 = Ri[0, 1] * dp0 + Ri[1, 1] * dp1 + Ri[2, 1] * dp2
        di2 = Ri[0, 2] * dp0 + Ri[1, 2] * dp1 + Ri[2, 2] * dp2
        ai0 = Ri[0, 0] * b0 + Ri[1, 0] * b1 + Ri[2, 0] * b2
        ai1 = Ri[0, 1] * b0 + Ri[1, 1] * b1 + Ri[2, 1] * b2
        ai2 = Ri[0, 2] * b0 + Ri[1, 2] * b1 + Ri[2, 2] * b2
        ux, uy, uz = axis[i, 0], axis[i, 1], axis[i, 2]
        if kind[i] == 0:
            c0, c1, c2 = _cross(wi0, wi1, wi2, ux * qd[i], uy * qd[i], uz * qd[i])
            di0 += ux * qdd[i] + c0
            di1 += uy * qdd[i] + c1
            di2 += uz * qdd[i] + c2
            wi0 += ux * qd[i]
            wi1 += uy * qd[i]
            wi2 += uz * qd[i]
        else:
            c0, c1, c2 = _cross(wi0, wi1, wi2, ux * qd[i], uy * qd[i], uz * qd[i])
            ai0 += 2.0 * c0 + ux * qdd[i]
            ai1 += 2.0 * c1 + uy * qdd[i]
            ai2 += 2.0 * c2 + uz * qdd[i]
        w[i, 0], w[i, 1], w[i, 2] = wi0, wi1, wi2
        dw[i, 0], dw[i, 1], dw[i, 2] = di0, di1, di2
        acc[i, 0], acc[i, 1], acc[i, 2] = ai0, ai1, ai2
        # body forces at the centre of mass
        cx, cy, cz = com[i, 0], com[i, 1], com[i, 2]
        t0, t1, t2 = _cross(di0, di1, di2, cx, cy, cz)
        u0, u1, u2 = _cross(wi0, wi1, wi2, cx, cy, cz)
        v0, v1, v2 = _cross(wi0, wi1, wi2, u0, u1, u2)
        m = mass[i]
        F[i, 0] = m * (ai0 + t0 + v0)
        F[i, 1] = m * (ai1 + t1 + v1)
        F[i, 2] = m * (ai2 + t2 + v2)
        I = inertia[i]
        Iw0 = I[0, 0] * wi0 + I[0, 1] * wi1 + I[0, 2] * wi2
        Iw1 = I[1, 0] * wi0 + I[1, 1] * wi1 + I[1, 2] * wi2
        Iw2 = I[2, 0] * wi0 + I[2, 1] * wi1 + I[2, 2] * wi2
        g0, g1, g2 = _cross(wi0, wi1, wi2, Iw0, Iw1, Iw2)
        N[i, 0] = I[0, 0] * di0 + I[0, 1] * di1 + I[0, 2] * di2 + g0
        N[i, 1] = I[1, 0] * di0 + I[1, 1] * di1 + I[1, 2] * di2 + g1
        N[i, 2] = I[2, 0] * di0 + I[2, 1] * di1 + I[2, 2] * di2 + g2
    # backward recursion: f, n of joint i in frame i (stored in F, N)
    for i in range(n - 1, -1, -1):
        cx, cy, cz = com[i, 0], com[i, 1], com[i, 2]
        f0, f1, f2 = F[i, 0], F[i, 1], F[i, 2]
        m0, m1, m2 = _cross(cx, cy, cz, f0, f1, f2)
        n0 = N[i, 0] + m0
        n1 = N[i, 1] + m1
        n2 = N[i, 2] + m2
        if i < n - 1:
            Rc = R[i + 1]
            fc0 = Rc[0, 0] * F[i + 1, 0] + Rc[0, 1] * F[i + 1, 1] + Rc[0, 2] * F[i + 1, 2]
            fc1 = Rc[1, 0] * F[i + 1, 0] + Rc[1, 1] * F[i + 1, 1] + Rc[1, 2] * F[i + 1, 2]
            fc2 = Rc[2, 0] * F[i + 1, 0] + Rc[2, 1] * F[i + 1, 1] + Rc[2, 2] * F[i + 1, 2]
            nc0 = Rc[0, 0] * N[i + 1, 0] + Rc[0, 1] * N[i + 1, 1] + Rc[0, 2] * N[i + 1, 2]
            nc1 = Rc[1, 0] * N[i + 1, 0] + Rc[1, 1] * N[i + 1, 1] + Rc[1, 2] * N[i + 1, 2]
            nc2 = Rc[2, 0] * N[i + 1, 0] + Rc[2, 1] * N[i + 1, 1] + Rc[2, 2] * N[i + 1, 2]
            k0, k1, k2 = _cross(p[i + 1, 0], p[i + 1, 1], p[i + 1, 2], fc0, fc1, fc2)
            f0 += fc0
            f1 += fc1
            f2 += fc2
            n0 += nc0 + k0
            n1 += nc1 + k1
            n2 += nc2 + k2
        F[i, 0], F[i, 1], F[i, 2] = f0, f1, f2
        N[i, 0], N[i, 1], N[i, 2] = n0, n1, n2
        ux, uy, uz = axis[i, 0], axis[i, 1], axis[i, 2]
        if kind[i] == 0:
            t = ux * n0 + uy * n1 + uz * n2
        else:
            t = ux * f0 + uy * f1 + uz * f2
        v = qd[i]
        t += armature[i] * qdd[i] + visc[i] * v
        if v > 0.0:
            t += coul_pos[i]
        elif v < 0.0:
            t += coul_neg[i]
        tau[i] = t


@njit(fastmath=_FAST, error_model="numpy", cache=_CACHE)
def _mass_matrix_one(kind, place_R, place_p, axis, mass, com, inertia, armature, base_R,
                     base_p, q, M, R, p, Rw, ow, z, cw, Iw):
    """Joint-space mass matrix of one state by composite bodies, in world axes.

    Composite ``k`` (bodies ``k..n-1``) keeps its mass, first moment ``h`` and
    inertia about the world origin; ``M[j, k]`` is joint ``j``'s share of the
    spatial momentum composite ``k`` gets from a unit rate of joint ``k``.
    """
    n = kind.shape[0]
    _world_frames(kind, place_R, place_p, axis, base_R, base_p, q, Rw, ow, R, p)
    for i in range(n):
        for a in range(3):
            z[i, a] = Rw[i, a, 0] * axis[i, 0] + Rw[i, a, 1] * axis[i, 1] + Rw[i, a, 2] * axis[i, 2]
            cw[i, a] = ow[i, a] + Rw[i, a, 0] * com[i, 0] + Rw[i, a, 1] * com[i, 1] + Rw[i, a, 2] * com[i, 2]
        # rotated inertia about COM, then shifted to the world origin
        for a in range(3):
            for b in range(3):
                s = 0.0
                for c in range(3):
                    for d in range(3):
                        s += Rw[i, a, c] * inertia[i, c, d] * Rw[i, b, d]
                Iw[i, a, b] = s
        c2 = cw[i, 0] ** 2 + cw[i, 1] ** 2 + cw[i, 2] ** 2
        for a in range(3):
            for b in range(3):
                Iw[i, a, b] += mass[i] * ((c2 if a == b else 0.0) - cw[i, a] * cw[i, b])
    mc = 0.0
    h0 = 0.0
    h1 = 0.0
    h2 = 0.0
    IO = np.zeros((3, 3))
    for k in range(n - 1, -1, -1):
        mc += mass[k]
        h0 += mass[k] * cw[k, 0]
        h1 += mass[k] * cw[k, 1]
        h2 += mass[k] * cw[k, 2]
        for a in range(3):
            for b in range(3):
                IO[a, b] += Iw[k, a, b]
        z0, z1, z2 = z[k, 0], z[k, 1], z[k, 2]
        if kind[k] == 0:
            om0, om1, om2 = z0, z1, z2
            vo0, vo1, vo2 = _cross(ow[k, 0], ow[k, 1], ow[k, 2], z0, z1, z2)
        else:
            om0, om1, om2 = 0.0, 0.0, 0.0
            vo0, vo1, vo2 = z0, z1, z2
        x0, x1, x2 = _cross(om0, om1, om2, h0, h1, h2)
        L0 = mc * vo0 + x0
        L1 = mc * vo1 + x1
        L2 = mc * vo2 + x2
        y0, y1, y2 = _cross(h0, h1, h2, vo0, vo1, vo2)
        H0 = IO[0, 0] * om0 + IO[0, 1] * om1 + IO[0, 2] * om2 + y0
        H1 = IO[1, 0] * om0 + IO[1, 1] * om1 + IO[1, 2] * om2 + y1
        H2 = IO[2, 0] * om0 + IO[2, 1] * om1 + IO[2, 2] * om2 + y2
        for j in range(k + 1):
            zj0, zj1, zj2 = z[j, 0], z[j, 1], z[j, 2]
            if kind[j] == 0:
                e0, e1, e2 = _cross(ow[j, 0], ow[j, 1], ow[j, 2], L0, L1, L2)
                v = zj0 * (H0 - e0) + zj1 * (H1 - e1) + zj2 * (H2 - e2)
            else:
                v = zj0 * L0 + zj1 * L1 + zj2 * L2
            M[j, k] = v
            M[k, j] = v
        M[k, k] += armature[k]


@njit(fastmath=_FAST, error_model="numpy", cache=_CACHE, parallel=True)
def rnea_batch(kind, place_R, place_p, axis, mass, com, inertia, a0, armature, visc,
               coul_pos, coul_neg, q, qd, qdd, tau):
    """Inverse dynamics for ``q, qd, qdd`` of shape ``(B, n)`` into ``tau (B, n)``."""
    B, n = q.shape
    nchunk = min(B, 64)
    for c in prange(nchunk):
        R = np.empty((n, 3, 3))
        p = np.empty((n, 3))
        w = np.empty((n, 3))
        dw = np.empty((n, 3))
        acc = np.empty((n, 3))
        F = np.empty((n, 3))
        N = np.empty((n, 3))
        for b in range(c * B // nchunk, (c + 1) * B // nchunk):
            _rnea_one(kind, place_R, place_p, axis, mass, com, inertia, a0, armature, visc,
                      coul_pos, coul_neg, q[b], qd[b], qdd[b], tau[b], R, p, w, dw, acc, F, N)


@njit(fastmath=_FAST, error_model="numpy", cache=_CACHE, parallel=True)
def mass_matrix_batch(kind, place_R, place_p, axis, mass, com, inertia, armature, base_R,
                      base_p, q, M):
    """Mass matrices ``M (B, n, n)`` for ``q (B, n)``."""
    B, n = q.shape
    nchunk = min(B, 64)
    for c in prange(nchunk):
        R = np.empty((n, 3, 3))
        p = np.empty((n, 3))
        Rw = np.empty((n, 3, 3))
        ow = np.empty((n, 3))
        z = np.empty((n, 3))
        cw = np.empty((n, 3))
        Iw = np.empty((n, 3, 3))
        for b in range(c * B // nchunk, (c + 1) * B // nchunk):
            _mass_matrix_one(kind, place_R, place_p, axis, mass, com, inertia, armature,
                             base_R, base_p, q[b], M[b], R, p, Rw, ow, z, cw, Iw)


@njit(fastmath=_FAST, error_model="numpy", cache=_CACHE, parallel=True)
def frames_batch(kind, place_R, place_p, axis, base_R, base_p, q, Rw, ow):
    """World rotations ``Rw (B, n, 3, 3)`` and origins ``ow (B, n, 3)`` of all joint frames."""
    B, n = q.shape
    nchunk = min(B, 64)
    for c in prange(nchunk):
        R = np.empty((n, 3, 3))
        p = np.empty((n, 3))
        for b in range(c * B // nchunk, (c + 1) * B // nchunk):
            _world_frames(kind, place_R, place_p, axis, base_R, base_p, q[b], Rw[b], ow[b], R, p)


@njit(cache=_CACHE)
def run_lane_kernel(kernel, params, W):
    """Call a generated lane kernel (:mod:`motorcap.dynamics.lanes`) on each ``W[g]`` (G, rows, LANES)."""
    for g in range(W.shape[0]):
        kernel(params.ctypes, W[g].ctypes)
