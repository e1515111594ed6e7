"""Joint arrays in and out of the kernels: broadcast, checked, flattened; mimic coupling.

Every public function takes joint arrays of shape ``(..., n)`` that broadcast against each
other; :func:`as_states` turns them into C-contiguous ``(B, n)`` float64 arrays and rejects
a wrong last dimension or a non-finite value.  With mimic joints the kernels run on the
``m`` chain joints: :func:`to_chain` maps DOF values to them, :func:`to_dof` maps chain
forces back (``Gᵀ F``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from motorcap.dynamics.chain import HasChain
from motorcap.exceptions import InvalidParameterError

FloatArray = NDArray[np.float64]


def ro(*arrays: ArrayLike) -> list[FloatArray]:
    """Read-only views (no copy) of kernel inputs.

    Numba compiles one specialisation per mix of read-only and writable arrays; passing
    every input read-only (and every output writable) keeps it to one per kernel.
    """
    out = []
    for a in arrays:
        v = np.asarray(a).view()
        v.flags.writeable = False
        out.append(v)
    return out


def as_states(robot: HasChain, *arrays: ArrayLike, names: tuple[str, ...]) -> tuple[tuple[int, ...], list[FloatArray]]:
    """Broadcast joint arrays to a common ``(..., n)`` and flatten them to ``(B, n)``.

    Returns the batch shape ``...`` and the C-contiguous float64 ``(B, n)`` arrays.
    Raises :class:`InvalidParameterError` for a wrong last dimension or non-finite values.
    """
    n = robot.chain.dof
    first = arrays[0]
    if (type(first) is np.ndarray and first.ndim and first.shape[-1] == n
            and all(type(a) is np.ndarray and a.dtype == np.float64 and a.shape == first.shape for a in arrays)):
        flat = [a.reshape(-1, n) for a in arrays]  # type: ignore[union-attr]  # same shapes: no broadcast
        small = first.size <= 64 * n  # one pass over a few states, per array over many
        if not (np.isfinite(np.concatenate(flat, axis=1)).all() if small else
                all(np.isfinite(f).all() for f in flat)):
            bad = next(i for i, f in enumerate(flat) if not np.isfinite(f).all())
            raise InvalidParameterError(names[bad], arrays[bad], "must be finite (no NaN or inf)")
        return first.shape[:-1], [np.ascontiguousarray(f) for f in flat]
    arrs = []
    for name, a in zip(names, arrays, strict=True):
        arr = np.asarray(a, dtype=np.float64)
        if arr.ndim == 0 or arr.shape[-1] != n:
            raise InvalidParameterError(name, arr.shape, f"last dimension must be the {n} joints of {robot.chain.name}")
        if not np.all(np.isfinite(arr)):
            raise InvalidParameterError(name, arr, "must be finite (no NaN or inf)")
        arrs.append(arr)
    try:
        shape = np.broadcast_shapes(*(a.shape for a in arrs))
    except ValueError as exc:
        raise InvalidParameterError(",".join(names), [a.shape for a in arrs], "shapes do not broadcast") from exc
    flat = [np.ascontiguousarray(a.reshape(-1, n)) if a.shape == shape
            else np.broadcast_to(a, shape).reshape(-1, n).copy() for a in arrs]
    return shape[:-1], flat


def to_chain(robot: HasChain, X: FloatArray, position: bool) -> FloatArray:
    """DOF values ``X`` (B, n) as chain-joint values (B, m): mimic followers filled in
    (``q_chain = G q + offset``, velocities and accelerations without the offset)."""
    if robot.chain.coupling is None:
        return X
    G, offset = robot.chain.coupling
    out = X @ G.T
    return np.ascontiguousarray(out + offset if position else out)


def to_dof(robot: HasChain, F: FloatArray) -> FloatArray:
    """Chain-joint generalised forces ``F`` (..., m) projected on the DOF, ``Gᵀ F`` (..., n)."""
    return F if robot.chain.coupling is None else np.asarray(F @ robot.chain.coupling[0], dtype=np.float64)
