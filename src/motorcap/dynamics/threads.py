"""How many threads a parallel kernel call may use, so that shared machines never thrash.

numba's thread pool (OpenMP here) wakes every worker for each parallel call and lets idle
workers spin.  Beside other busy processes, many small calls then cost more on two threads
than on one (a Monte-Carlo sweep took 3× longer).  So:

* a call on fewer than :data:`PARALLEL_MIN_STATES` states runs on one thread;
* inside a Dask worker (which already runs one task per core) every call runs on one thread;
* otherwise at most the CPUs this process may run on (its affinity), not the machine's count,
  and no more than other runnable processes leave idle at the moment of the call (a parallel
  loop statically split over a core that another process holds waits for its slowest share);
* idle OpenMP workers sleep instead of spinning (``OMP_WAIT_POLICY=PASSIVE`` unless the user
  set it), set before numba starts its pool.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numba

PARALLEL_MIN_STATES = 4096


def allowed_threads() -> int:
    """Threads a parallel call may use: numba's pool size, capped by this process's CPU affinity."""
    try:
        cpus = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        cpus = os.cpu_count() or 1
    return max(1, min(int(numba.config.NUMBA_NUM_THREADS), cpus))


def _in_dask_worker() -> bool:
    if "distributed" not in sys.modules:
        return False
    try:
        from distributed import get_worker

        get_worker()
    except (ImportError, ValueError):
        return False
    return True


def idle_cpus() -> int:
    """CPUs not taken by other runnable processes right now (Linux ``/proc/loadavg``'s running
    count, this process excluded); the affinity count where that is unknown."""
    cpus = allowed_threads()
    try:
        with open("/proc/loadavg") as fh:
            running = int(fh.read().split()[3].split("/")[0]) - 1
    except (OSError, ValueError, IndexError):
        return cpus
    return max(1, cpus - max(0, running))


@contextlib.contextmanager
def threads_for(states: int) -> Iterator[int]:
    """Run the enclosed parallel kernel call on the threads a batch of ``states`` deserves: one
    for a small batch or inside a Dask worker, else the CPUs that other processes leave idle."""
    n = 1 if states < PARALLEL_MIN_STATES or _in_dask_worker() else min(allowed_threads(), idle_cpus())
    before = numba.get_num_threads()  # per thread; restored, so callers' own settings are left alone
    if n != before:
        numba.set_num_threads(n)
    try:
        yield n
    finally:
        if n != before:
            numba.set_num_threads(before)
