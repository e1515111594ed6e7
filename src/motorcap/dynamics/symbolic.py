"""A tiny tracer that turns scalar arithmetic into straight-line code.

:class:`Graph` hands out :class:`Sym` values; arithmetic on them records one
operation per assignment, folds constants (``0·x = 0``, ``1·x = x``, ``x + 0 = x``)
and reuses identical sub-expressions.  Running an algorithm written for floats on
``Sym`` values therefore yields its code specialised to a robot's structure:
the multiplications by the zeros and ones of its joint placements vanish.
:func:`motorcap.dynamics.emit.function` writes the recorded operations out as LLVM IR.

``0·x`` is folded to ``0`` even where ``x`` could be NaN or inf: the folded zeros are
structural (a joint placement's zero entries), and non-finite states are caught by
the callers' own checks.
"""

from __future__ import annotations

from collections.abc import Sequence

#: The operations a line may hold, with their operand counts: IEEE arithmetic, negation,
#: ``floor``, the correctly rounded ``sqrt``, and the selects ``x if a < b else y``
#: (``where<``) and ``x if a == b else y``.
OPS = {"+": 2, "-": 2, "*": 2, "/": 2, "neg": 1, "floor": 1, "sqrt": 1, "where<": 4, "where==": 4}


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


Line = tuple[Sym, str, tuple[Sym, ...]]  # (variable, operation, operands)


class Graph:
    """Records the operations of one straight-line function body."""

    def __init__(self, prefix: str = "t") -> None:
        self.lines: list[Line] = []
        self._seen: dict[tuple[str, ...], Sym] = {}
        self._consts: dict[float, Sym] = {}
        self._prefix = prefix
        self._count = 0

    def const(self, x: float) -> Sym:
        x = float(x) + 0.0  # no signed zeros
        if x not in self._consts:
            self._consts[x] = Sym(self, repr(x), x)
        return self._consts[x]

    def lift(self, x: Sym | float) -> Sym:
        return x if isinstance(x, Sym) else self.const(x)

    def name(self, text: str) -> Sym:
        """A variable the caller defines (an input or a parameter)."""
        return Sym(self, text)

    def op(self, op: str, *args: Sym | float) -> Sym:
        """The variable holding ``op`` of ``args`` (see :data:`OPS`), without folding; an
        operation already recorded on the same operands is reused."""
        assert OPS[op] == len(args), (op, args)
        xs = tuple(self.lift(a) for a in args)
        key = (op, *(x.text for x in xs))
        if key not in self._seen:
            v = Sym(self, f"{self._prefix}{self._count}")
            self._count += 1
            self.lines.append((v, op, xs))
            self._seen[key] = v
        return self._seen[key]

    def floor(self, x: Sym | float) -> Sym:
        return self.op("floor", x)

    def sqrt(self, x: Sym | float) -> Sym:
        return self.op("sqrt", x)

    def where(self, test: str, a: Sym | float, b: Sym | float, x: Sym | float, y: Sym | float) -> Sym:
        """``x if a < b else y`` (``test`` ``"<"``) or ``x if a == b else y`` (``"=="``): a select,
        false when ``a`` or ``b`` is NaN; ``x`` itself when ``x`` and ``y`` are the same."""
        if self.lift(x).text == self.lift(y).text:
            return self.lift(x)
        return self.op(f"where{test}", a, b, x, y)

    def needed(self, outputs: Sequence[Sym]) -> list[Line]:
        """The lines that ``outputs`` need, in order."""
        live = {v.text for v in outputs}
        keep = []
        for line in reversed(self.lines):
            if line[0].text in live:
                keep.append(line)
                live.update(a.text for a in line[2])
        return keep[::-1]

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
            if x.const == 0.0:
                return self.op("neg", y)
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
        return self.op(op, x, y)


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
