"""The loop that feeds a generated lane kernel from ``(B, n)`` arrays, as LLVM IR of its own.

:func:`drive` (one ctypes call per batch, or per thread's part of it) gathers
:data:`~motorcap.dynamics.emit.LANES` states at a time into a scratch ``W`` (rows, LANES), calls
the kernel through its address and scatters the outputs; a last, partial group is padded with
copies of its last state.  It is written here in LLVM IR and compiled like the kernels (once per
machine, then loaded from the kernel cache in milliseconds), so a large batch needs no numba:
loading numba's compiled driver took 0.5–0.6 s in every command that ran one.  ctypes releases
the GIL for the call, so the parts of a batch run on threads in parallel
(:func:`motorcap.dynamics.threads.on_threads`).
"""

from __future__ import annotations

import ctypes
from functools import cache
from typing import Any

import numpy as np

from motorcap.dynamics.emit import HEADER, LANES, FloatArray
from motorcap.dynamics.native import cached

_ARGS = (ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int64, ctypes.c_int64,
         ctypes.c_void_p, ctypes.c_int64, ctypes.c_int64, ctypes.c_int64, ctypes.c_void_p)

# void drive(kernel, P, X (k pointers), rows (k int64: B, or 1 for a row shared by every state),
#            k, n, out (B, n_out), n_out, first, last, W (k n + n_out, LANES))
_IR = """
define void @drive(ptr %kernel, ptr %P, ptr %X, ptr %rows, i64 %k, i64 %n, ptr %out, i64 %n_out,
                   i64 %first, i64 %last, ptr %W) nounwind {
entry:
  %lastm1 = sub i64 %last, 1
  %kn = mul i64 %k, %n
  br label %group.cond
group.cond:
  %g0 = phi i64 [%first, %entry], [%g0.next, %group.end]
  %more = icmp slt i64 %g0, %last
  br i1 %more, label %lane.cond, label %exit
lane.cond:
  %lane = phi i64 [0, %group.cond], [%lane.next, %in.end]
  %lmore = icmp slt i64 %lane, LANES
  br i1 %lmore, label %lane.body, label %call
lane.body:
  %b0 = add i64 %g0, %lane
  %inside = icmp slt i64 %b0, %lastm1
  %b = select i1 %inside, i64 %b0, i64 %lastm1
  br label %in.cond
in.cond:
  %j = phi i64 [0, %lane.body], [%j.next, %i.end]
  %jmore = icmp slt i64 %j, %k
  br i1 %jmore, label %in.body, label %in.end
in.body:
  %xp = getelementptr ptr, ptr %X, i64 %j
  %x = load ptr, ptr %xp, align 8
  %rp = getelementptr i64, ptr %rows, i64 %j
  %r = load i64, ptr %rp, align 8
  %shared = icmp eq i64 %r, 1
  %row = select i1 %shared, i64 0, i64 %b
  %base = mul i64 %row, %n
  %jn = mul i64 %j, %n
  br label %i.cond
i.cond:
  %i = phi i64 [0, %in.body], [%i.next, %i.body]
  %imore = icmp slt i64 %i, %n
  br i1 %imore, label %i.body, label %i.end
i.body:
  %si = add i64 %base, %i
  %sp = getelementptr double, ptr %x, i64 %si
  %v = load double, ptr %sp, align 8
  %wr = add i64 %jn, %i
  %wr.l = mul i64 %wr, LANES
  %wi = add i64 %wr.l, %lane
  %wp = getelementptr double, ptr %W, i64 %wi
  store double %v, ptr %wp, align 8
  %i.next = add i64 %i, 1
  br label %i.cond
i.end:
  %j.next = add i64 %j, 1
  br label %in.cond
in.end:
  %lane.next = add i64 %lane, 1
  br label %lane.cond
call:
  call void %kernel(ptr %P, ptr %W)
  %left = sub i64 %last, %g0
  %partial = icmp slt i64 %left, LANES
  %m = select i1 %partial, i64 %left, i64 LANES
  br label %o.cond
o.cond:
  %ol = phi i64 [0, %call], [%ol.next, %r.end]
  %omore = icmp slt i64 %ol, %m
  br i1 %omore, label %o.body, label %group.end
o.body:
  %orow = add i64 %g0, %ol
  %obase = mul i64 %orow, %n_out
  br label %r.cond
r.cond:
  %rr = phi i64 [0, %o.body], [%rr.next, %r.body]
  %rmore = icmp slt i64 %rr, %n_out
  br i1 %rmore, label %r.body, label %r.end
r.body:
  %yr = add i64 %kn, %rr
  %yr.l = mul i64 %yr, LANES
  %yi = add i64 %yr.l, %ol
  %yp = getelementptr double, ptr %W, i64 %yi
  %y = load double, ptr %yp, align 8
  %oi = add i64 %obase, %rr
  %op = getelementptr double, ptr %out, i64 %oi
  store double %y, ptr %op, align 8
  %rr.next = add i64 %rr, 1
  br label %r.cond
r.end:
  %ol.next = add i64 %ol, 1
  br label %o.cond
group.end:
  %g0.next = add i64 %g0, LANES
  br label %group.cond
exit:
  ret void
}
"""


@cache
def _driver() -> Any:
    fn, _ = cached(HEADER + "\n" + _IR.replace("LANES", str(LANES)), "drive")
    proto = ctypes.CFUNCTYPE(None, *_ARGS)
    return proto(fn.address)


def drive(kernel: int, P: int, inputs: list[FloatArray], out: FloatArray, first: int, last: int) -> None:
    """Run the kernel at address ``kernel`` with the parameter vector at address ``P`` on states
    ``first .. last - 1`` of ``inputs`` (each C-contiguous float64 (B, n), or (1, n) shared by
    every state) into the same rows of ``out`` (B, n_out), releasing the GIL."""
    k, n, n_out = len(inputs), inputs[0].shape[1], out.shape[1]
    X = (ctypes.c_void_p * k)(*(x.ctypes.data for x in inputs))
    rows = (ctypes.c_int64 * k)(*(x.shape[0] for x in inputs))
    W = np.empty((k * n + n_out, LANES))
    _driver()(kernel, P, X, rows, k, n, out.ctypes.data, n_out, first, last, W.ctypes.data)
