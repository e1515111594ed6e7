"""The compiled entry points of :class:`motorcap.dynamics.prepared.Prepared`: one call from
Python per batch of states, in microseconds.

Each entry takes the address of a kernel's *spec* (int64: :data:`SPEC` in order; one number is
cheaper to pass than arrays; 0 sends every call to the general path), the joint arrays as given
(one state ``(n,)`` or a batch ``(B, n)``, float64, any strides; a ``(1, n)`` input is shared by
every state of the batch) and the output array, and returns a status: 0 done, :data:`SHAPES` when
the arrays do not fit the kernel's ``n`` joints or each other (the caller then takes the general
path, which broadcasts or says what is wrong), :data:`NOT_FINITE` for a NaN or infinity in an input,
:data:`NOT_POSITIVE` when an articulated inertia is not positive.  The states run
:data:`~motorcap.dynamics.emit.LANES` at a time through the kernel (a last partial group padded
with copies of its last state), one state alone through the kernel of one lane, in a scratch
allocated per call.

The signatures are given, so the code is compiled (or loaded from numba's cache) once, when
this module is imported, and a call with other types (a list, integers) raises ``TypeError``
instead of compiling a new specialisation.
"""

from __future__ import annotations

import numpy as np
from numba import carray, njit, types

from motorcap.dynamics._intrinsics import call_kernel, doubles, ints
from motorcap.dynamics.emit import LANES

SHAPES, NOT_FINITE, NOT_POSITIVE = 1, 2, 3
SPEC = ("one-lane kernel", "kernel", "parameters", "joints", "motor inertia")  # addresses, but the joint count
_FIELDS = len(SPEC)

_R1, _R2 = types.Array(types.float64, 1, "A", readonly=True), types.Array(types.float64, 2, "A", readonly=True)
_W1, _W2, _W3 = (types.Array(types.float64, d, "A") for d in (1, 2, 3))
_I = types.int64


@njit(nogil=True, cache=True)
def _finite(X):
    for b in range(X.shape[0]):
        for i in range(X.shape[1]):
            if not np.isfinite(X[b, i]):
                return False
    return True


@njit(nogil=True, cache=True)
def _fits(X, B, n):
    """``X`` is (B, n), or (1, n) shared by every state."""
    return X.shape[1] == n and (X.shape[0] == B or X.shape[0] == 1)


@njit(nogil=True, cache=True)
def _run(spec, X0, X1, X2, X3, k, Y, pivot):
    """Evaluate the kernel of ``spec`` on the first ``k`` of ``X0..X3`` (each (B or 1, n)) into
    ``Y`` ((B, r, c): the kernel's first ``r c`` outputs per state, in order); with ``pivot`` the
    kernel writes one output more, the articulated-body kernel's smallest pivot, and the status
    is ``NOT_POSITIVE`` when it is not positive for some state."""
    B, n = Y.shape[0], X0.shape[1]
    r, c = Y.shape[1], Y.shape[2]
    kn = k * n
    lanes = 1 if B == 1 else LANES
    address, P = spec[0] if B == 1 else spec[1], spec[2]
    W = np.empty((kn + r * c + (1 if pivot else 0), lanes))
    status = 0
    for g0 in range(0, B, lanes):
        for lane in range(lanes):
            b = min(g0 + lane, B - 1)
            for j in range(k):
                X = X0 if j == 0 else X1 if j == 1 else X2 if j == 2 else X3
                row = b if X.shape[0] > 1 else 0
                for i in range(n):
                    W[j * n + i, lane] = X[row, i]
        call_kernel(address, P, W)
        for lane in range(min(lanes, B - g0)):
            for i in range(r):
                for a in range(c):
                    Y[g0 + lane, i, a] = W[kn + i * c + a, lane]
            if pivot and not W[kn + r * c, lane] > 0.0:
                status = NOT_POSITIVE
    return status


@njit(nogil=True, cache=True)
def _three(spec, a, b, c, out, extra, pivot):
    """Inputs ``a, b, c``, output (B, n); with ``pivot`` the articulated-body kernel, which takes
    ``extra`` (n,) as a fourth input, shared by every state, and writes one output more."""
    A, Bq, C, E = np.atleast_2d(a), np.atleast_2d(b), np.atleast_2d(c), np.atleast_2d(extra)
    Y = np.atleast_2d(out)
    B, n = Y.shape[0], spec[3]
    if (a.ndim != out.ndim or Y.shape[1] != n or not _fits(A, B, n) or not _fits(Bq, B, n) or not _fits(C, B, n)
            or A.shape[0] != B):
        return SHAPES
    if not (_finite(A) and _finite(Bq) and _finite(C)):
        return NOT_FINITE
    return _run(spec, A, Bq, C, E, 4 if pivot else 3, np.expand_dims(Y, 2), pivot)


@njit([_I(_I, _R1, _R1, _R1, _W1), _I(_I, _R2, _R2, _R2, _W2)], nogil=True, cache=True)
def rnea(spec, q, qd, qdd, out):
    """Newton-Euler: torques (..., n) of ``q, qd, qdd`` (..., n) into ``out`` (..., n)."""
    if spec == 0:
        return SHAPES
    return _three(carray(ints(spec), _FIELDS), q, qd, qdd, out, q, False)


@njit([_I(_I, _R1, _R1, _R1, _W1), _I(_I, _R2, _R2, _R2, _W2)], nogil=True, cache=True)
def aba(spec, q, qd, tau, out):
    """Articulated bodies: accelerations (..., n) of ``q, qd, tau`` (..., n) with the spec's
    motor inertia into ``out`` (..., n)."""
    if spec == 0:
        return SHAPES
    S = carray(ints(spec), _FIELDS)
    return _three(S, q, qd, tau, out, carray(doubles(S[4]), (S[3],)), True)


@njit([_I(_I, _R1, _W1), _I(_I, _R2, _W2)], nogil=True, cache=True)
def gravity(spec, q, out):
    """Newton-Euler at rest (the spec's parameters without motor inertia and friction): g(q)
    (..., n) of ``q`` (..., n) into ``out``."""
    if spec == 0:
        return SHAPES
    S = carray(ints(spec), _FIELDS)
    Q, Y, n = np.atleast_2d(q), np.atleast_2d(out), S[3]
    if q.ndim != out.ndim or Q.shape != Y.shape or Q.shape[1] != n:
        return SHAPES
    if not _finite(Q):
        return NOT_FINITE
    zero = np.zeros((1, n))
    return _run(S, Q, zero, zero, zero, 3, np.expand_dims(Y, 2), False)


@njit([_I(_I, _R1, _W2), _I(_I, _R2, _W3)], nogil=True, cache=True)
def crba(spec, q, out):
    """Composite bodies: the mass matrix (..., n, n) of ``q`` (..., n) into ``out``."""
    if spec == 0:
        return SHAPES
    S = carray(ints(spec), _FIELDS)
    Q, n = np.atleast_2d(q), S[3]
    Y = np.expand_dims(out, 0) if out.ndim == 2 else out
    B = Y.shape[0]
    if q.ndim + 1 != out.ndim or Q.shape[0] != B or Q.shape[1] != n or Y.shape[1] != n or Y.shape[2] != n:
        return SHAPES
    if not _finite(Q):
        return NOT_FINITE
    return _run(S, Q, Q, Q, Q, 1, Y, False)
