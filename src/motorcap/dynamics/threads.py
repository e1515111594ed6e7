"""How parallel work runs, so that shared machines never thrash.

numba's own thread pool (OpenMP here) wakes every worker for each parallel call and lets idle
workers spin: beside other busy processes, many small calls cost more on two threads than on
one (a Monte-Carlo sweep took 3× longer).  motorcap does not use it: its compiled loops release
the GIL (numba ``nogil``) and run on one pool of ordinary Python threads (:func:`on_threads`),
whose idle workers block.  How many threads a call gets:

* a call with less than :data:`PARALLEL_MIN_WORK_S` of work runs on one thread (handing
  work to another thread costs about 0.1 ms: a kernel call on fewer than
  :data:`PARALLEL_MIN_STATES` states is done sooner alone);
* inside a Dask worker (which already runs one task per core), or on a thread of motorcap's own
  pool (which already runs a share of a parallel call: waiting on the pool from there could wait
  forever), every call runs on one thread;
* otherwise at most the CPUs this process may run on (its affinity), not the machine's count,
  and no more than other runnable processes leave idle at the moment of the call (a parallel
  loop statically split over a core that another process holds waits for its slowest share);
* work handed out piece by piece as threads free up (:func:`in_pieces`: the closed loop's
  groups of trials) uses every allowed CPU even beside busy processes: a core they share
  slows only the pieces it runs, so the call still gets the machine's share it is due;
* should anything start an OpenMP pool, its idle workers sleep instead of spinning
  (``OMP_WAIT_POLICY=PASSIVE`` unless the user set it);
* pure-Python work that holds the GIL (drawing figures, the model budget) goes to a forked
  worker process (:func:`aside`), and only beside an idle core: otherwise it runs here.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from typing import TYPE_CHECKING, Any

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numpy as np

if TYPE_CHECKING:
    from concurrent.futures import ThreadPoolExecutor

PARALLEL_MIN_WORK_S = 2e-3  # measured: below it, two threads are slower than one
KERNEL_S_PER_STATE = 40e-9  # a generated kernel's cost per state (RNEA 20 ns, ABA 47 ns)
PARALLEL_MIN_STATES = int(PARALLEL_MIN_WORK_S / KERNEL_S_PER_STATE)  # 50,000 states


def allowed_threads() -> int:
    """Threads a parallel call may use: ``NUMBA_NUM_THREADS`` (numba's default, the CPU count), capped
    by this process's CPU affinity."""
    try:
        cpus = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        cpus = os.cpu_count() or 1
    numba = sys.modules.get("numba")  # its setting once imported; the same environment variable before
    wanted = int(numba.config.NUMBA_NUM_THREADS) if numba is not None else int(os.environ.get("NUMBA_NUM_THREADS",
                                                                                             cpus))
    return max(1, min(wanted, cpus))


def _in_dask_worker() -> bool:
    if "distributed" not in sys.modules:
        return False
    try:
        from distributed import get_worker

        get_worker()
    except (ImportError, ValueError):
        return False
    return True


_INSIDE = threading.local()  # .pool: this thread is one of the pool's
_POOL: dict[int, ThreadPoolExecutor] = {}  # one pool per process (by pid), started on first use


def _pool() -> ThreadPoolExecutor:
    """This process's pool: a forked child (the report's figure renderers) inherits its parent's
    pool object but none of its threads, so it starts its own."""
    from concurrent.futures import ThreadPoolExecutor  # with logging, 0.01 s: only once threads run

    pid = os.getpid()
    if pid not in _POOL:
        _POOL.clear()
        _POOL[pid] = ThreadPoolExecutor(allowed_threads(), thread_name_prefix="motorcap", initializer=_in_pool)
    return _POOL[pid]


def _in_pool() -> None:
    _INSIDE.pool = True


def on_threads(fn: Callable[[Any], Any], items: list[Any]) -> list[Any]:
    """``[fn(x) for x in items]``: the first item on this thread, the others on the process's
    pool of :func:`allowed_threads` threads (``fn`` must release the GIL: numba ``nogil``).
    Long work that a signal must be able to interrupt goes through :func:`in_pieces`."""
    if len(items) <= 1:
        return [fn(x) for x in items]
    rest = [_pool().submit(fn, x) for x in items[1:]]
    first = fn(items[0])
    return [first, *(f.result() for f in rest)]


def in_pieces(fn: Callable[[int], Any], pieces: Sequence[int], threads: int) -> None:
    """``fn(p)`` for every ``p`` of ``pieces``, handed out in that order to ``threads`` threads as
    each finishes its last (``fn`` must release the GIL).  This thread waits in slices of 0.1 s,
    so a signal's handler runs meanwhile; on its exception, or a piece's, no further piece
    starts (the exception is raised here)."""
    order = iter(pieces)
    lock, stop = threading.Lock(), threading.Event()

    def worker(_: int) -> None:
        while not stop.is_set():
            with lock:
                p = next(order, None)
            if p is None:
                return
            try:
                fn(p)
            except BaseException:
                stop.set()  # a piece failed: no other starts
                raise

    from concurrent.futures import wait

    futures = [_pool().submit(worker, i) for i in range(max(1, threads))]
    try:
        while wait(futures, timeout=0.1).not_done:
            pass
    except BaseException:
        stop.set()
        raise
    for f in futures:
        f.result()


def in_parts(fn: Callable[[Any], Any], x: Any, seconds_each: float) -> list[Any]:
    """``fn`` over the parts of the batch ``x`` (split along its first axis) on
    :func:`threads_deserved` threads; for numpy work that releases the GIL (an SVD per matrix)."""
    n = threads_deserved(len(x), seconds_each)
    return on_threads(fn, [x] if n == 1 else np.array_split(x, n))


def idle_cpus(samples: int = 1) -> int:
    """CPUs not taken by other runnable processes right now (Linux ``/proc/loadavg``'s running
    count, this process excluded); the affinity count where that is unknown.  With ``samples``,
    the most of that many readings a millisecond apart: a process that runs for an instant (a
    worker exiting, a daemon waking) makes one reading busy, a competitor every one."""
    cpus = allowed_threads()
    best = 0
    for k in range(samples):
        if k:
            time.sleep(1e-3)
        try:
            with open("/proc/loadavg") as fh:
                running = int(fh.read().split()[3].split("/")[0]) - 1
        except (OSError, ValueError, IndexError):
            return cpus
        best = max(best, cpus - max(0, running))
    return max(1, best)


def threads_deserved(items: int, seconds_each: float = KERNEL_S_PER_STATE, pieces: bool = False) -> int:
    """The threads ``items`` of work deserve at ``seconds_each``: one for less than
    :data:`PARALLEL_MIN_WORK_S` of work, inside a Dask worker or on a pool thread, else the CPUs that other
    processes leave idle, or with ``pieces`` (handed out by :func:`in_pieces`) every allowed
    CPU; never more than the items."""
    if items < 2 or items * seconds_each < PARALLEL_MIN_WORK_S or _in_dask_worker() or getattr(_INSIDE, "pool",
                                                                                                  False):
        return 1
    return max(1, min(allowed_threads(), items if pieces else min(idle_cpus(), items)))


_PR_SET_PDEATHSIG = 1


def _forked_child(parent: int) -> None:
    """In a forked worker: leave Ctrl-C to the command (which says what happened in one line),
    and be killed when the command ends however it ends (Linux's parent-death signal)."""
    import ctypes
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    with contextlib.suppress(OSError, AttributeError):  # not Linux: no such call
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent:  # the command ended before the signal was set
        os._exit(0)


def _may_fork() -> bool:
    """Whether a worker may be forked: fork exists, this is not a Dask worker, and a second CPU
    is allowed and idle."""
    return hasattr(os, "fork") and not _in_dask_worker() and allowed_threads() >= 2 and idle_cpus(3) >= 2


@contextlib.contextmanager
def _signals_deferred() -> Iterator[None]:
    """Ctrl-C and SIGTERM held back (on the main thread) until the block ends: a fork that a
    signal interrupted half-way could leave a worker no one waits for, or one the exit waits for
    for ever."""
    import signal

    if threading.current_thread() is not threading.main_thread() or not hasattr(signal, "pthread_sigmask"):
        yield
        return
    held = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, held)


