"""Forward and inverse dynamics of one robot over *lanes* of states, as generated code.

The time-domain experiment integrates hundreds of trials of the same robot in lock
step, so each call evaluates ``LANES`` states at once.  For that call this module
writes the articulated-body algorithm (forward dynamics) and Newton-Euler (inverse
dynamics) out as straight-line code, specialised to the robot's *structure*:

* every parameter that is exactly 0 or ±1 (a DH twist of ±90°, an axis along z, a
  centre of mass on an axis) is folded into the code, every other one is read from a
  parameter vector, so the same code serves the robot with any mass error;
* the body has no branches (only selects) and no memory traffic but its inputs and
  outputs, so the compiler vectorises it across the lanes (SIMD);
* sines and cosines are evaluated in the body too (fdlibm's polynomials after a
  Cody-Waite reduction, within 2 ulp of libm) because libm calls do not vectorise.

Rotation entries within 1e-15 of 0 or ±1 count as exact (``cos 90°`` is 6e-17 in
floating point): this changes the model by less than the round-off of the algorithm.

The generated module is written once per structure under the user's cache directory
(``$MOTORCAP_CACHE``, else ``$XDG_CACHE_HOME/motorcap``, else ``~/.cache/motorcap``) and
compiled by numba with its own on-disk cache.  The kernels are numba ``cfunc`` s with
the C signature ``void(double *P, double *W)``: ``P`` is the parameter vector, ``W``
(rows, LANES) holds the lane inputs and, in the rows after them, the outputs.  One
buffer for both lets the compiler prove that stores do not alias loads (it vectorises
nothing otherwise), and the C signature lets one compiled servo loop
(:mod:`motorcap.trials._servo_kernel`) call any robot's kernels.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib.util
import os
import stat
import sys
import tempfile
import warnings
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from motorcap._io import atomic_write_text
from motorcap.dynamics import _symbolic as S
from motorcap.dynamics._kernels import run_lane_kernel
from motorcap.dynamics._symbolic import Graph, Mat, Sym, Vec, identifiers
from motorcap.dynamics.chain import Chain
from motorcap.dynamics.threads import threads_for
from motorcap.exceptions import MotorcapError

_VERSION = metadata.version("motorcap")
LANES = 8  # states per call: one AVX-512 register of doubles, two AVX2 ones
FloatArray = NDArray[np.float64]

_SNAP = 1e-15
# fdlibm k_sin.c / k_cos.c on [-π/4, π/4], and π/2 in three parts (Cody-Waite)
_SIN = (-1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04,
        2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10)
_COS = (4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05,
        -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11)
_PIO2 = (1.57079632673412561417e+00, 6.07710050630396597660e-11, 2.02226624879595063154e-21)


def _sources(ch: Chain) -> dict[str, FloatArray]:
    """The arrays the kernels read their parameters from, per joint/body ``i`` first.

    ``Io`` is each body's rotational inertia about its joint origin, ``mc`` its first
    moment (mass × centre of mass), ``a0`` the base's acceleration (``-g``, base frame).
    """
    m, c = ch.mass, ch.com
    Io = ch.inertia + m[:, None, None] * (np.einsum("ij,ij->i", c, c)[:, None, None] * np.eye(3)
                                          - np.einsum("ij,ik->ijk", c, c))
    return {"R": ch.place_R, "p": ch.place_p, "u": ch.axis, "Io": Io, "mc": m[:, None] * c, "m": m,
            "a0": -(ch.base_R.T @ ch.gravity), "arm": ch.armature}


_SNAPPED = ("R", "u")  # rotations and unit axes: entries within 1e-15 of 0/±1 count as exact


def _folded(name: str, x: float) -> float | None:
    for c in (0.0, 1.0, -1.0):
        if x == c or (name in _SNAPPED and abs(x - c) < _SNAP):
            return c
    return None


_FOLD_CODE: dict[float | None, int] = {0.0: 0, 1.0: 1, -1.0: 2}


def _structure(ch: Chain, src: dict[str, FloatArray]) -> bytes:
    """What the generated code depends on: the joint kinds and where parameters fold."""
    codes = [np.asarray(ch.kind, dtype=np.int8).tobytes()]
    for name, a in src.items():
        codes.append(bytes(_FOLD_CODE.get(_folded(name, float(x)), 3) for x in np.ravel(a)))
    return b"|".join(codes)


class _Params:
    """Parameters of a kernel: 0/±1 become constants, every other entry a slot of ``P``."""

    def __init__(self, g: Graph, src: dict[str, FloatArray]) -> None:
        self.g, self.src = g, src
        self.slots: list[tuple[str, tuple[int, ...]]] = []
        self._syms: dict[tuple[str, tuple[int, ...]], Sym] = {}

    def __call__(self, name: str, *index: int) -> Sym:
        key = (name, index)
        if key not in self._syms:
            c = _folded(name, float(self.src[name][index]))
            if c is None:
                self.slots.append(key)
                self._syms[key] = self.g.name(f"p{len(self.slots) - 1}")
            else:
                self._syms[key] = self.g.const(c)
        return self._syms[key]

    def vec(self, name: str, *index: int) -> Vec:
        return [self(name, *index, a) for a in range(3)]

    def mat(self, name: str, i: int) -> Mat:
        return [self.vec(name, i, a) for a in range(3)]


def _values(slots: list[tuple[str, tuple[int, ...]]], src: dict[str, FloatArray]) -> FloatArray:
    out = np.array([src[name][index] for name, index in slots] or [0.0], dtype=np.float64)
    out.setflags(write=False)
    return out


def _sincos(g: Graph, x: Sym) -> tuple[Sym, Sym]:
    """Lines computing ``sin x, cos x`` without branches or calls but ``floor``."""
    k = g.assign(f"np.floor({x.text} * {2 / np.pi!r} + 0.5)")
    r = g.assign(f"(({x.text} - {k.text} * {_PIO2[0]!r}) - {k.text} * {_PIO2[1]!r}) - {k.text} * {_PIO2[2]!r}")
    z = g.assign(f"{r.text} * {r.text}")

    def horner(cs: tuple[float, ...]) -> str:
        out = repr(cs[-1])
        for c in reversed(cs[:-1]):
            out = f"({c!r} + {z.text} * {out})"
        return out

    sr = g.assign(f"{r.text} + {r.text} * {z.text} * {horner(_SIN)}")
    cr = g.assign(f"1.0 - 0.5 * {z.text} + {z.text} * {z.text} * {horner(_COS)}")
    j = g.assign(f"{k.text} - 4.0 * np.floor({k.text} * 0.25)")
    a, b, jt = sr.text, cr.text, j.text
    s = g.assign(f"{a} if {jt} == 0.0 else ({b} if {jt} == 1.0 else (-{a} if {jt} == 2.0 else -{b}))")
    c = g.assign(f"{b} if {jt} == 0.0 else (-{a} if {jt} == 1.0 else (-{b} if {jt} == 2.0 else {a}))")
    return s, c


def _joint_pose(g: Graph, P: _Params, ch: Chain, i: int, q: Sym) -> tuple[Mat, Vec]:
    """``R`` (parent <- joint i) and origin ``r`` (parent frame) at joint angle/offset ``q``."""
    place_R = P.mat("R", i)
    place_p = P.vec("p", i)
    u = P.vec("u", i)
    if ch.kind[i] == 1:
        return place_R, S.add(place_p, S.scale(q, S.matvec(place_R, u)))
    s, c = _sincos(g, q)
    t = 1.0 - c
    ux = S.skew(u)
    # Rodrigues: c 1 + s [u]x + (1 - c) u uᵀ; about a coordinate axis (u_a = ±1) the
    # diagonal entry c + (1 - c) is exactly 1
    rot = [[g.const(1.0) if a == b and u[a].const in (1.0, -1.0) else
            (c if a == b else g.const(0.0)) + s * ux[a][b] + t * (u[a] * u[b]) for b in range(3)] for a in range(3)]
    return S.matmul(place_R, rot), place_p


def _body_inertia(P: _Params, i: int) -> tuple[Mat, Vec, Sym]:
    """Rotational inertia about the joint origin, first moment ``m c`` and mass of body ``i``."""
    return S.symmetric(P.mat("Io", i)), P.vec("mc", i), P("m", i)


def _start(ch: Chain, src: dict[str, FloatArray], rows: int) -> tuple[Graph, _Params, list[list[Sym]]]:
    """A kernel's graph, its parameters, and its ``rows`` inputs of n joints each (rows of ``W``)."""
    g = Graph()
    return g, _Params(g, src), [[g.name(f"x{k * ch.n + i}") for i in range(ch.n)] for k in range(rows)]


