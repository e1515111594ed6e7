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
    """Index of difficulty ``log2(2 D / ε)`` (bits): the robot's ``I_d^r`` of Eq. 4 with ε its
    error, Fitts' ``ID`` with ε the target width W.  D > 0 and ε >= 0 in one unit; ε = 0 (no
    error) gives inf, an unknown ε (NaN, a diverged trial) NaN."""
    D = np.asarray(distance, dtype=np.float64)
    eps = np.asarray(tolerance, dtype=np.float64)
    if np.any(~(D > 0)) or np.any(~np.isfinite(D)):
        raise InvalidParameterError("distance", distance, "must be finite and > 0")
    if np.any(eps < 0) or np.any(np.isposinf(eps)):
        raise InvalidParameterError("tolerance", tolerance, "must be finite and >= 0")
    with np.errstate(divide="ignore"):
        return np.asarray(np.log2(2.0 * D / eps), dtype=np.float64)


def index_of_performance(distance: ArrayLike, tolerance: ArrayLike, t_mt: ArrayLike) -> FloatArray:
    """Index of performance ``I_d / T_mt`` (bits/s): the robot's ``I_p^r`` of Eq. 5, the human's
    ``IP`` with the target width and movement time; ``T_mt`` > 0 s."""
    T = np.asarray(t_mt, dtype=np.float64)
    if np.any(~(T > 0)) or np.any(~np.isfinite(T)):
        raise InvalidParameterError("T_mt", t_mt, "movement time must be finite and > 0 s")
    return index_of_difficulty(distance, tolerance) / T
