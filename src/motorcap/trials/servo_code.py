"""The servo loop of the closed-loop trials as machine code of motorcap's own: built once with
numba, then linked and run without it.

The servo loop is numba code (:mod:`motorcap.trials._servo_kernel`).  Run through numba, every
start would import numba (half a second) and let its dispatcher load its typing registries
before it finds the cached code (half a second more), twice what the closed loop of
``motorcap reproduce --quick`` computes.  So the loop is compiled once per CPU, numba version
and source into one C function (:func:`motorcap.trials._servo_kernel.entry_ir`)::

    int64 servo(int64 description, int64 first, int64 step)

whose module and object code live in the kernel cache beside the robots' dynamics kernels
(:mod:`motorcap.dynamics.kernel_cache`, indexed under :func:`key`) and are linked like them
(:mod:`motorcap.dynamics.native`): a warm start links it in milliseconds and never imports numba.
It needs nothing at run time but ``malloc``, ``free``, ``tanh`` and ``sqrt`` of the C library.

The function reads the whole experiment from one array of int64 words
(:func:`motorcap.trials.servo_words.describe`).
"""

from __future__ import annotations

import contextlib
import ctypes
import hashlib
import importlib.util
import threading
from pathlib import Path

import llvmlite
import numpy as np

from motorcap.dynamics import kernel_cache, native
from motorcap.dynamics.emit import HEADER
from motorcap.exceptions import MotorcapError
from motorcap.trials.servo_words import NO_MEMORY, OK

SYMBOL = "motorcap_servo"
_PACKAGE = Path(__file__).resolve().parents[1]
_SOURCES = ("trials/_servo_kernel.py", "trials/servo_words.py", "trials/servo_code.py", "dynamics/_intrinsics.py")


def key() -> str:
    """The cache index key of the compiled loop: its sources (this module's too: it says how the
    loop is compiled), numba's version file (numba is not imported for it), llvmlite's version and
    this CPU (:func:`motorcap.dynamics.native.host`)."""
    digest = hashlib.sha256(native.host().encode() + f"|llvmlite {llvmlite.__version__}|".encode())
    spec = importlib.util.find_spec("numba")
    for folder in (spec.submodule_search_locations or []) if spec is not None else []:
        with contextlib.suppress(OSError):
            digest.update((Path(folder) / "_version.py").read_bytes())
    for source in _SOURCES:
        digest.update((_PACKAGE / source).read_bytes())
    return "servo_" + digest.hexdigest()[:26]


class ServoLoop:
    """The compiled loop at ``kernel``'s address: ``loop(words, first, step)`` runs the groups
    ``first, first + step, ...`` of the experiment
    :func:`~motorcap.trials.servo_words.describe` wrote (the GIL released, so
    threads run groups side by side)."""

    def __init__(self, kernel: native.NativeKernel) -> None:
        self.kernel = kernel
        self._call = ctypes.CFUNCTYPE(ctypes.c_int64, ctypes.c_int64, ctypes.c_int64, ctypes.c_int64)(kernel.address)

    def __call__(self, words: np.ndarray, first: int, step: int) -> None:
        status = self._call(words.ctypes.data, first, step)
        if status == NO_MEMORY:
            raise MemoryError("the servo loop's scratch")
        if status != OK:
            raise MotorcapError(f"the compiled servo loop {self.kernel.name} refused its experiment (status "
                                f"{status}; a motorcap bug: please report it)")


_LOADED: list[ServoLoop] = []
_LOCK = threading.Lock()


def cached_servo_loop() -> ServoLoop | None:
    """The loop from the kernel cache (linked once per process), or None when it is not there."""
    with _LOCK:
        if not _LOADED:
            found = kernel_cache.read_index(key())
            kernel = native.cached_module(found[0]) if found is not None and found[1].get("symbol") == SYMBOL else None
            if kernel is None:
                return None
            _LOADED.append(ServoLoop(kernel))
        return _LOADED[0]


def servo_loop() -> ServoLoop:
    """The compiled loop: from the cache, or built with numba (12-20 s) and cached first."""
    loop = cached_servo_loop()
    if loop is not None:
        return loop
    from motorcap.trials._servo_kernel import entry_ir  # numba: only to build the loop

    # numba optimised the loop at -O3 already: a second pass gains nothing (the paper's grid on one
    # thread, eight interleaved runs: median 1.46 s with it, 1.36 s without) and costs a second
    ir = f"{HEADER}\n; the servo loop as numba optimised it, compiled without a second pass\n\n{entry_ir(SYMBOL)}"
    kernel, path = native.cached(ir, SYMBOL, optimise=False)
    kernel_cache.write_index(key(), path, {"symbol": SYMBOL})
    with _LOCK:
        if not _LOADED:
            _LOADED.append(ServoLoop(kernel))
        return _LOADED[0]
