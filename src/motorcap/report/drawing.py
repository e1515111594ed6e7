"""A figure drawn in a process started before the numbers it shows are computed.

Importing matplotlib takes 0.4–1 s, as long as computing a 10⁵-point map.  A command that will
draw calls :func:`start_drawing` first: on Linux it forks one process
that imports matplotlib while this one computes (a thread would not do: the import holds the
GIL, and the computation's many short releases of it would each wait for it).  :func:`draw`
then runs the drawing function there and returns its result; without such a process it runs
here.  Either way the files are the same bytes.  The process is forked before the command
starts any thread of its own, and ends with the command, however that ends: a daemon of a
``multiprocessing`` pool (terminated at exit, also after an error or Ctrl-C, which it leaves to
the command), and killed by the kernel should the command be killed outright.
"""

from __future__ import annotations

import contextlib
import ctypes
import io
import multiprocessing as mp
import os
import signal
from collections.abc import Callable
from multiprocessing.pool import Pool
from typing import Any, TypeVar

T = TypeVar("T")

_EARLY: list[Pool] = []


_PR_SET_PDEATHSIG = 1


def _end_with_parent(parent: int) -> None:
    """In the drawing process: be killed when the command ends, however it ends (Linux's
    parent-death signal; a command killed outright would otherwise leave it waiting forever),
    and leave Ctrl-C to the command (which says what happened in one line)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # not the command's handler: ended quietly
    with contextlib.suppress(OSError, AttributeError):  # not Linux: no such call
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent:  # the command ended before the signal was set
        os._exit(0)


def _import_matplotlib() -> None:
    """Import matplotlib and draw a throw-away figure of what the real ones use (text at their
    sizes, an image with a colour bar, hatched contours): its font lookups and first-use set-up,
    half a second, are then done while the numbers are computed.  Caches only: the real
    figures are the same bytes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(2.0, 1.5))
    image = ax.imshow([[0.0, 1.0], [1.0, 0.0]], extent=(0.0, 1.0, 0.0, 1.0), aspect="auto")
    fig.colorbar(image, ax=ax, extend="both")
    ax.contourf([0.0, 1.0], [0.0, 1.0], [[0.0, 1.0], [1.0, 0.0]], levels=[0.5, 1.5], colors="none", hatches=["//"])
    ax.set_title("x\n(y)", fontsize=9)
    ax.set_xlabel("x (rad)")
    fig.suptitle("z", fontsize=10)
    fig.savefig(io.BytesIO(), format="png")
    plt.close(fig)


def start_drawing() -> None:
    """Fork the drawing process (once; nothing where fork is unavailable).  Beside busy cores it
    costs nothing extra: the import is the same work, done in another process."""
    if _EARLY or "fork" not in mp.get_all_start_methods():
        return
    pool = mp.get_context("fork").Pool(1, initializer=_end_with_parent, initargs=(os.getpid(),))
    pool.apply_async(_import_matplotlib)
    _EARLY.append(pool)


def draw(fn: Callable[..., T], *args: Any) -> T:
    """``fn(*args)`` in the drawing process if one was started (then it is done with), else here."""
    return draw_soon(fn, *args)()


def draw_soon(fn: Callable[..., T], *args: Any) -> Callable[[], T]:
    """Start ``fn(*args)`` in the drawing process if one was started, and return what waits for
    its result (then the process is done with), so that the command writes its other files
    meanwhile; without that process, what is returned runs ``fn`` here."""
    if not _EARLY:
        return lambda: fn(*args)
    pool = _EARLY.pop()
    pending = pool.apply_async(fn, args)

    def result() -> T:
        try:
            return pending.get()  # type: ignore[no-any-return]
        finally:
            pool.terminate()

    return result
