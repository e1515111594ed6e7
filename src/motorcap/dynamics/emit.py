"""From a chain to straight-line code: parameters, folding, sines and cosines, LLVM IR.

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
* :func:`function`, the LLVM IR of one kernel, signature ``void(double *P, double *W)``:
  ``W`` (rows, LANES) holds the lane inputs and, in the rows after them, the outputs; every
  variable is one ``<LANES x double>`` SIMD value (:mod:`motorcap.dynamics.native` compiles it).

The gravity ``a0``, the motor inertia ``arm`` and the friction (:data:`FRICTION`) fold only
when exactly 0 (never ±1), so the same compiled code serves ``gravity=False``,
``motor_inertia=False`` and ``friction=False``: their slots of ``P`` are set to 0
(:meth:`motorcap.dynamics.lanes.Kernel.zeroed`), no term is computed and cancelled.
"""

from __future__ import annotations

import struct

import numpy as np
from numpy.typing import NDArray

from motorcap import __version__
from motorcap.dynamics import symbolic as S
from motorcap.dynamics.chain import Chain
from motorcap.dynamics.symbolic import Graph, Mat, Sym, Vec

VERSION = __version__
LANES = 8  # states per call: one AVX-512 register of doubles, two AVX2 ones
FloatArray = NDArray[np.float64]
Slot = tuple[str, tuple[int, ...]]

_SNAP = 1e-15
_SNAPPED = ("R", "u", "bR")  # rotations and unit axes: entries within 1e-15 of 0/±1 count as exact
FRICTION = ("visc", "cpos", "cneg")  # the Newton-Euler kernel's friction: zeroed when friction is off
_ZERO_ONLY = ("a0", "arm", *FRICTION)  # switched off at run time by zeroing their slots: never folded to ±1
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
    ``bR, bp`` the base's pose in the world, ``ep`` the end-effector's origin in its link's frame.
    """
    m, c = ch.mass, ch.com
    Io = ch.inertia + m[:, None, None] * (np.einsum("ij,ij->i", c, c)[:, None, None] * np.eye(3)
                                          - np.einsum("ij,ik->ijk", c, c))
    return {"R": ch.place_R, "p": ch.place_p, "u": ch.axis, "Io": Io, "mc": m[:, None] * c, "m": m,
            "a0": -(ch.base_R.T @ ch.gravity), "arm": ch.armature, "bR": ch.base_R, "bp": ch.base_p,
            "visc": ch.viscous, "cpos": ch.coulomb_pos, "cneg": ch.coulomb_neg, "ep": ch.ee_p}


_FOLD_CODE: dict[float, int] = {0.0: 0, 1.0: 1, -1.0: 2}
_FOLDED = (0.0, 1.0, -1.0, None)  # by code


def _codes(x: FloatArray, snapped: NDArray[np.bool_], zero_only: NDArray[np.bool_]) -> NDArray[np.uint8]:
    """The fold codes of the entries ``x`` (see :func:`fold_codes`), with per entry whether it
    snaps (within 1e-15) and whether it folds only at 0."""
    codes = np.full(x.shape, 3, dtype=np.uint8)
    for c in (0.0, 1.0, -1.0):  # at most one matches
        hit = (x == c) | (snapped & (np.abs(x - c) < _SNAP))
        if c:
            hit &= ~zero_only
        codes[hit] = _FOLD_CODE[c]
    return codes


def fold_codes(name: str, a: FloatArray) -> NDArray[np.uint8]:
    """Where the entries of the parameter array ``name`` fold, as codes: 0, 1, 2 for the
    constants 0, 1, -1, 3 for a slot of ``P``.  Exactly ±1 and 0 fold; rotation and axis entries
    (:data:`_SNAPPED`) within 1e-15 of them too; :data:`_ZERO_ONLY` names only at 0."""
    x = np.ravel(np.asarray(a, dtype=np.float64))
    return _codes(x, np.full(x.shape, name in _SNAPPED), np.full(x.shape, name in _ZERO_ONLY))


def folded(name: str, x: float) -> float | None:
    """The constant one parameter entry folds into, or None when it stays a slot of ``P``."""
    return _FOLDED[int(fold_codes(name, np.array([x]))[0])]


def structure(ch: Chain, src: dict[str, FloatArray]) -> bytes:
    """What the generated code depends on: the joint kinds, the end-effector's link and where
    parameters fold (:func:`fold_codes` of every array of ``src``, computed in one pass)."""
    flat = [np.ravel(np.asarray(a, dtype=np.float64)) for a in src.values()]
    sizes = [f.size for f in flat]
    codes = _codes(np.concatenate(flat), np.repeat([name in _SNAPPED for name in src], sizes),
                   np.repeat([name in _ZERO_ONLY for name in src], sizes))
    parts = np.split(codes, np.cumsum(sizes)[:-1])
    return b"|".join([np.asarray(ch.kind, dtype=np.int8).tobytes(), np.int64(ch.ee_link).tobytes(),
                      *(p.tobytes() for p in parts)])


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
    """``sin x, cos x`` without branches or calls but ``floor``: ``x = k π/2 + r`` with
    ``|r| <= π/4``, fdlibm's polynomials in ``r``, and the quadrant ``k mod 4`` by selects."""
    k = g.floor(x * (2 / np.pi) + 0.5)
    r = ((x - k * _PIO2[0]) - k * _PIO2[1]) - k * _PIO2[2]
    z = r * r

    def horner(cs: tuple[float, ...]) -> Sym:
        out: Sym | float = cs[-1]
        for c in reversed(cs[:-1]):
            out = c + z * out
        assert isinstance(out, Sym)
        return out

    sr = r + r * z * horner(_SIN)
    cr = (1.0 - 0.5 * z) + z * z * horner(_COS)
    j = k - 4.0 * g.floor(k * 0.25)
    s = g.where("==", j, 0.0, sr, g.where("==", j, 1.0, cr, g.where("==", j, 2.0, -sr, -cr)))
    c = g.where("==", j, 0.0, cr, g.where("==", j, 1.0, -sr, g.where("==", j, 2.0, -cr, sr)))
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


