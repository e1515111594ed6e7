"""The few statistics motorcap needs, without importing ``scipy.stats`` (0.7 s at start-up) or
``scipy.special`` (0.2 s): the normal and Student-t quantiles and the least-squares line."""

from __future__ import annotations

import math
from statistics import NormalDist

import numpy as np
from numpy.typing import ArrayLike, NDArray

_NORMAL = NormalDist()


def normal_quantile(p: ArrayLike) -> NDArray[np.float64]:
    """The standard normal quantile (inverse CDF) of each probability in ``p`` (0 < p < 1)."""
    return np.asarray(np.frompyfunc(_NORMAL.inv_cdf, 1, 1)(np.asarray(p, dtype=np.float64)), dtype=np.float64)


def t_quantile(p: float, dof: float) -> float:
    """Student's t quantile at probability ``p`` (0 < p < 1) for ``dof`` > 0 degrees of freedom
    (nan outside those ranges).

    Newton's method, kept inside a shrinking bracket, on the probability the quantile leaves
    beyond it (``0.5 I_x(dof/2, 1/2)``, ``x = dof/(dof + t²)``) or, nearer the centre, inside
    ``±t`` (``I_{1-x}(1/2, dof/2)``): each small where it is solved for, so neither loses digits
    to cancellation.  The regularised incomplete beta function ``I`` comes from its continued
    fraction.  Agrees with ``scipy.special.stdtrit`` to about 1e-13 (tested)."""
    if not (0.0 < p < 1.0 and dof > 0.0):
        return math.nan
    if p == 0.5:
        return 0.0
    alpha = min(p, 1.0 - p)  # the tail beyond the quantile; the sign is restored at the end
    if dof == 1.0:
        t = 1.0 / math.tan(math.pi * alpha)  # Cauchy
    elif dof == 2.0:
        t = (1.0 - 2.0 * alpha) / math.sqrt(2.0 * alpha * (1.0 - alpha))
    elif dof >= 1e5:  # near the normal: Cornish-Fisher to dof^-4 leaves < 1e-15 (Abramowitz & Stegun 26.7.5)
        t = _cornish_fisher(-_NORMAL.inv_cdf(alpha), dof, 4)
    else:
        t = _t_solve(alpha, abs(2.0 * p - 1.0), dof)
    return t if p > 0.5 else -t


def _t_solve(alpha: float, central: float, dof: float) -> float:
    """The t > 0 with P(T > t) = alpha, i.e. P(|T| < t) = central = 1 - 2 alpha."""
    t = _cornish_fisher(-_NORMAL.inv_cdf(alpha), dof, 2)  # a start
    inside = alpha > 0.25  # solve for the smaller of the two probabilities
    lo, hi = 0.0, math.inf  # P(T > lo) > alpha > P(T > hi)
    log_norm = _log_gamma_ratio(0.5 * dof) - 0.5 * math.log(dof * math.pi)  # of the density
    for _ in range(200):
        t2 = t * t
        x, y = dof / (dof + t2), t2 / (dof + t2)
        excess = (central - _incomplete_beta(0.5, 0.5 * dof, y, x) if inside
                  else 0.5 * _incomplete_beta(0.5 * dof, 0.5, x, y) - alpha)  # > 0: t is too small
        if excess == 0.0:
            return t
        if excess > 0.0:
            lo = t
        else:
            hi = t
        density = math.exp(log_norm - 0.5 * (dof + 1.0) * math.log1p(t2 / dof))
        new = t + excess / (density if not inside else 2.0 * density)
        if not lo < new < hi:  # outside the bracket: bisect it (or widen it)
            new = 0.5 * (lo + hi) if math.isfinite(hi) else 2.0 * max(t, 1.0)
        if abs(new - t) <= 2e-16 * abs(new):
            return new
        t = new
    return t


def _cornish_fisher(z: float, dof: float, terms: int) -> float:
    """The t quantile from the normal one ``z``, to ``terms`` powers of 1/dof."""
    g = ((z**3 + z) / 4.0, (5.0 * z**5 + 16.0 * z**3 + 3.0 * z) / 96.0,
         (3.0 * z**7 + 19.0 * z**5 + 17.0 * z**3 - 15.0 * z) / 384.0,
         (79.0 * z**9 + 776.0 * z**7 + 1482.0 * z**5 - 1920.0 * z**3 - 945.0 * z) / 92160.0)
    return z + sum(gk / dof ** (k + 1) for k, gk in enumerate(g[:terms]))


def _log_gamma_ratio(a: float) -> float:
    """log(Γ(a + 1/2) / Γ(a)), without the cancellation of two large log-gammas for large a."""
    if a < 100.0:
        return math.lgamma(a + 0.5) - math.lgamma(a)
    # its asymptotic series in 1/a (from Stirling's), to a^-7: below 1e-17 beyond a = 100
    u = 1.0 / a
    series = -1.0 / 8.0 + u * u * (1.0 / 192.0 + u * u * (-1.0 / 640.0 + u * u * 17.0 / 14336.0))
    return 0.5 * math.log(a) + u * series


def _incomplete_beta(a: float, b: float, x: float, y: float) -> float:
    """The regularised incomplete beta function I_x(a, b), with ``y = 1 - x`` given exactly;
    the continued fraction on whichever side converges fast."""
    if x <= 0.0:
        return 0.0
    if y <= 0.0:
        return 1.0
    if 0.5 in (a, b):  # log(Γ(a + b) / (Γ(a) Γ(b))) for the t distribution's halves
        log_beta = _log_gamma_ratio(b if a == 0.5 else a) - math.lgamma(0.5)
    else:
        log_beta = math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b)
    log_x = math.log(x) if x < 0.5 else math.log1p(-y)  # each from the smaller of x, y: no digits lost
    log_y = math.log(y) if y < 0.5 else math.log1p(-x)
    front = math.exp(log_beta + a * log_x + b * log_y)
    if x < (a + 1.0) / (a + b + 2.0):
        return front * _beta_fraction(a, b, x) / a
    return 1.0 - front * _beta_fraction(b, a, y) / b


def _beta_fraction(a: float, b: float, x: float) -> float:
    """The continued fraction of I_x(a, b) (modified Lentz)."""
    tiny = 1e-300
    c, d = 1.0, 1.0 - (a + b) * x / (a + 1.0)
    d = 1.0 / (d if abs(d) > tiny else tiny)
    h = d
    for m in range(1, 1000):
        for num in (m * (b - m) * x / ((a + 2 * m - 1.0) * (a + 2 * m)),
                    -(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 2 * m + 1.0))):
            d = 1.0 + num * d
            d = 1.0 / (d if abs(d) > tiny else tiny)
            c = 1.0 + num / c
            c = c if abs(c) > tiny else tiny
            h *= d * c
        if abs(d * c - 1.0) < 1e-16:
            break
    return h


def line_fit(x: ArrayLike, y: ArrayLike) -> tuple[float, float, float]:
    """Least-squares line ``y = a + b x``: ``(a, b, r²)``; r² is nan where x or y is constant."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    dx, dy = x - x.mean(), y - y.mean()
    sxx, syy, sxy = float(dx @ dx), float(dy @ dy), float(dx @ dy)
    b = sxy / sxx
    r2 = sxy * sxy / (sxx * syy) if syy > 0 else np.nan
    return float(y.mean() - b * x.mean()), b, r2
