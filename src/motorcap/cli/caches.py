"""The compiled-code caches, as the command line clears and recognises them."""

from __future__ import annotations

import contextlib
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1]


def package_numba_caches() -> list[Path]:
    """numba's compiled-code cache files of motorcap's own kernels (``__pycache__/*.nbi|.nbc``)."""
    return sorted(p for ext in ("nbi", "nbc") for p in PACKAGE.glob(f"**/__pycache__/*.{ext}"))


def clear_caches(package: bool = True) -> tuple[int, int]:
    """Remove the generated kernel modules and (``package``) the compiled code of motorcap's
    own kernels; returns how many of each.  A cache folder that is not the user's own is refused
    before anything is removed."""
    from motorcap.dynamics import kernel_cache  # here: ``--help`` and every import of this module stay light

    kernel_cache.check_clearable()
    removed = 0
    for f in package_numba_caches() if package else []:
        with contextlib.suppress(OSError):
            f.unlink()
            removed += 1
    return kernel_cache.clear_cache(), removed


def from_numba_cache(exc: BaseException) -> bool:
    """Whether ``exc`` was raised while numba read its on-disk cache."""
    tb = exc.__traceback__
    while tb is not None:
        if tb.tb_frame.f_code.co_filename.replace("\\", "/").endswith("numba/core/caching.py"):
            return True
        tb = tb.tb_next
    return False
