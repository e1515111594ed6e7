"""Generated kernels to machine code: LLVM IR compiled by llvmlite for this CPU, and loaded.

The kernels of :func:`motorcap.dynamics.emit.function` are straight-line SIMD code with no
calls, so they skip numba's front end (bytecode analysis and type inference cost seconds
per kernel on a long body) and go straight to LLVM: parse, optimise at ``-O3``, emit an
object file for the host CPU (:func:`compile_ir`).  The object files are what the on-disk
cache keeps (:func:`cached`, :mod:`motorcap.dynamics.kernel_cache`), keyed by :func:`host` so
a home folder shared by machines with other CPUs never runs code built for another.

:func:`load` links an object into the process's one JIT engine and returns a
:class:`NativeKernel` (``void(double *P, double *W)`` at an address): the batch driver
(:mod:`motorcap.dynamics.driver`, LLVM IR itself) and the servo loop
(:mod:`motorcap.trials.servo_code`) call it through that address, so each compiles once for
every kernel.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import threading
import warnings
from functools import cache
from pathlib import Path
from typing import Any

import llvmlite.binding as llvm

from motorcap.dynamics import kernel_cache
from motorcap.exceptions import MotorcapError

_LOCK = threading.Lock()


class NativeKernel:
    """A compiled kernel ``void name(double *P, double *W)`` at ``address`` in this process
    (``W`` of the kernel's rows by LANES: :func:`motorcap.dynamics.lanes.evaluate` is the way
    to run one).  ``call(P_address, W_address)`` calls it from Python (ctypes, about a
    microsecond); compiled code calls it at its address."""

    def __init__(self, name: str, address: int) -> None:
        self.name, self.address = name, address
        self.call = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)(address)

    def __repr__(self) -> str:
        return f"NativeKernel({self.name!r} at {self.address:#x})"


@cache
def _target() -> tuple[str, str, str]:
    """This process's target: triple, CPU name and its features; numba's ``NUMBA_CPU_NAME`` and
    ``NUMBA_CPU_FEATURES`` when set (``generic`` makes code that runs on any CPU of the family,
    for a cache shared by unlike machines)."""
    llvm.initialize_native_target()
    llvm.initialize_native_asmprinter()
    if os.environ.get("NUMBA_CPU_NAME"):
        return llvm.get_process_triple(), os.environ["NUMBA_CPU_NAME"], os.environ.get("NUMBA_CPU_FEATURES", "")
    try:
        features = llvm.get_host_cpu_features().flatten()
    except RuntimeError:  # some virtual machines do not say: the CPU name alone then
        features = ""
    return llvm.get_process_triple(), llvm.get_host_cpu_name(), features


def _machine() -> Any:
    triple, cpu, features = _target()
    return llvm.Target.from_triple(triple).create_target_machine(cpu=cpu, features=features, opt=3, jit=True)


@cache
def host() -> str:
    """A short key of what compiled code depends on: the target, the CPU's features, LLVM's version."""
    text = "|".join([*_target(), ".".join(map(str, llvm.llvm_version_info))])
    return hashlib.sha256(text.encode()).hexdigest()[:12]


@cache
def target_machine() -> Any:
    """The LLVM target machine kernels are compiled for (this CPU, ``-O3``), made once."""
    return _machine()


@cache
def _engine() -> Any:
    """The process's JIT engine, which every kernel's object is linked into."""
    return llvm.create_mcjit_compiler(llvm.parse_assembly(""), _machine())


def compile_ir(ir: str, optimise: bool = True) -> bytes:
    """The object code of the LLVM IR module ``ir`` for this CPU, optimised at ``-O3`` first
    unless ``optimise`` is False (IR an optimiser already ran over)."""
    with _LOCK:
        tm = target_machine()
        try:
            module = llvm.parse_assembly(ir)
            module.verify()
        except RuntimeError as exc:
            raise MotorcapError(f"motorcap generated invalid LLVM IR ({exc}); please report it") from None
        module.triple = _target()[0]
        module.data_layout = str(tm.target_data)
        if optimise:
            builder = llvm.create_pass_builder(tm, llvm.create_pipeline_tuning_options(speed_level=3))
            builder.getModulePassManager().run(module, builder)
        return bytes(tm.emit_object(module))


def load(obj: bytes, name: str) -> NativeKernel:
    """Link the object code ``obj`` into this process and return its function ``name``
    (the same kernel, asked for again, is the one already linked)."""
    with _LOCK:
        engine = _engine()
        address = engine.get_function_address(name)
        if not address:
            engine.add_object_file(llvm.ObjectFileRef.from_data(obj))
            engine.finalize_object()
            address = engine.get_function_address(name)
        if not address:
            raise MotorcapError(f"the compiled kernel holds no function {name}")
        return NativeKernel(name, address)


def cached_module(path: Path) -> NativeKernel | None:
    """The kernel of the module ``path`` already in the cache (:func:`cached` wrote it) from its
    object code for this CPU; None when the module is not a plain file or its object code is
    missing or fails its checksum, or does not load (then with a
    :class:`~motorcap.dynamics.kernel_cache.CacheWarning`, the object code discarded: the caller
    rebuilds it)."""
    code = kernel_cache.read_object(path, host()) if kernel_cache.regular_file(path) else None
    if code is None:
        return None
    try:
        return load(code, path.stem)
    except Exception as exc:  # llvmlite raises RuntimeError and others
        warnings.warn(f"the cached kernel of {path} could not be loaded ({type(exc).__name__}: {exc}); "
                      "rebuilt it", kernel_cache.CacheWarning, stacklevel=3)
        kernel_cache.discard_object(path, host())
        return None


def cached(ir: str, symbol: str, optimise: bool = True) -> tuple[NativeKernel, Path]:
    """The kernel of the LLVM IR module ``ir`` (which defines ``symbol``) and the cache file of its
    IR: the object code for this CPU from the cache (:func:`cached_module`), or compiled
    (:func:`compile_ir`, ``optimise``) and cached first."""
    path, name, ir = kernel_cache.store(ir, symbol)
    fn = cached_module(path)
    if fn is not None:
        return fn, path
    code = compile_ir(ir, optimise)
    kernel_cache.write_object(path, host(), code)
    return load(code, name), path
