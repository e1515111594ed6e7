"""The compiled loop that feeds any generated lane kernel from ``(B, n)`` arrays.

``run_lanes`` gathers ``LANES`` states at a time into a small scratch buffer ``W`` (rows,
LANES), calls the kernel through its C pointer, and scatters the outputs.  It compiles once
for every robot and algorithm (the kernel is an argument), and groups of lanes run in
parallel (``prange``); states are independent, so results never depend on the threads.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from motorcap.dynamics.emit import LANES


@njit(cache=True, parallel=True)
def run_lanes(kernel, params, inputs, k, out):  # type: ignore[no-untyped-def]
    """Evaluate ``kernel`` (C signature ``void(double *P, double *W)``) with parameters
    ``params`` over the first ``k`` of the four ``inputs`` (each (B, n), or (1, n) for one row
    shared by every state) into ``out`` (B, n_out).  The last group is padded with copies of
    the last state."""
    B, n_out = out.shape
    n = inputs[0].shape[1]
    groups = (B + LANES - 1) // LANES
    chunks = min(groups, 64)
    for c in prange(chunks):
        W = np.empty((k * n + n_out, LANES))
        for g in range(c * groups // chunks, (c + 1) * groups // chunks):
            for lane in range(LANES):
                b = min(g * LANES + lane, B - 1)
                for j in range(k):
                    X = inputs[j]
                    row = b if X.shape[0] > 1 else 0
                    for i in range(n):
                        W[j * n + i, lane] = X[row, i]
            kernel(params.ctypes, W.ctypes)
            for lane in range(min(LANES, B - g * LANES)):
                for r in range(n_out):
                    out[g * LANES + lane, r] = W[k * n + r, lane]
