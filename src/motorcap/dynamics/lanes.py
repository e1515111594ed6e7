"""The generated dynamics kernels of a chain, compiled once per structure, and how to run them.

Every dynamics call of motorcap (inverse and forward dynamics, the mass matrix, the joint
frames, and the closed-loop servo's plant) runs on code written for the robot at hand: the
algorithms of :mod:`motorcap.dynamics.algorithms`, traced by :mod:`motorcap.dynamics.emit`
into straight-line SIMD code (LLVM IR, compiled by :mod:`motorcap.dynamics.native`) that
evaluates ``LANES`` states in lock step.

* Every parameter that is exactly 0 or ±1 (a DH twist of ±90°, an axis along z, a centre of
  mass on an axis) is folded into the code, every other one is read from a parameter vector,
  so the same code serves the robot with any mass error (:attr:`Kernel.params`).
* The body has no branches (only selects) and no memory traffic but its inputs and outputs.
* Each algorithm is its own module, compiled only when a command first needs it and then
  kept in the on-disk cache (:mod:`motorcap.dynamics.kernel_cache`).

:func:`evaluate` runs a kernel over ``(B, n)`` arrays through :func:`motorcap.dynamics.driver.drive`,
on the threads :func:`motorcap.dynamics.threads.threads_deserved` grants (the GIL released).
"""

from __future__ import annotations

import hashlib
import sys
import threading
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache
from itertools import pairwise
from pathlib import Path

import numpy as np

from motorcap.dynamics import kernel_cache
from motorcap.dynamics.algorithms import MATRIX_TRACERS, TRACERS
from motorcap.dynamics.chain import Chain
from motorcap.dynamics.driver import drive
from motorcap.dynamics.emit import (
    FRICTION,
    HEADER,
    LANES,
    FloatArray,
    Params,
    Slot,
    function,
    sources,
    structure,
    values,
)
from motorcap.dynamics.native import NativeKernel, cached, cached_module
from motorcap.dynamics.symbolic import Graph, Sym
from motorcap.dynamics.threads import on_threads, threads_deserved
from motorcap.exceptions import ResourceLimitError

__all__ = ["LANES", "Kernel", "evaluate", "forget_kernels", "lane_kernel"]


INPUT_ROWS = {"aba": 4, "rnea": 3, "crba": 1, "frames": 1, "jacobian": 1}  # inputs of n values each


@dataclass(frozen=True, eq=False)
class Kernel:
    """One compiled lane kernel of one robot.

    ``fn`` is the compiled function (:class:`~motorcap.dynamics.native.NativeKernel`, called
    ``fn(P, W)`` from numba code; see :mod:`motorcap.dynamics.algorithms` for each one's rows),
    ``params`` the robot's parameter vector ``P`` (read-only), ``slots`` what each entry of
    ``P`` is, ``inputs`` the number of (B, n) inputs and ``outputs`` the values per state.
    """

    fn: NativeKernel
    params: FloatArray
    slots: tuple[Slot, ...]
    inputs: int
    outputs: int
    source: Path
    _src: dict[str, FloatArray]
    _zeroed: dict[tuple[str, ...], FloatArray] = field(default_factory=dict)  # memo of zeroed()

    def zeroed(self, *names: str) -> FloatArray:
        """``params`` with the slots of ``names`` (``"a0"`` gravity, ``"arm"`` motor inertia, the
        friction's ``"visc", "cpos", "cneg"``) set to 0: the same code without those terms
        (built once per combination)."""
        if not names:
            return self.params
        if names not in self._zeroed:
            self._zeroed[names] = values(list(self.slots), self._src, names)
        return self._zeroed[names]

    def switched(self, gravity: bool, motor_inertia: bool, friction: bool) -> FloatArray:
        """``params`` without gravity, motor inertia and/or friction (the switches of the public
        calls, :func:`zeroed` of their slots)."""
        return self.zeroed(*(() if gravity else ("a0",)), *(() if motor_inertia else ("arm",)),
                           *(() if friction else FRICTION))


_BY_STRUCTURE: dict[tuple[bytes, str, int], tuple[NativeKernel, tuple[Slot, ...], int, Path]] = {}
_RECENT: OrderedDict[tuple[int, str, int], tuple[Chain, Kernel]] = OrderedDict()  # by chain identity
_RECENT_SIZE = 256