def _aba(ch: Chain, src: dict[str, FloatArray]) -> tuple[Graph, _Params, int, list[tuple[str, Sym]]]:
    """Articulated-body algorithm; inputs ``X`` rows q, qd, τ (net of friction), armature."""
    n = ch.n
    g, P, (q, qd, tau, arm) = _start(ch, src, 4)
    zero = [g.const(0.0)] * 3
    Rs: list[Mat] = []
    rs: list[Vec] = []
    vs: list[tuple[Vec, Vec]] = []  # spatial velocity (angular, linear) per joint frame
    cs: list[tuple[Vec, Vec]] = []  # velocity-product acceleration
    IA: list[list[Mat]] = []  # articulated inertia blocks A, B, C
    pA: list[tuple[Vec, Vec]] = []  # articulated bias force (moment, force)
    for i in range(n):
        R, r = _joint_pose(g, P, ch, i, q[i])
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
        A, mc, m = _body_inertia(P, i)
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
            ui = tau[i] - S.dot(ax, pn)
        else:
            Ui = (S.matvec(Bm, ax), S.matvec(Cm, ax))
            ui = tau[i] - S.dot(ax, pf)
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
    outs: list[tuple[str, Sym]] = []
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
        outs.append((f"W[{4 * n + i}, l]", acc))
    dmin = D[0]
    for d in D[1:]:
        dmin = g.assign(f"{dmin.text} if {dmin.text} < {d.text} else {d.text}")
    outs.append((f"W[{5 * n}, l]", dmin))
    return g, P, 4 * n, outs


