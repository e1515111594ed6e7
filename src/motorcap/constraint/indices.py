"""The robot's Fitts indices (paper Eqs. 4-5): difficulty ``log2(2D/ε)`` and performance ``I_d / MT``.

The one place these formulas are written: the human's indices of ``fitts`` type, the robot's
and the comparisons all call them.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from motorcap.exceptions import InvalidParameterError

FloatArray = NDArray[np.float64]


def index_of_difficulty(distance: ArrayLike, tolerance: ArrayLike) -> FloatArray:
    """Robot index of difficulty ``I_d^r = log2(2 D / ε)`` (bits), Eq. 4; D, ε > 0 in one unit."""
    D = np.asarray(distance, dtype=np.float64)
    eps = np.asarray(tolerance, dtype=np.float64)
    if np.any(~(D > 0)) or np.any(~np.isfinite(D)):
        raise InvalidParameterError("distance", distance, "must be finite and > 0")
    if np.any(~(eps > 0)) or np.any(~np.isfinite(eps)):
        raise InvalidParameterError("tolerance", tolerance, "must be finite and > 0")
    return np.asarray(np.log2(2.0 * D / eps), dtype=np.float64)


def index_of_performance(distance: ArrayLike, tolerance: ArrayLike, t_mt: ArrayLike) -> FloatArray:
    """Robot index of performance ``I_p^r = I_d^r / T_mt`` (bits/s), Eq. 5; ``T_mt`` > 0 s."""
    T = np.asarray(t_mt, dtype=np.float64)
    if np.any(~(T > 0)) or np.any(~np.isfinite(T)):
        raise InvalidParameterError("T_mt", t_mt, "movement time must be finite and > 0 s")
    return index_of_difficulty(distance, tolerance) / T
