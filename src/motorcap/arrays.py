"""Read-only arrays: how motorcap's values hold their numbers."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from motorcap.exceptions import InvalidParameterError

FloatArray = NDArray[np.float64]


def frozen_array(value: ArrayLike, shape: tuple[int, ...], name: str) -> FloatArray:
    """A read-only float64 copy of ``value`` with the given shape; finite values only."""
    arr = np.array(value, dtype=np.float64)
    if arr.shape != shape:
        raise InvalidParameterError(name, value, f"expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidParameterError(name, value, "must be finite (no NaN or inf)")
    arr.setflags(write=False)
    return arr


def read_only(a: NDArray) -> NDArray:  # type: ignore[type-arg]
    """A C-contiguous, read-only copy (or the array itself when it already is one)."""
    a = np.ascontiguousarray(a)
    if a.flags.writeable:
        a = a.copy()
        a.setflags(write=False)
    return a


def relative_errors(name: str, delta: ArrayLike, n: int) -> FloatArray:
    """Relative model errors ``delta`` (a scalar or (n,)) as (n,), each finite and > -1 (a
    -100 % error would remove the mass or the friction); :class:`InvalidParameterError` if not."""
    d = np.broadcast_to(np.asarray(delta, dtype=np.float64), (n,))
    if not np.all(np.isfinite(d)):
        raise InvalidParameterError(name, delta, "must be finite")
    if np.any(d <= -1.0):
        raise InvalidParameterError(name, delta, "must be > -1 (-100 % would remove the mass)")
    return d


def inverse_abs(c: ArrayLike) -> FloatArray:
    """``1 / |c|`` with ``inf`` where ``c == 0`` (pI_p from a quadratic coefficient), shape of ``c``."""
    c = np.abs(np.asarray(c, dtype=np.float64))
    with np.errstate(divide="ignore"):
        return np.where(c > 0, 1.0 / np.where(c > 0, c, 1.0), np.inf)


def spread_points(count: int, dims: int) -> FloatArray:
    """``count`` points (count, dims) spread evenly over the unit cube, the same at every call:
    Roberts' R-sequence (the generalised golden ratio), which needs no random generator."""
    phi = 2.0
    for _ in range(64):  # the positive root of x^(d+1) = x + 1
        phi = (1.0 + phi) ** (1.0 / (dims + 1))
    alpha = phi ** -np.arange(1.0, dims + 1)
    return np.asarray((0.5 + np.arange(1, count + 1)[:, None] * alpha) % 1.0, dtype=np.float64)
