"""The few statistics motorcap needs, without importing ``scipy.stats`` (0.7 s at start-up):
the normal and Student-t quantiles and the least-squares line."""

from __future__ import annotations

from statistics import NormalDist

import numpy as np
from numpy.typing import ArrayLike, NDArray

_NORMAL = NormalDist()


def normal_quantile(p: ArrayLike) -> NDArray[np.float64]:
    """The standard normal quantile (inverse CDF) of each probability in ``p`` (0 < p < 1)."""
    return np.asarray(np.frompyfunc(_NORMAL.inv_cdf, 1, 1)(np.asarray(p, dtype=np.float64)), dtype=np.float64)


def t_quantile(p: float, dof: float) -> float:
    """Student's t quantile at probability ``p`` for ``dof`` degrees of freedom."""
    from scipy.special import stdtrit  # 0.2 s: only where an interval is asked for

    return float(stdtrit(dof, p))


def line_fit(x: ArrayLike, y: ArrayLike) -> tuple[float, float, float]:
    """Least-squares line ``y = a + b x``: ``(a, b, r²)``; r² is nan where x or y is constant."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    dx, dy = x - x.mean(), y - y.mean()
    sxx, syy, sxy = float(dx @ dx), float(dy @ dy), float(dx @ dy)
    b = sxy / sxx
    r2 = sxy * sxy / (sxx * syy) if syy > 0 else np.nan
    return float(y.mean() - b * x.mean()), b, r2