class Aside:
    """One call computed by a process forked from this one when it is made, while this process
    goes on (:func:`aside` makes one): :meth:`result` waits for it and returns what it returned
    (or raises what it raised; :class:`ChildProcessError` when the process died without a word);
    :meth:`close` ends the process if it still runs.  A plain fork and a pipe, no executor: nothing
    is left for the interpreter's exit to wait for."""

    def __init__(self, call: Callable[[], Any]) -> None:
        parent = os.getpid()
        read, write = os.pipe()
        with _signals_deferred():
            pid = os.fork()
            if pid == 0:  # the worker: compute, say it, and go
                try:
                    os.close(read)
                    _forked_child(parent)
                    try:
                        said = pickle.dumps((True, call()))
                    except BaseException as exc:  # handed to the parent, as itself
                        said = pickle.dumps((False, exc))
                    with os.fdopen(write, "wb") as fh:
                        fh.write(said)
                finally:
                    os._exit(0)
        os.close(write)
        self._pid, self._read = pid, read

    def result(self) -> Any:
        chunks = []
        with os.fdopen(self._read, "rb") as fh:
            while chunk := fh.read(1 << 16):
                chunks.append(chunk)
        self._read = -1
        self.close()
        if not chunks:
            raise ChildProcessError("the forked worker ended without a result")
        ok, value = pickle.loads(b"".join(chunks))
        if not ok:
            raise value
        return value

    def close(self) -> None:
        if self._pid:
            with contextlib.suppress(ProcessLookupError, ChildProcessError):
                os.kill(self._pid, 9)  # its result, if any, is no longer wanted
                os.waitpid(self._pid, 0)
            self._pid = 0
        if self._read >= 0:
            os.close(self._read)
            self._read = -1


def aside(call: Callable[[], Any]) -> Aside | None:
    """``call`` (a closure: it is not pickled, only its result is) computed by a process forked
    now, where a core is idle (:func:`_may_fork`); None otherwise, and the caller makes the call
    itself."""
    return Aside(call) if _may_fork() else None