def lane_kernel(chain: Chain, algorithm: str, lanes: int = LANES) -> Kernel:
    """The ``algorithm`` (``aba``, ``rnea``, ``crba`` or ``frames``) kernel of ``chain``:
    generated and compiled once per structure, so a robot with other masses (a mass error)
    reuses it with its own parameter vector.  The kernels of the last few chains asked for are
    kept, so a call on a small batch costs microseconds, not a new parameter vector.  ``lanes``
    other than :data:`LANES` (1: calls on one state) is a kernel of its own that only
    :mod:`motorcap.dynamics._small` runs."""
    key = (id(chain), algorithm, lanes)
    hit = _RECENT.get(key)
    if hit is not None and hit[0] is chain:
        _RECENT.move_to_end(key)
        return hit[1]
    kernel = _new_kernel(chain, algorithm, lanes)
    _RECENT[key] = (chain, kernel)
    if len(_RECENT) > _RECENT_SIZE:
        _RECENT.popitem(last=False)
    return kernel


def forget_kernels() -> None:
    """Drop the compiled kernels held in memory (they are reloaded from the disk cache)."""
    _BY_STRUCTURE.clear()
    _RECENT.clear()


MAX_CHAIN_JOINTS = 64  # generating a chain's kernels grows as n^2.5: 2 s at 16 joints, 37 s at 64 (cached after)


def _new_kernel(chain: Chain, algorithm: str, lanes: int) -> Kernel:
    n = len(chain.kind)
    if n > MAX_CHAIN_JOINTS:
        minutes = 37.0 * (n / 64.0) ** 2.5 / 60.0
        raise ResourceLimitError(f"the dynamics code of {chain.name}", f"{n} joints from the base to the end-effector "
                                 f"(about {minutes:.0f} min to generate)", f"{MAX_CHAIN_JOINTS} joints",
                                 "choose an end-effector nearer the base (--ee LINK)")
    src = sources(chain)
    key = (structure(chain, src), algorithm, lanes)
    if key not in _BY_STRUCTURE:
        _BY_STRUCTURE[key] = _indexed(key, src) or _generated(lambda: TRACERS[algorithm](chain, src), algorithm,
                                                              lanes, key)
    fn, slots, n_out, path = _BY_STRUCTURE[key]
    return Kernel(fn, values(list(slots), src), slots, INPUT_ROWS[algorithm], n_out, path, src)


def matrix_kernel(algorithm: str, n: int) -> Kernel:
    """A kernel on 3 × ``n`` matrices rather than a chain (``pinv``: the pseudo-inverse and
    singular values, :func:`motorcap.dynamics.algorithms.pinv`); its inputs are the rows."""
    key = (f"3x{n}".encode(), algorithm, LANES)
    if key not in _BY_STRUCTURE:
        _BY_STRUCTURE[key] = _indexed(key, {}) or _generated(lambda: MATRIX_TRACERS[algorithm](n), algorithm,
                                                             LANES, key)
    fn, slots, n_out, path = _BY_STRUCTURE[key]
    return Kernel(fn, values(list(slots), {}), slots, 3, n_out, path, {})


_Compiled = tuple[NativeKernel, tuple[Slot, ...], int, Path]


@cache
def _generator() -> str | None:
    """A digest of the code that writes the kernels (None when its source cannot be read: then
    every kernel is traced each time, as if the index were empty)."""
    digest = hashlib.sha256(HEADER.encode())
    for name in ("symbolic", "algorithms", "emit", "lanes", "chain"):
        try:
            digest.update(Path(sys.modules[f"motorcap.dynamics.{name}"].__file__ or "").read_bytes())
        except (KeyError, OSError):
            return None
    return digest.hexdigest()


def _index_key(key: tuple[bytes, str, int]) -> str | None:
    generator = _generator()
    if generator is None:
        return None
    text = b"|".join([generator.encode(), key[0], key[1].encode(), str(key[2]).encode()])
    return hashlib.sha256(text).hexdigest()[:32]


def _indexed(key: tuple[bytes, str, int], src: dict[str, FloatArray]) -> _Compiled | None:
    """The kernel of ``key`` from the cache's index, without tracing: its module's object code
    and the parameter layout recorded when it was generated; None when there is no entry, or it
    does not fit ``src`` or its object code is gone."""
    index = _index_key(key)
    found = kernel_cache.read_index(index) if index else None
    if found is None:
        return None
    path, entry = found
    try:
        slots = tuple((str(name), tuple(int(i) for i in at)) for name, at in entry["slots"])
        n_out = int(entry["outputs"])
        values(list(slots), src)  # every slot names an entry of this chain's arrays
    except (KeyError, TypeError, ValueError, IndexError):
        return None
    fn = cached_module(path) if n_out >= 1 else None
    return None if fn is None else (fn, slots, n_out, path)