HEADER = f"""; motorcap {VERSION}
; Generated by motorcap.dynamics: do not edit (rewritten whenever it differs)."""
_ARITH = {"+": "fadd", "-": "fsub", "*": "fmul", "/": "fdiv"}


def _constant(x: float, lanes: int) -> str:
    """A vector of ``x`` in every lane, written exactly (IEEE bits in hex)."""
    bits = f"double 0x{struct.unpack('>Q', struct.pack('>d', x))[0]:016X}"
    return "<" + ", ".join([bits] * lanes) + ">"


def function(name: str, g: Graph, P: Params, n_in: int, outs: list[Sym], lanes: int = LANES) -> str:
    """The LLVM IR of a kernel ``void name(double *P, double *W)`` that reads rows ``0..n_in`` of
    ``W`` (rows, lanes) and writes ``outs`` to the rows after them: one ``<lanes x double>`` value
    per variable, IEEE arithmetic with only multiply-add contraction allowed (``contract``).
    Every lane computes the same operations in the same order, so a state's result does not
    depend on ``lanes`` beyond round-off (one lane serves calls on one state, :mod:`motorcap.dynamics._small`)."""
    lines = g.needed(outs)
    used = {a.text for _, _, args in lines for a in args} | {v.text for v in outs}
    V = f"<{lanes} x double>"  # the type of every value

    def val(x: Sym) -> str:
        return _constant(x.const, lanes) if x.const is not None else f"%{x.text}"

    body = []
    for k in range(len(P.slots)):
        if f"p{k}" in used:
            body += [f"%p{k}.a = getelementptr double, ptr %P, i64 {k}", f"%p{k}.s = load double, ptr %p{k}.a, align 8",
                     f"%p{k}.v = insertelement {V} poison, double %p{k}.s, i64 0",
                     f"%p{k} = shufflevector {V} %p{k}.v, {V} poison, <{lanes} x i32> zeroinitializer"]
    for k in range(n_in):
        if f"x{k}" in used:
            body += [f"%x{k}.a = getelementptr double, ptr %W, i64 {k * lanes}",
                     f"%x{k} = load {V}, ptr %x{k}.a, align 8"]
    for v, op, args in lines:
        a = [val(x) for x in args]
        if op in _ARITH:
            body.append(f"%{v.text} = {_ARITH[op]} contract {V} {a[0]}, {a[1]}")
        elif op == "neg":
            body.append(f"%{v.text} = fneg {V} {a[0]}")
        elif op in ("floor", "sqrt"):
            body.append(f"%{v.text} = call {V} @llvm.{op}.v{lanes}f64({V} {a[0]})")
        else:  # where< / where==
            test = "olt" if op == "where<" else "oeq"
            body += [f"%{v.text}.c = fcmp {test} {V} {a[0]}, {a[1]}",
                     f"%{v.text} = select <{lanes} x i1> %{v.text}.c, {V} {a[2]}, {V} {a[3]}"]
    for k, v in enumerate(outs):
        body += [f"%y{k}.a = getelementptr double, ptr %W, i64 {(n_in + k) * lanes}",
                 f"store {V} {val(v)}, ptr %y{k}.a, align 8"]
    return "\n".join([f"declare {V} @llvm.floor.v{lanes}f64({V})", f"declare {V} @llvm.sqrt.v{lanes}f64({V})", "",
                      f"define void @{name}(ptr noalias readonly %P, ptr noalias %W) nounwind {{", "entry:",
                      *(f"  {x}" for x in body), "  ret void", "}", ""])
