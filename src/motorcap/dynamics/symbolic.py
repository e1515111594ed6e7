"""A tiny tracer that turns scalar arithmetic into straight-line Python source.

:class:`Graph` hands out :class:`Sym` values; arithmetic on them records one
assignment per operation, folds constants (``0·x = 0``, ``1·x = x``, ``x + 0 = x``)
and reuses identical sub-expressions.  Running an algorithm written for floats on
``Sym`` values therefore yields its code specialised to a robot's structure:
the multiplications by the zeros and ones of its joint placements vanish.

``0·x`` is folded to ``0`` even where ``x`` could be NaN or inf: the folded zeros are
structural (a joint placement's zero entries), and non-finite states are caught by
the callers' own checks.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

_NAME = re.compile(r"[A-Za-z_][A-Za-z_0-9]*")


def identifiers(text: str) -> set[str]:
    """The names a line of code mentions."""
    return set(_NAME.findall(text))


class Sym:
    """A scalar of a :class:`Graph`: a constant (``const`` set) or a named variable."""

    __slots__ = ("const", "g", "text")

    def __init__(self, g: Graph, text: str, const: float | None = None) -> None:
        self.g, self.text, self.const = g, text, const

    def __add__(self, o: Sym | float) -> Sym:
        return self.g.binary("+", self, o)

    def __radd__(self, o: float) -> Sym:
        return self.g.binary("+", o, self)

    def __sub__(self, o: Sym | float) -> Sym:
        return self.g.binary("-", self, o)

    def __rsub__(self, o: float) -> Sym:
        return self.g.binary("-", o, self)

    def __mul__(self, o: Sym | float) -> Sym:
        return self.g.binary("*", self, o)

    def __rmul__(self, o: float) -> Sym:
        return self.g.binary("*", o, self)

    def __truediv__(self, o: Sym | float) -> Sym:
        return self.g.binary("/", self, o)

    def __rtruediv__(self, o: float) -> Sym:
        return self.g.binary("/", o, self)

    def __neg__(self) -> Sym:
        return self.g.binary("-", 0.0, self)


class Graph:
    """Records the assignments of one straight-line function body."""

    def __init__(self, prefix: str = "t") -> None:
        self.lines: list[tuple[str, str]] = []  # (variable, expression)
        self._seen: dict[tuple[str, str, str], Sym] = {}
        self._consts: dict[float, Sym] = {}
        self._prefix = prefix
        self._count = 0

    def const(self, x: float) -> Sym:
        x = float(x) + 0.0  # no signed zeros
        if x not in self._consts:
            self._consts[x] = Sym(self, repr(x) if x >= 0 else f"({x!r})", x)
        return self._consts[x]

    def lift(self, x: Sym | float) -> Sym:
        return x if isinstance(x, Sym) else self.const(x)

    def name(self, text: str) -> Sym:
        """A variable defined by the caller's own line(s)."""
        return Sym(self, text)

    def assign(self, expr: str) -> Sym:
        """A new variable holding the raw expression ``expr``."""
        v = Sym(self, f"{self._prefix}{self._count}")
        self._count += 1
        self.lines.append((v.text, expr))
        return v

    def body(self, outputs: Sequence[tuple[str, Sym]]) -> list[str]:
        """The assignments that ``outputs`` (target text, value) need, in order, then the outputs."""
        live = {v.text for _, v in outputs}
        keep = []
        for name, expr in reversed(self.lines):
            if name in live:
                keep.append(f"{name} = {expr}")
                live.update(identifiers(expr))
        return keep[::-1] + [f"{target} = {v.text}" for target, v in outputs]

    def binary(self, op: str, a: Sym | float, b: Sym | float) -> Sym:
        x, y = self.lift(a), self.lift(b)
        if x.const is not None and y.const is not None:
            if op == "/" and y.const == 0.0:
                raise ZeroDivisionError("constant division by zero")
            return self.const({"+": x.const + y.const, "-": x.const - y.const, "*": x.const * y.const,
                               "/": x.const / (y.const or 1.0)}[op])
        if op == "+":
            if x.const == 0.0:
                return y
            if y.const == 0.0:
                return x
        elif op == "-":
            if y.const == 0.0:
                return x
        elif op == "*":
            if x.const == 0.0 or y.const == 0.0:
                return self.const(0.0)
            if x.const == 1.0:
                return y
            if y.const == 1.0:
                return x
            if x.const == -1.0:
                return -y
            if y.const == -1.0:
                return -x
        elif op == "/" and y.const == 1.0:
            return x
        if op in "+*" and x.text > y.text:
            x, y = y, x
        key = (op, x.text, y.text)
        if key not in self._seen:
            left = "" if (op == "-" and x.const == 0.0) else x.text
            self._seen[key] = self.assign(f"{left} {op} {y.text}".strip())
        return self._seen[key]


Vec = list[Sym]
Mat = list[list[Sym]]


def dot(a: Sequence[Sym | float], b: Sequence[Sym | float]) -> Sym:
    g = next(x.g for x in (*a, *b) if isinstance(x, Sym))
    out = g.const(0.0)
    for x, y in zip(a, b, strict=True):
        out = out + g.lift(x) * y
    return out


def cross(a: Vec, b: Vec) -> Vec:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def add(a: Vec, b: Vec) -> Vec:
    return [x + y for x, y in zip(a, b, strict=True)]


def sub(a: Vec, b: Vec) -> Vec:
    return [x - y for x, y in zip(a, b, strict=True)]


def scale(k: Sym, a: Vec) -> Vec:
    return [k * x for x in a]


def matvec(M: Mat, v: Vec) -> Vec:
    return [dot(row, v) for row in M]


def tmatvec(M: Mat, v: Vec) -> Vec:
    """``Mᵀ v``."""
    return [dot([M[0][j], M[1][j], M[2][j]], v) for j in range(3)]


def matmul(A: Mat, B: Mat) -> Mat:
    return [[dot(A[i], [B[0][j], B[1][j], B[2][j]]) for j in range(3)] for i in range(3)]


def madd(A: Mat, B: Mat) -> Mat:
    return [add(a, b) for a, b in zip(A, B, strict=True)]


def msub(A: Mat, B: Mat) -> Mat:
    return [sub(a, b) for a, b in zip(A, B, strict=True)]


def outer(a: Vec, b: Vec) -> Mat:
    return [[x * y for y in b] for x in a]


def transpose(A: Mat) -> Mat:
    return [[A[j][i] for j in range(3)] for i in range(3)]


def skew(r: Vec) -> Mat:
    z = r[0].g.const(0.0)
    return [[z, -r[2], r[1]], [r[2], z, -r[0]], [-r[1], r[0], z]]


def symmetric(f: Mat) -> Mat:
    """The symmetric matrix with ``f``'s upper triangle (the lower one is not used)."""
    return [[f[min(i, j)][max(i, j)] for j in range(3)] for i in range(3)]
