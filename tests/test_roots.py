"""motorcap.roots against scipy.optimize.brentq (the root finder it replaces at start-up)."""

from __future__ import annotations

import math

import pytest
from scipy.optimize import brentq

from motorcap.roots import bracketed_root

CASES = {
    "cubic": (lambda x: x**3 - 2 * x - 5, 2.0, 3.0),
    "Dottie": (lambda x: math.cos(x) - x, 0.0, 1.0),
    "exponential": (lambda x: math.exp(x) - 1e-3, -20.0, 5.0),
    "steep step": (lambda x: math.tanh(50 * (x - 0.123)), -1.0, 3.0),
    "square root kink": (lambda x: math.copysign(abs(x * x - 2) ** 0.5, x - math.sqrt(2)), 0.0, 2.0),
    "pole": (lambda x: 1 / (x - 0.3) if x != 0.3 else 0.0, 0.0, 0.5),
    "inverse law": (lambda x: 0.02 / x - 0.5, 1e-6, 1.0),  # a gain budget's shape
    "decreasing": (lambda x: 1.0 - x**2, 0.0, 3.0),
}


@pytest.mark.parametrize("name", list(CASES))
def test_the_root_is_brentqs(name):
    f, a, b = CASES[name]
    xtol, rtol = 1e-15, 1e-13
    mine, ref = bracketed_root(f, a, b, xtol=xtol, rtol=rtol), brentq(f, a, b, xtol=xtol, rtol=rtol)
    assert abs(mine - ref) <= 2 * (xtol + rtol * abs(ref))
    assert min(a, b) <= mine <= max(a, b)


def test_a_triple_root_within_tolerance_where_brentq_gives_up():
    """(x - 1e-7)^3 on [-1, 1]: brentq stops after 100 iterations; bisection's guarantee holds."""
    root = bracketed_root(lambda x: (x - 1e-7) ** 3, -1.0, 1.0, xtol=1e-15, rtol=1e-13)
    assert root == pytest.approx(1e-7, abs=1e-12)


def test_ends_and_refusals():
    assert bracketed_root(lambda x: x - 2.0, 2.0, 5.0) == 2.0
    assert bracketed_root(lambda x: x - 5.0, 2.0, 5.0) == 5.0
    with pytest.raises(ValueError, match="same sign"):
        bracketed_root(lambda x: x * x + 1, -1.0, 1.0)
    with pytest.raises(ValueError, match="not finite"):
        bracketed_root(lambda x: math.nan if x < 0 else x, -1.0, 1.0)