def _rnea(ch: Chain, src: dict[str, FloatArray]) -> tuple[Graph, _Params, int, list[tuple[str, Sym]]]:
    """Newton-Euler without friction: ``τ = M(q) qdd + h(q, qd) + g(q)`` with armature; X rows q, qd, qdd.

    In joint frames, body ``i``'s inertial force and moment about its joint origin are
    ``f = m a + dw × mc + w × (w × mc)`` and ``n = Io dw + w × Io w + mc × a``, with ``a``
    the origin's linear acceleration (gravity folded in as the base's ``a0``).
    """
    n = ch.n
    g, P, (q, qd, qdd) = _start(ch, src, 3)
    zero = [g.const(0.0)] * 3
    w, dw, a = zero, zero, P.vec("a0")
    Rs, rs, fs, ns = [], [], [], []
    for i in range(n):
        R, r = _joint_pose(g, P, ch, i, q[i])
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
        Io, mc, m = _body_inertia(P, i)
        f = S.add(S.add(S.scale(m, a), S.cross(dw, mc)), S.cross(w, S.cross(w, mc)))
        nn = S.add(S.add(S.matvec(Io, dw), S.cross(w, S.matvec(Io, w))), S.cross(mc, a))
        Rs.append(R)
        rs.append(r)
        fs.append(f)
        ns.append(nn)
    outs: list[tuple[str, Sym]] = []
    for i in range(n - 1, -1, -1):
        if i < n - 1:
            fc = S.matvec(Rs[i + 1], fs[i + 1])
            ns[i] = S.add(ns[i], S.add(S.matvec(Rs[i + 1], ns[i + 1]), S.cross(rs[i + 1], fc)))
            fs[i] = S.add(fs[i], fc)
        ax = P.vec("u", i)
        t = S.dot(ax, ns[i] if ch.kind[i] == 0 else fs[i]) + P("arm", i) * qdd[i]
        outs.append((f"W[{3 * n + i}, l]", t))
    return g, P, 3 * n, outs[::-1]


_HEADER = f'''# motorcap {_VERSION}
"""Generated by motorcap.dynamics.lanes: do not edit (rewritten whenever it differs)."""
import numpy as np
from numba import carray, cfunc, types

_SIG = types.void(types.CPointer(types.float64), types.CPointer(types.float64))
'''


