"""From a chain to straight-line code: parameters, folding, sines and cosines, source text.

The generated kernels (:mod:`motorcap.dynamics.algorithms`) are traced over a
:class:`~motorcap.dynamics.symbolic.Graph`.  This module holds what every algorithm shares:

* the parameter arrays of a chain (:func:`sources`) and the rule that folds an entry into the
  code (0 and ±1 become constants; rotation and axis entries within 1e-15 of them count as
  exact, since ``cos 90°`` is 6e-17 in floating point, which changes the model by less than
  the round-off of the algorithm);
* :class:`Params`, which hands a tracer either such a constant or a slot of the run-time
  parameter vector ``P``;
* :func:`sincos` (fdlibm's polynomials after a Cody-Waite reduction, within 2 ulp of libm,
  because libm calls do not vectorise) and :func:`joint_pose`, the one joint transform;
* :func:`function`, the numba ``cfunc`` source of one kernel, signature
  ``void(double *P, double *W)``: ``W`` (rows, LANES) holds the lane inputs and, in the rows
  after them, the outputs.  One buffer for both lets the compiler prove that stores do not
  alias loads (it vectorises nothing otherwise).

The gravity ``a0`` and the motor inertia ``arm`` fold only when exactly 0 (never ±1), so the
same compiled code serves ``gravity=False`` and ``motor_inertia=False``: their slots of ``P``
are set to 0 (:meth:`Params.zeroed`), no term is computed and cancelled.
"""

from __future__ import annotations

from importlib import metadata

import numpy as np
from numpy.typing import NDArray

from motorcap.dynamics import symbolic as S
from motorcap.dynamics.chain import Chain
from motorcap.dynamics.symbolic import Graph, Mat, Sym, Vec, identifiers

VERSION = metadata.version("motorcap")
LANES = 8  # states per call: one AVX-512 register of doubles, two AVX2 ones
FloatArray = NDArray[np.float64]
Slot = tuple[str, tuple[int, ...]]

_SNAP = 1e-15
_SNAPPED = ("R", "u", "bR")  # rotations and unit axes: entries within 1e-15 of 0/±1 count as exact
_ZERO_ONLY = ("a0", "arm")  # switched off at run time by zeroing their slots: never folded to ±1
# fdlibm k_sin.c / k_cos.c on [-π/4, π/4], and π/2 in three parts (Cody-Waite)
_SIN = (-1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04,
        2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10)
_COS = (4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05,
        -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11)
_PIO2 = (1.57079632673412561417e+00, 6.07710050630396597660e-11, 2.02226624879595063154e-21)


def sources(ch: Chain) -> dict[str, FloatArray]:
    """The arrays the kernels read their parameters from, per joint/body ``i`` first.

    ``Io`` is each body's rotational inertia about its joint origin, ``mc`` its first
    moment (mass × centre of mass), ``a0`` the base's acceleration (``-g``, base frame),
    ``bR, bp`` the base's pose in the world.
    """
    m, c = ch.mass, ch.com
    Io = ch.inertia + m[:, None, None] * (np.einsum("ij,ij->i", c, c)[:, None, None] * np.eye(3)
                                          - np.einsum("ij,ik->ijk", c, c))
    return {"R": ch.place_R, "p": ch.place_p, "u": ch.axis, "Io": Io, "mc": m[:, None] * c, "m": m,
            "a0": -(ch.base_R.T @ ch.gravity), "arm": ch.armature, "bR": ch.base_R, "bp": ch.base_p}


def folded(name: str, x: float) -> float | None:
    """The constant a parameter entry folds into, or None when it stays a slot of ``P``."""
    for c in (0.0,) if name in _ZERO_ONLY else (0.0, 1.0, -1.0):
        if x == c or (name in _SNAPPED and abs(x - c) < _SNAP):
            return c
    return None


_FOLD_CODE: dict[float | None, int] = {0.0: 0, 1.0: 1, -1.0: 2}