def _generated(trace: Callable[[], tuple[Graph, Params, int, list[Sym]]], algorithm: str, lanes: int,
               key: tuple[bytes, str, int]) -> _Compiled:
    """Trace ``algorithm`` (``trace()``), compile (or find in the cache) its module, and index it."""
    g, P, n_in, outs = trace()
    fn, path = cached(HEADER + "\n\n" + function(algorithm, g, P, n_in, outs, lanes), algorithm)
    index = _index_key(key)
    if index:
        kernel_cache.write_index(index, path, {"slots": [[n, list(i)] for n, i in P.slots], "outputs": len(outs)})
    return fn, tuple(P.slots), len(outs), path


def evaluate(kernel: Kernel, inputs: list[FloatArray], params: FloatArray | None = None) -> FloatArray:
    """Run ``kernel`` over its inputs, each C-contiguous float64 ``(B, n)`` or ``(1, n)`` (one row
    for every state); returns ``(B, kernel.outputs)``.  ``params`` defaults to the kernel's own.
    One state is one kernel call from Python; a batch runs through the compiled driver
    (:func:`motorcap.dynamics.driver.drive`), split over threads when large."""
    assert len(inputs) == kernel.inputs
    B = max(x.shape[0] for x in inputs)
    P = kernel.params if params is None else params
    if B == 1:
        return _one_group(kernel, inputs, P, B)
    out = np.empty((B, kernel.outputs))
    if B:
        xs = [np.ascontiguousarray(x, dtype=np.float64) for x in inputs]
        threads = threads_deserved(B)
        parts = [(0, B)]
        if threads > 1:  # parts of whole groups of lanes, the last one takes the rest
            bounds = np.linspace(0, B, threads + 1).astype(np.int64) // LANES * LANES
            bounds[-1] = B
            parts = [(int(a), int(b)) for a, b in pairwise(bounds) if b > a]
        address, pa = kernel.fn.address, _address(P)

        def part(ab: tuple[int, int], alive: object = (P, xs, out)) -> None:
            """Rows ``ab``; holding what the addresses point to (a part still running after an
            interrupt writes into these arrays, not into freed memory)."""
            drive(address, pa, xs, out, ab[0], ab[1])

        on_threads(part, parts)
    return out


def _one_group(kernel: Kernel, inputs: list[FloatArray], P: FloatArray, B: int) -> FloatArray:
    """One state: one kernel call from Python through ctypes, into this thread's scratch."""
    k, n = len(inputs), inputs[0].shape[1]
    W, w_address = _scratch(k * n + kernel.outputs)
    W[:k * n] = np.concatenate(inputs, axis=1).reshape(-1, 1)  # every lane the same state
    kernel.fn.call(_address(P), w_address)
    return np.ascontiguousarray(W[k * n:, :B].T)


_LOCAL = threading.local()  # each thread's scratch of the small-batch path, by row count
_ADDRESSES: OrderedDict[int, tuple[FloatArray, int]] = OrderedDict()  # parameter vectors held, by id


def _scratch(rows: int) -> tuple[FloatArray, int]:
    """This thread's (rows, LANES) scratch buffer and its address (a scratch, never a result)."""
    buffers = _LOCAL.__dict__.setdefault("buffers", {})
    if rows not in buffers:
        W = np.empty((rows, LANES))
        buffers[rows] = (W, W.ctypes.data)
    return buffers[rows]  # type: ignore[no-any-return]


def _address(P: FloatArray) -> int:
    """The data address of a C-contiguous float64 parameter vector, remembered for the last
    few (each held here, so its id is not reused while remembered)."""
    hit = _ADDRESSES.get(id(P))
    if hit is not None and hit[0] is P:
        return hit[1]
    C = np.ascontiguousarray(P, dtype=np.float64)
    _ADDRESSES[id(P)] = (C, C.ctypes.data)
    if len(_ADDRESSES) > _RECENT_SIZE:
        _ADDRESSES.popitem(last=False)
    return _ADDRESSES[id(P)][1]