def _function(name: str, g: Graph, P: _Params, n_in: int, outs: list[tuple[str, Sym]]) -> str:
    body = g.body(outs)
    used = identifiers(" ".join(body))
    lines = ['@cfunc(_SIG, cache=True, fastmath={"contract"}, error_model="numpy")',
             f"def {name}(p_ptr, w_ptr):",
             f"    P = carray(p_ptr, ({max(len(P.slots), 1)},))",
             f"    W = carray(w_ptr, ({n_in + len(outs)}, {LANES}))"]
    lines += [f"    p{k} = P[{k}]" for k in range(len(P.slots)) if f"p{k}" in used]
    lines.append(f"    for l in range({LANES}):")
    lines += [f"        x{k} = W[{k}, l]" for k in range(n_in) if f"x{k}" in used]
    lines += [f"        {line}" for line in body]
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class LaneKernels:
    """The compiled lane kernels of one robot and their parameter vectors.

    ``aba(P, W)``, W (5n + 1, LANES): reads rows ``q, qd, τ_net, armature`` (4n) and
    writes ``qdd`` (n) and the smallest articulated joint inertia (1; ≤ 0: invalid state).
    ``rnea(P, W)``, W (4n, LANES): reads rows ``q, qd, qdd`` (3n) and writes ``τ`` (n;
    rigid body and armature, no friction).  SI units (rad, m, s, N·m, N).
    """

    aba: Any
    aba_params: FloatArray
    rnea: Any
    rnea_params: FloatArray
    source: Path


class CacheWarning(UserWarning):
    """A generated kernel in the cache was unreadable and was rebuilt."""


def cache_dir() -> Path:
    """Where generated kernel modules live: ``$MOTORCAP_CACHE/kernels``, else
    ``$XDG_CACHE_HOME/motorcap/kernels``, else ``~/.cache/motorcap/kernels``."""
    env = os.environ.get("MOTORCAP_CACHE")
    base = Path(env) if env else Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "motorcap"
    return base / "kernels"


def _fallback_dir() -> Path:
    return Path(tempfile.gettempdir()) / f"motorcap-{os.getuid()}" / "kernels"


def unsafe_folder(folder: Path) -> str | None:
    """Why ``folder`` must not hold code motorcap imports (None when it is safe): it must be
    owned by this user and writable by nobody else; so must the folder that holds it when
    that is in the shared temp folder."""
    checks = [folder]
    if folder.parent.parent == Path(tempfile.gettempdir()):
        checks.append(folder.parent)
    for f in checks:
        try:
            st = os.lstat(f)
        except OSError as exc:
            return f"{f}: {exc.strerror}"
        if stat.S_ISLNK(st.st_mode) or not stat.S_ISDIR(st.st_mode):
            return f"{f} is not a plain folder"
        if st.st_uid != os.getuid():
            return f"{f} belongs to another user (uid {st.st_uid})"
        if st.st_mode & 0o022:
            return f"{f} is writable by others (mode {stat.S_IMODE(st.st_mode):o})"
    return None


def _private_folder(folder: Path) -> str | None:
    """Create ``folder`` (mode 700) if needed; why it cannot be used, or None."""
    try:
        folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    except OSError as exc:
        return f"{folder}: {exc.strerror}"
    return unsafe_folder(folder)


def _remove_module(path: Path) -> None:
    """A generated module and numba's cache files of it."""
    for f in [path, *path.parent.glob(f"__pycache__/{path.stem}.*")]:
        with contextlib.suppress(OSError):
            f.unlink()


def _exec(name: str, path: Path) -> Any:
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module


def _load(source: str) -> tuple[Any, Path]:
    """Import the generated ``source`` from the first safe, writable cache folder; a cached
    module that cannot be loaded (corrupt, stale numba cache) is rebuilt once, with a warning."""
    digest = hashlib.sha256(source.encode()).hexdigest()[:20]
    name = f"lanes_{digest}"
    reasons = []
    for folder in (cache_dir(), _fallback_dir()):
        problem = _private_folder(folder)
        if problem:
            reasons.append(problem)
            continue
        path = folder / f"{name}.py"
        try:
            if not path.exists() or path.read_text() != source:
                atomic_write_text(path, source)
            break
        except (OSError, UnicodeDecodeError) as exc:
            reasons.append(f"{path}: {exc}")
    else:
        raise MotorcapError("no private, writable folder for the generated kernels (" + "; ".join(reasons)
                            + "); set MOTORCAP_CACHE to a folder of your own")
    if name in sys.modules:
        return sys.modules[name], path
    try:
        return _exec(name, path), path
    except Exception as exc:  # a corrupt or stale entry: rebuild it once
        warnings.warn(f"the cached kernel {path} could not be loaded ({type(exc).__name__}); rebuilt it",
                      CacheWarning, stacklevel=2)
        _remove_module(path)
        atomic_write_text(path, source)
        try:
            return _exec(name, path), path
        except Exception as exc2:
            raise MotorcapError(f"the generated kernel {path} cannot be loaded ({type(exc2).__name__}: {exc2}); "
                                "run `motorcap cache clear` and try again") from None


