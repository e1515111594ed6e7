"""The rigid-body algorithms as tracers: each writes one kernel's straight-line code.

Every tracer takes a :class:`~motorcap.dynamics.chain.Chain` and its parameter arrays
(:func:`motorcap.dynamics.emit.sources`) and returns the graph, the parameters it read, the
number of input rows of ``W`` and the outputs, in order.  All work in joint frames, SI units.

============  ==================================  =========================================
algorithm     inputs (rows of W, n each)          outputs (rows after the inputs)
============  ==================================  =========================================
``aba``       q, qd, τ net of friction, armature  qdd (n), smallest articulated inertia (1)
``rnea``      q, qd, qdd                          τ = M qdd + h + g with armature (n)
``crba``      q                                   M (n × n, row-major)
``frames``    q                                   world R (9, row-major) and origin (3) per joint
``jacobian``  q                                   the end-effector's geometric Jacobian (6 × n)
============  ==================================  =========================================

The method and its equations: ``docs/method.md`` §3 (dynamics) and ``docs/architecture.md``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from motorcap.dynamics import symbolic as S
from motorcap.dynamics.chain import Chain
from motorcap.dynamics.emit import FloatArray, Params, body_inertia, joint_pose, start
from motorcap.dynamics.symbolic import Graph, Mat, Sym, Vec


def friction(qd: Any, viscous: Any, coulomb_pos: Any, coulomb_neg: Any, where: Callable[..., Any]) -> Any:
    """Joint friction, the one law (``docs/method.md`` §2): ``viscous qd``, plus ``coulomb_pos``
    moving forward or ``coulomb_neg`` (negative) backward, no Coulomb part at rest.  Written once
    for numbers and for the tracer: ``where(a, b, x, y)`` is ``x if a < b else y`` (numpy's
    ``where`` in :func:`motorcap.dynamics.rigid_body.chain_friction`, a select in :func:`traced_friction`)."""
    return viscous * qd + where(0.0, qd, coulomb_pos, where(qd, 0.0, coulomb_neg, 0.0))


def traced_friction(g: Graph, P: Params, i: int, qd: Sym) -> Sym:
    """:func:`friction` of joint ``i`` at velocity ``qd`` in a kernel: its parameters are slots
    ``visc, cpos, cneg`` (zeroed when friction is off, so the same code serves both)."""
    out: Sym = friction(qd, P("visc", i), P("cpos", i), P("cneg", i), lambda a, b, x, y: g.where("<", a, b, x, y))
    return out


def aba(ch: Chain, src: dict[str, FloatArray]) -> tuple[Graph, Params, int, list[Sym]]:
    """Articulated-body algorithm; inputs ``X`` rows q, qd, τ, armature; the joints' friction
    (:func:`traced_friction`, zeroed when off) is taken from τ.

    Longer than the rest of the code on purpose: the three passes (velocities, articulated
    inertias inward, accelerations outward) share their per-joint state, and reading them as
    one page is how this tracer is checked against Featherstone's algorithm (RBDA, Table 7.1).
    """
    n = ch.n
    g, P, (q, qd, tau, arm) = start(ch, src, 4)
    zero = [g.const(0.0)] * 3
    Rs: list[Mat] = []
    rs: list[Vec] = []
    vs: list[tuple[Vec, Vec]] = []  # spatial velocity (angular, linear) per joint frame
    cs: list[tuple[Vec, Vec]] = []  # velocity-product acceleration
    IA: list[list[Mat]] = []  # articulated inertia blocks A, B, C
    pA: list[tuple[Vec, Vec]] = []  # articulated bias force (moment, force)
    for i in range(n):
        R, r = joint_pose(g, P, ch, i, q[i])
        if i == 0:
            w, lin = zero, zero
        else:
            pw, pl = vs[-1]
            w, lin = S.tmatvec(R, pw), S.tmatvec(R, S.sub(pl, S.cross(r, pw)))
        ax = P.vec("u", i)
        s = S.scale(qd[i], ax)
        if ch.kind[i] == 0:
            c = (S.cross(w, s), S.cross(lin, s))
            w = S.add(w, s)
        else:
            c = (zero, S.cross(w, s))
            lin = S.add(lin, s)
        A, mc, m = body_inertia(P, i)
        # spatial inertia [[A, B], [Bᵀ, m 1]] with B = [m c]x; momentum h = (A w + mc × l, w × mc + m l)
        hn = S.add(S.matvec(A, w), S.cross(mc, lin))
        hf = S.add(S.cross(w, mc), S.scale(m, lin))
        pA.append((S.add(S.cross(w, hn), S.cross(lin, hf)), S.cross(w, hf)))
        Bm = S.skew(mc)
        Cm = [[m if a == b else g.const(0.0) for b in range(3)] for a in range(3)]
        IA.append([A, Bm, Cm])
        Rs.append(R)
        rs.append(r)
        vs.append((w, lin))
        cs.append(c)
    U: list[tuple[Vec, Vec]] = [(zero, zero)] * n
    D, u = [g.const(1.0)] * n, [g.const(0.0)] * n
    for i in range(n - 1, -1, -1):
        A, Bm, Cm = IA[i]
        ax = P.vec("u", i)
        pn, pf = pA[i]
        if ch.kind[i] == 0:
            Ui = (S.matvec(A, ax), S.tmatvec(Bm, ax))
            ui = (tau[i] - traced_friction(g, P, i, qd[i])) - S.dot(ax, pn)
        else:
            Ui = (S.matvec(Bm, ax), S.matvec(Cm, ax))
            ui = (tau[i] - traced_friction(g, P, i, qd[i])) - S.dot(ax, pf)
        Di = S.dot(ax, Ui[0] if ch.kind[i] == 0 else Ui[1]) + arm[i]
        U[i], D[i], u[i] = Ui, Di, ui
        if i == 0:
            break
        # articulated inertia and bias force passed to the parent: Ia = I - U Uᵀ / D,
        # pa = pA + Ia c + U u / D, then rotated (R · Rᵀ) and shifted to the parent origin:
        # A' = A - B [r] + [r] Bᵀ - [r] C [r], B' = B + [r] C, C' = C
        inv = 1.0 / Di
        Un, Uf = Ui
        Un_s, Uf_s = S.scale(inv, Un), S.scale(inv, Uf)
        A = S.symmetric(S.msub(A, S.outer(Un, Un_s)))
        Bm = S.msub(Bm, S.outer(Un, Uf_s))
        Cm = S.symmetric(S.msub(Cm, S.outer(Uf, Uf_s)))
        cn, cf = cs[i]
        k = ui * inv
        pa_n = S.add(S.add(pn, S.add(S.matvec(A, cn), S.matvec(Bm, cf))), S.scale(k, Un))
        pa_f = S.add(S.add(pf, S.add(S.tmatvec(Bm, cn), S.matvec(Cm, cf))), S.scale(k, Uf))
        R, r = Rs[i], rs[i]
        Rt = S.transpose(R)
        A1 = S.symmetric(S.matmul(R, S.matmul(A, Rt)))
        B1 = S.matmul(R, S.matmul(Bm, Rt))
        C1 = S.symmetric(S.matmul(R, S.matmul(Cm, Rt)))
        rx = S.skew(r)
        rC = S.matmul(rx, C1)
        A2 = S.symmetric(S.msub(S.madd(S.msub(A1, S.matmul(B1, rx)), S.matmul(rx, S.transpose(B1))),
                                S.matmul(rC, rx)))
        Ap, Bp, Cp = IA[i - 1]
        IA[i - 1] = [S.symmetric(S.madd(Ap, A2)), S.madd(Bp, S.madd(B1, rC)), S.symmetric(S.madd(Cp, C1))]
        ff = S.matvec(R, pa_f)
        fn = S.add(S.matvec(R, pa_n), S.cross(r, ff))
        qn, qf = pA[i - 1]
        pA[i - 1] = (S.add(qn, fn), S.add(qf, ff))
    a0 = P.vec("a0")
    outs: list[Sym] = []
    aw, al = zero, a0
    for i in range(n):
        R, r = Rs[i], rs[i]
        cn, cf = cs[i]
        bn = S.add(S.tmatvec(R, aw), cn)
        bf = S.add(S.tmatvec(R, S.sub(al, S.cross(r, aw))), cf)
        Un, Uf = U[i]
        acc = (u[i] - (S.dot(Un, bn) + S.dot(Uf, bf))) / D[i]
        ax = P.vec("u", i)
        if ch.kind[i] == 0:
            bn = S.add(bn, S.scale(acc, ax))
        else:
            bf = S.add(bf, S.scale(acc, ax))
        aw, al = bn, bf
        outs.append(acc)
    dmin = D[0]
    for d in D[1:]:
        dmin = g.where("<", dmin, d, dmin, d)
    outs.append(dmin)
    return g, P, 4 * n, outs


def rnea(ch: Chain, src: dict[str, FloatArray]) -> tuple[Graph, Params, int, list[Sym]]:
    """Newton-Euler: ``τ = M(q) qdd + h(q, qd) + g(q) + F(qd)`` with armature; X rows q, qd, qdd.
    Friction ``F`` (:func:`friction`) reads its own parameters (``visc, cpos, cneg``), which are
    zeroed when it is off.

    In joint frames, body ``i``'s inertial force and moment about its joint origin are
    ``f = m a + dw × mc + w × (w × mc)`` and ``n = Io dw + w × Io w + mc × a``, with ``a``
    the origin's linear acceleration (gravity folded in as the base's ``a0``).
    """
    n = ch.n
    g, P, (q, qd, qdd) = start(ch, src, 3)
    zero = [g.const(0.0)] * 3
    w, dw, a = zero, zero, P.vec("a0")
    Rs, rs, fs, ns = [], [], [], []
    for i in range(n):
        R, r = joint_pose(g, P, ch, i, q[i])
        ax = P.vec("u", i)
        a = S.tmatvec(R, S.add(a, S.add(S.cross(dw, r), S.cross(w, S.cross(w, r)))))
        w = S.tmatvec(R, w)
        dw = S.tmatvec(R, dw)
        s = S.scale(qd[i], ax)
        if ch.kind[i] == 0:
            dw = S.add(dw, S.add(S.cross(w, s), S.scale(qdd[i], ax)))
            w = S.add(w, s)
        else:
            a = S.add(a, S.add(S.scale(g.const(2.0), S.cross(w, s)), S.scale(qdd[i], ax)))
        Io, mc, m = body_inertia(P, i)
        f = S.add(S.add(S.scale(m, a), S.cross(dw, mc)), S.cross(w, S.cross(w, mc)))
        nn = S.add(S.add(S.matvec(Io, dw), S.cross(w, S.matvec(Io, w))), S.cross(mc, a))
        Rs.append(R)
        rs.append(r)
        fs.append(f)
        ns.append(nn)
    outs: list[Sym] = []
    for i in range(n - 1, -1, -1):
        if i < n - 1:
            fc = S.matvec(Rs[i + 1], fs[i + 1])
            ns[i] = S.add(ns[i], S.add(S.matvec(Rs[i + 1], ns[i + 1]), S.cross(rs[i + 1], fc)))
            fs[i] = S.add(fs[i], fc)
        ax = P.vec("u", i)
        t = (S.dot(ax, ns[i] if ch.kind[i] == 0 else fs[i]) + P("arm", i) * qdd[i]
             + traced_friction(g, P, i, qd[i]))
        outs.append(t)
    return g, P, 3 * n, outs[::-1]




def crba(ch: Chain, src: dict[str, FloatArray]) -> tuple[Graph, Params, int, list[Sym]]:
    """Composite-rigid-body mass matrix with armature on the diagonal; X rows q.

    Composite ``i`` (bodies ``i..n-1``) is kept in frame ``i`` as its mass, first moment ``h``
    and rotational inertia ``Io`` about the joint origin.  Its spatial momentum at a unit
    rate of joint ``i`` is ``(Io u, u × h)`` (revolute) or ``(h × u, m u)`` (prismatic);
    carried down the chain as a force, its projection on joint ``j``'s axis is ``M[i, j]``.
    Moving a composite to the parent frame: ``h' = R h + m r`` and
    ``Io' = R Io Rᵀ + m (|r|² 1 - r rᵀ) + 2 (r·R h) 1 - r (R h)ᵀ - (R h) rᵀ``.
    """
    n = ch.n
    g, P, (q,) = start(ch, src, 1)
    poses = [joint_pose(g, P, ch, i, q[i]) for i in range(n)]
    comp: list[tuple[Sym, Vec, Mat]] = []
    for i in range(n):
        Io, mc, m = body_inertia(P, i)
        comp.append((m, mc, Io))
    M: dict[tuple[int, int], Sym] = {}
    for i in range(n - 1, -1, -1):
        m, h, Io = comp[i]
        u = P.vec("u", i)
        fn, ff = (S.matvec(Io, u), S.cross(u, h)) if ch.kind[i] == 0 else (S.cross(h, u), S.scale(m, u))
        M[i, i] = S.dot(u, fn if ch.kind[i] == 0 else ff) + P("arm", i)
        for j in range(i - 1, -1, -1):
            R, r = poses[j + 1]
            ff = S.matvec(R, ff)
            fn = S.add(S.matvec(R, fn), S.cross(r, ff))
            M[i, j] = S.dot(P.vec("u", j), fn if ch.kind[j] == 0 else ff)
        if i == 0:
            break
        R, r = poses[i]
        hR = S.matvec(R, h)
        rr, rh = S.dot(r, r), S.dot(r, hR)
        rot = S.matmul(R, S.matmul(Io, S.transpose(R)))
        shifted = [[rot[a][b] + m * ((rr if a == b else 0.0) - r[a] * r[b])
                    + ((2.0 * rh if a == b else 0.0) - (r[a] * hR[b] + hR[a] * r[b])) for b in range(3)]
                   for a in range(3)]
        mp, hp, Ip = comp[i - 1]
        comp[i - 1] = (mp + m, S.add(hp, S.add(hR, S.scale(m, r))), S.symmetric(S.madd(Ip, shifted)))
    return g, P, n, [M[max(a, b), min(a, b)] for a in range(n) for b in range(n)]


def frames(ch: Chain, src: dict[str, FloatArray]) -> tuple[Graph, Params, int, list[Sym]]:
    """World pose of every joint frame after its motion; X rows q.  Per joint 12 outputs:
    the rotation (row-major) and the origin, ``Rw_i = Rw_{i-1} R_i``, ``o_i = o_{i-1} + Rw_{i-1} r_i``."""
    g, P, (q,) = start(ch, src, 1)
    Rw, ow = P.mat("bR"), P.vec("bp")
    outs: list[Sym] = []
    for i in range(ch.n):
        R, r = joint_pose(g, P, ch, i, q[i])
        ow = S.add(ow, S.matvec(Rw, r))
        Rw = S.matmul(Rw, R)
        outs += [Rw[a][b] for a in range(3) for b in range(3)] + ow
    return g, P, ch.n, outs


def jacobian(ch: Chain, src: dict[str, FloatArray]) -> tuple[Graph, Params, int, list[Sym]]:
    """Geometric Jacobian of the end-effector at its origin, world axes; X rows q.  Outputs
    ``6 × n`` row-major: the linear rows, then the angular.  Joint ``i``'s column is
    ``(z_i × (p - o_i), z_i)`` (revolute) or ``(z_i, 0)`` (prismatic), ``z_i = Rw_i u_i``, and
    zero past the end-effector's link; ``p = o_e + Rw_e ep`` (the base's pose when it sits on no joint)."""
    g, P, (q,) = start(ch, src, 1)
    Rw, ow = P.mat("bR"), P.vec("bp")
    z: list[Vec] = []
    o: list[Vec] = []
    p = S.add(S.matvec(Rw, P.vec("ep")), ow)
    for i in range(ch.n):
        R, r = joint_pose(g, P, ch, i, q[i])
        ow = S.add(ow, S.matvec(Rw, r))
        Rw = S.matmul(Rw, R)
        z.append(S.matvec(Rw, P.vec("u", i)))
        o.append(ow)
        if i == ch.ee_link:
            p = S.add(ow, S.matvec(Rw, P.vec("ep")))
    zero = g.const(0.0)
    columns = [([zero] * 6 if i > ch.ee_link else
                [*S.cross(z[i], S.sub(p, o[i])), *z[i]] if ch.kind[i] == 0 else [*z[i], zero, zero, zero])
               for i in range(ch.n)]
    return g, P, ch.n, [columns[i][row] for row in range(6) for i in range(ch.n)]


TRACERS = {"aba": aba, "rnea": rnea, "crba": crba, "frames": frames, "jacobian": jacobian}

JACOBI_SWEEPS = 6  # one-sided Jacobi on three rows: quadratic convergence, off-orthogonality ~1e-16 after 4-5


def pinv(n: int) -> tuple[Graph, Params, int, list[Sym]]:
    """The pseudo-inverse of a 3 × n matrix (n >= 3) by one-sided Jacobi rotations of its rows;
    X rows: the matrix's three rows.  Outputs ``J⁺`` (n × 3, row-major), the singular values (3,
    descending) and the largest off-orthogonality ``|w_i·w_j| / (|w_i| |w_j|)`` of the rotated
    rows (how far from converged).  The rotations ``Q`` make the rows ``W = Q J`` orthogonal, so
    ``J = Qᵀ Σ Vᵀ`` with ``σ_i = |w_i|``, ``v_i = w_i / σ_i``, and ``J⁺ = Σ_i w_iᵀ q_i / σ_i²``
    over the ``σ_i`` above ``1e-15 σ_max`` (numpy's ``pinv`` drops the others too)."""
    g = S.Graph()
    P = Params(g, {})
    W = [[g.name(f"x{r * n + k}") for k in range(n)] for r in range(3)]
    one, zero = g.const(1.0), g.const(0.0)
    Q = [[one if a == b else zero for b in range(3)] for a in range(3)]
    pairs = ((0, 1), (0, 2), (1, 2))
    for _ in range(JACOBI_SWEEPS):
        for i, j in pairs:
            a, b, c = S.dot(W[i], W[i]), S.dot(W[j], W[j]), S.dot(W[i], W[j])
            safe = g.where("==", c, 0.0, one, c)
            zeta = (b - a) / (2.0 * safe)
            t0 = one / (g.where("<", zeta, 0.0, -zeta, zeta) + g.sqrt(1.0 + zeta * zeta))
            t = g.where("==", c, 0.0, zero, g.where("<", zeta, 0.0, -t0, t0))  # tan of the angle that zeroes c
            cs = one / g.sqrt(1.0 + t * t)
            sn = cs * t
            W[i], W[j] = [cs * x - sn * y for x, y in zip(W[i], W[j], strict=True)], \
                [sn * x + cs * y for x, y in zip(W[i], W[j], strict=True)]
            Q[i], Q[j] = [cs * x - sn * y for x, y in zip(Q[i], Q[j], strict=True)], \
                [sn * x + cs * y for x, y in zip(Q[i], Q[j], strict=True)]
    norm2 = [S.dot(w, w) for w in W]
    off = zero
    for i, j in pairs:
        d = g.sqrt(norm2[i] * norm2[j])
        rel = S.dot(W[i], W[j]) / g.where("==", d, 0.0, one, d)
        off = g.where("<", off, rel * rel, rel * rel, off)
    rows = [(norm2[r], W[r], Q[r]) for r in range(3)]
    for i, j in ((0, 1), (1, 2), (0, 1)):  # sort by |w| descending: compare and swap
        (ni, wi, qi), (nj, wj, qj) = rows[i], rows[j]

        def pick(x: Sym, y: Sym, ni: Sym = ni, nj: Sym = nj) -> Sym:
            return g.where("<", ni, nj, y, x)

        rows[i] = (pick(ni, nj), [pick(x, y) for x, y in zip(wi, wj, strict=True)],
                   [pick(x, y) for x, y in zip(qi, qj, strict=True)])
        rows[j] = (pick(nj, ni), [pick(y, x) for x, y in zip(wi, wj, strict=True)],
                   [pick(y, x) for x, y in zip(qi, qj, strict=True)])
    s = [g.sqrt(r[0]) for r in rows]
    inv2 = [g.where("<", 1e-15 * s[0], s[r], one / rows[r][0], zero) for r in range(3)]
    J_plus = [S.dot([rows[r][1][k] * inv2[r] for r in range(3)], [rows[r][2][col] for r in range(3)])
              for k in range(n) for col in range(3)]
    return g, P, 3 * n, [*J_plus, *s, g.sqrt(off)]


MATRIX_TRACERS = {"pinv": pinv}  # kernels on matrices, not on a chain
