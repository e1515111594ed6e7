"""A figure drawn in a process started before the numbers it shows are computed.

Importing matplotlib takes 0.4–1 s, as long as computing a 10⁵-point map.  A command that will
draw calls :func:`start_drawing` first: on Linux, beside an idle core, it forks one process
that imports matplotlib while this one computes (a thread would not do: the import holds the
GIL, and the computation's many short releases of it would each wait for it).  :func:`draw`
then runs the drawing function there and returns its result; without such a process it runs
here.  Either way the files are the same bytes.  The process is forked before the command
starts any thread of its own.
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from typing import Any, TypeVar

from motorcap.dynamics.threads import threads_deserved

T = TypeVar("T")

_EARLY: list[ProcessPoolExecutor] = []


def _import_matplotlib() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot


def start_drawing() -> None:
    """Fork the drawing process (once; nothing where fork is unavailable or no core is idle)."""
    if _EARLY or "fork" not in mp.get_all_start_methods() or threads_deserved(2, seconds_each=0.5) < 2:
        return
    pool = ProcessPoolExecutor(1, mp_context=mp.get_context("fork"))
    pool.submit(_import_matplotlib)
    _EARLY.append(pool)


def draw(fn: Callable[..., T], *args: Any) -> T:
    """``fn(*args)`` in the drawing process if one was started (then it is done with), else here."""
    if not _EARLY:
        return fn(*args)
    pool = _EARLY.pop()
    try:
        return pool.submit(fn, *args).result()
    finally:
        pool.shutdown()