def cache_entries() -> list[dict[str, Any]]:
    """The generated modules in the cache folders: path, motorcap version that wrote it, bytes
    (with numba's compiled code)."""
    out = []
    for folder in dict.fromkeys((cache_dir(), _fallback_dir())):
        for path in sorted(folder.glob("lanes_*.py")):
            try:
                first = path.read_text().splitlines()[:2]
            except (OSError, UnicodeDecodeError):
                first = []
            version = next((x.split("motorcap ", 1)[1].strip() for x in first if x.startswith("# motorcap ")),
                           "unknown")
            size = sum(f.stat().st_size for f in [path, *folder.glob(f"__pycache__/{path.stem}.*")] if f.exists())
            out.append({"path": str(path), "motorcap_version": version, "bytes": size})
    return out


def clear_cache() -> int:
    """Remove every generated module and its compiled code; returns how many modules."""
    entries = cache_entries()
    for e in entries:
        _remove_module(Path(e["path"]))
    return len(entries)


def lane_kernels(chain: Chain) -> LaneKernels:
    """The lane kernels of ``chain``: generated and compiled once per structure, so a
    robot with other masses (a mass error) reuses them with its own parameter vectors."""
    src = _sources(chain)
    key = _structure(chain, src)
    if key not in _BY_STRUCTURE:
        ga, Pa, na, oa = _aba(chain, src)
        gr, Pr, nr, orr = _rnea(chain, src)
        source = _HEADER + "\n\n" + _function("aba", ga, Pa, na, oa) + "\n\n" + _function("rnea", gr, Pr, nr, orr)
        module, path = _load(source)
        _BY_STRUCTURE[key] = (module, Pa.slots, Pr.slots, path)
    module, aba_slots, rnea_slots, path = _BY_STRUCTURE[key]
    return LaneKernels(module.aba, _values(aba_slots, src), module.rnea, _values(rnea_slots, src), path)


_BY_STRUCTURE: dict[bytes, tuple[Any, list[tuple[str, tuple[int, ...]]], list[tuple[str, tuple[int, ...]]], Path]] = {}


def _evaluate(kernel: Any, params: FloatArray, inputs: list[FloatArray], n_out: int) -> FloatArray:
    """Run a lane kernel over ``(B, n)`` inputs (padded to whole lanes); returns ``(B, n_out)``."""
    B, n = inputs[0].shape
    G = -(-B // LANES)
    W = np.zeros((G * LANES, len(inputs) * n + n_out))
    for k, x in enumerate(inputs):
        W[:B, k * n:(k + 1) * n] = x
    W = np.ascontiguousarray(W.reshape(G, LANES, -1).transpose(0, 2, 1))
    with threads_for(B):
        run_lane_kernel(kernel, params, W)
    return W.transpose(0, 2, 1).reshape(G * LANES, -1)[:B, len(inputs) * n:]


def lane_inverse_dynamics(chain: Chain, q: FloatArray, qd: FloatArray, qdd: FloatArray) -> FloatArray:
    """Joint torques (B, n) of the generated RNEA for ``(B, n)`` states: rigid body and
    armature, no friction (N·m or N).  For tests and benchmarks of the lane kernels."""
    k = lane_kernels(chain)
    return _evaluate(k.rnea, k.rnea_params, [q, qd, qdd], chain.n)


def lane_forward_dynamics(chain: Chain, q: FloatArray, qd: FloatArray, tau: FloatArray,
                          armature: FloatArray | None = None) -> FloatArray:
    """Accelerations (B, n) of the generated ABA for net torques ``tau`` (B, n), no friction;
    ``armature`` (B, n) defaults to the chain's.  NaN where an articulated inertia is not positive."""
    k = lane_kernels(chain)
    arm = np.broadcast_to(chain.armature if armature is None else armature, q.shape)
    out = _evaluate(k.aba, k.aba_params, [q, qd, tau, arm], chain.n + 1)
    qdd = out[:, :-1].copy()
    qdd[~(out[:, -1] > 0)] = np.nan
    return qdd