def structure(ch: Chain, src: dict[str, FloatArray]) -> bytes:
    """What the generated code depends on: the joint kinds and where parameters fold."""
    codes = [np.asarray(ch.kind, dtype=np.int8).tobytes()]
    for name, a in src.items():
        codes.append(bytes(_FOLD_CODE.get(folded(name, float(x)), 3) for x in np.ravel(a)))
    return b"|".join(codes)


class Params:
    """Parameters of a kernel: 0/±1 become constants, every other entry a slot of ``P``."""

    def __init__(self, g: Graph, src: dict[str, FloatArray]) -> None:
        self.g, self.src = g, src
        self.slots: list[Slot] = []
        self._syms: dict[Slot, Sym] = {}

    def __call__(self, name: str, *index: int) -> Sym:
        key = (name, index)
        if key not in self._syms:
            c = folded(name, float(self.src[name][index]))
            if c is None:
                self.slots.append(key)
                self._syms[key] = self.g.name(f"p{len(self.slots) - 1}")
            else:
                self._syms[key] = self.g.const(c)
        return self._syms[key]

    def vec(self, name: str, *index: int) -> Vec:
        return [self(name, *index, a) for a in range(3)]

    def mat(self, name: str, *index: int) -> Mat:
        return [self.vec(name, *index, a) for a in range(3)]


def values(slots: list[Slot], src: dict[str, FloatArray], zeroed: tuple[str, ...] = ()) -> FloatArray:
    """The parameter vector ``P`` of ``slots`` (read-only), with the slots of ``zeroed`` names 0."""
    out = np.array([0.0 if name in zeroed else src[name][index] for name, index in slots] or [0.0],
                   dtype=np.float64)
    out.setflags(write=False)
    return out


def sincos(g: Graph, x: Sym) -> tuple[Sym, Sym]:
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


def joint_pose(g: Graph, P: Params, ch: Chain, i: int, q: Sym) -> tuple[Mat, Vec]:
    """``R`` (parent <- joint i) and origin ``r`` (parent frame) at joint angle/offset ``q``."""
    place_R = P.mat("R", i)
    place_p = P.vec("p", i)
    u = P.vec("u", i)
    if ch.kind[i] == 1:
        return place_R, S.add(place_p, S.scale(q, S.matvec(place_R, u)))
    s, c = sincos(g, q)
    t = 1.0 - c
    ux = S.skew(u)
    # Rodrigues: c 1 + s [u]x + (1 - c) u uᵀ; about a coordinate axis (u_a = ±1) the
    # diagonal entry c + (1 - c) is exactly 1
    rot = [[g.const(1.0) if a == b and u[a].const in (1.0, -1.0) else
            (c if a == b else g.const(0.0)) + s * ux[a][b] + t * (u[a] * u[b]) for b in range(3)] for a in range(3)]
    return S.matmul(place_R, rot), place_p


def body_inertia(P: Params, i: int) -> tuple[Mat, Vec, Sym]:
    """Rotational inertia about the joint origin, first moment ``m c`` and mass of body ``i``."""
    return S.symmetric(P.mat("Io", i)), P.vec("mc", i), P("m", i)


def start(ch: Chain, src: dict[str, FloatArray], rows: int) -> tuple[Graph, Params, list[list[Sym]]]:
    """A kernel's graph, its parameters, and its ``rows`` inputs of n joints each (rows of ``W``)."""
    g = Graph()
    return g, Params(g, src), [[g.name(f"x{k * ch.n + i}") for i in range(ch.n)] for k in range(rows)]


HEADER = f'''# motorcap {VERSION}
"""Generated by motorcap.dynamics: do not edit (rewritten whenever it differs)."""
import numpy as np
from numba import carray, cfunc, types

_SIG = types.void(types.CPointer(types.float64), types.CPointer(types.float64))
'''


def function(name: str, g: Graph, P: Params, n_in: int, outs: list[Sym]) -> str:
    """The ``cfunc`` source of a kernel reading rows ``0..n_in`` of ``W`` and writing ``outs``
    to the rows after them."""
    body = g.body([(f"W[{n_in + k}, l]", v) for k, v in enumerate(outs)])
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
