"""The compiled loop that feeds any generated lane kernel from ``(B, n)`` arrays.

``run_lanes`` gathers ``LANES`` states at a time into a small scratch buffer ``W`` (rows,
LANES), calls the kernel through its C pointer, and scatters the outputs.  It compiles once
for every robot and algorithm (the kernel is an argument) and releases the GIL, so callers
split a batch over threads (:func:`motorcap.dynamics.threads.in_parts`); states are
independent, so results never depend on the threads.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from motorcap.dynamics.emit import LANES


@njit(cache=True, nogil=True)
def run_lanes(kernel, params, inputs, k, out, first, last):  # type: ignore[no-untyped-def]
    """Evaluate ``kernel`` (C signature ``void(double *P, double *W)``) with parameters
    ``params`` over the first ``k`` of the four ``inputs`` (each (B, n), or (1, n) for one row
    shared by every state) into rows ``first .. last - 1`` of ``out`` (B, n_out).  A last,
    partial group of lanes is padded with copies of the last state."""
    n_out = out.shape[1]
    n = inputs[0].shape[1]
    W = np.empty((k * n + n_out, LANES))
    for g0 in range(first, last, LANES):
        for lane in range(LANES):
            b = min(g0 + lane, last - 1)
            for j in range(k):
                X = inputs[j]
                row = b if X.shape[0] > 1 else 0
                for i in range(n):
                    W[j * n + i, lane] = X[row, i]
        kernel(params.ctypes, W.ctypes)
        for lane in range(min(LANES, last - g0)):
            for r in range(n_out):
                out[g0 + lane, r] = W[k * n + r, lane]
