"""Inches and metres at the edges; SI inside."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

INCH = 0.0254  # m, exactly


def inches_to_m(x: ArrayLike) -> NDArray[np.float64]:
    return np.asarray(x, dtype=np.float64) * INCH


def m_to_inches(x: ArrayLike) -> NDArray[np.float64]:
    return np.asarray(x, dtype=np.float64) / INCH
