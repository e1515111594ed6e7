"""A root of a scalar function inside a bracket, without importing ``scipy.optimize`` (0.35-0.6 s
at start-up, where the model budget of a report needs a few dozen roots)."""

from __future__ import annotations

import math
from collections.abc import Callable


def bracketed_root(f: Callable[[float], float], a: float, b: float, *, xtol: float = 2e-12, rtol: float = 8.9e-16,
                   maxiter: int = 200) -> float:
    """An ``x`` in ``[a, b]`` with ``f(x) = 0``, given ``f(a)`` and ``f(b)`` of opposite signs (or
    one of them 0), to within ``xtol + rtol |x|``.

    The Illinois variant of regula falsi (the end that stays has its value halved, so both ends
    move in), with a bisection whenever a step fails to halve the bracket: superlinear on smooth
    functions, never slower than bisection.  Raises ValueError when ``[a, b]`` brackets no sign
    change or ``f`` is not finite at an end."""
    fa, fb = f(a), f(b)
    if not (math.isfinite(fa) and math.isfinite(fb)):
        raise ValueError(f"f is not finite at the ends of the bracket ({fa}, {fb})")
    if fa == 0.0:
        return a
    if fb == 0.0:
        return b
    if (fa > 0.0) == (fb > 0.0):
        raise ValueError(f"f({a}) = {fa} and f({b}) = {fb} have the same sign")
    kept = 0  # which end stayed on the last step: -1 a, +1 b
    ga, gb = fa, fb  # the true values at the ends (fa, fb are scaled down by Illinois)
    c = 0.5 * (a + b)
    for _ in range(maxiter):
        width = abs(b - a)
        c = (a * fb - b * fa) / (fb - fa)
        if not min(a, b) < c < max(a, b):
            c = 0.5 * (a + b)
        for _step in range(2):  # the false-position point, then a bisection if it did not halve the bracket
            fc = f(c)
            if fc == 0.0:
                return c
            if (fc > 0.0) == (gb > 0.0):  # the root lies between a and c
                b, fb, gb = c, fc, fc
                if kept == -1:
                    fa *= 0.5
                kept = -1
            else:
                a, fa, ga = c, fc, fc
                if kept == 1:
                    fb *= 0.5
                kept = 1
            if abs(b - a) <= 0.5 * width:
                break
            c, kept = 0.5 * (a + b), 0
        if abs(b - a) <= xtol + rtol * abs(c):
            return a if abs(ga) < abs(gb) else b
    return c
