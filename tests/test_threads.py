"""Thread counts of parallel kernel calls (motorcap.dynamics.threads); the timings beside a busy
process are in benchmarks/bench_threads.py."""

from __future__ import annotations

import os

import numpy as np
import pytest

from motorcap.dynamics import threads


def test_small_batches_run_on_one_thread():
    assert threads.threads_deserved(10) == 1
    assert threads.threads_deserved(threads.PARALLEL_MIN_STATES - 1) == 1


def test_large_batches_use_at_most_the_affinity_and_the_idle_cpus(monkeypatch):
    assert threads.allowed_threads() <= len(os.sched_getaffinity(0))
    monkeypatch.setattr(threads, "idle_cpus", lambda samples=1: 1)  # another process holds the other core
    assert threads.threads_deserved(10**6) == 1
    monkeypatch.setattr(threads, "idle_cpus", lambda samples=1: 64)
    assert threads.threads_deserved(10**6) == threads.allowed_threads()
    assert threads.threads_deserved(2, seconds_each=1.0) == min(2, threads.allowed_threads())
    assert threads.threads_deserved(1000, seconds_each=1e-9) == 1  # too little work to share


def test_one_thread_inside_a_dask_worker(monkeypatch):
    monkeypatch.setattr(threads, "_in_dask_worker", lambda: True)
    assert threads.threads_deserved(10**6) == 1 and threads.threads_deserved(100, seconds_each=1.0) == 1


def test_work_on_threads_keeps_its_order_and_every_item():
    assert threads.on_threads(lambda x: x * x, [1, 2, 3]) == [1, 4, 9]


def test_pieces_run_once_each_in_order_and_stop_on_an_interrupt():
    import threading
    import time

    import pytest

    done: list[int] = []
    lock = threading.Lock()

    def piece(p: int) -> None:
        time.sleep(0.001 * (p % 3))
        with lock:
            done.append(p)

    threads.in_pieces(piece, list(range(40, 0, -1)), 2)
    assert sorted(done) == list(range(1, 41))
    assert done[:2] in ([40, 39], [39, 40])  # handed out in the order given
    threads.in_pieces(piece, [], 2)  # nothing to do

    started: list[int] = []

    def slow(p: int) -> None:
        started.append(p)
        if p == 0:
            raise KeyboardInterrupt  # what a signal handler raises in the waiting thread, here from a piece
        time.sleep(0.05)

    with pytest.raises(KeyboardInterrupt):
        threads.in_pieces(slow, list(range(100)), 2)
    time.sleep(0.2)
    assert len(started) < 10  # no further piece started


def test_no_openmp_pool_is_started(puma):
    """Parallel work runs on motorcap's own threads: numba's OpenMP/TBB pool, whose idle workers
    spin, never starts."""
    q = np.zeros((threads.PARALLEL_MIN_STATES * 2, 6))
    puma.inverse_dynamics(q, q, q)
    from numba.np.ufunc import parallel

    assert not parallel._is_initialized  # numba launches its threading layer on the first prange


def test_results_do_not_depend_on_the_thread_count(puma):
    q = np.random.default_rng(1).uniform(-1, 1, (threads.PARALLEL_MIN_STATES + 5, 6))
    big = puma.inverse_dynamics(q, q, q)
    small = np.concatenate([puma.inverse_dynamics(q[i:i + 7], q[i:i + 7], q[i:i + 7]) for i in range(0, len(q), 7)])
    np.testing.assert_array_equal(big, small)


def test_a_forked_child_gets_threads_of_its_own():
    """A child forked after the pool started (the figure renderers) must not wait on the parent's
    threads, which it does not have."""
    import multiprocessing as mp

    assert threads.on_threads(abs, [-1, -2]) == [1, 2]  # the parent's pool is running
    with mp.get_context("fork").Pool(1) as pool:
        assert pool.apply_async(threads.on_threads, (abs, [-3, -4])).get(timeout=30) == [3, 4]


def test_a_call_on_a_pool_thread_runs_on_that_thread(monkeypatch):
    """Work handed to the pool that asks for threads itself gets one: waiting on the pool from one
    of its own threads could wait forever."""
    monkeypatch.setattr(threads, "idle_cpus", lambda samples=1: 2)
    monkeypatch.setattr(threads, "allowed_threads", lambda: 2)
    assert threads.threads_deserved(10**6) == 2  # here, on the caller's thread
    seen: list[int] = []
    threads.in_pieces(lambda p: seen.append(threads.threads_deserved(10**6)), [0, 1, 2, 3], 2)
    assert seen == [1, 1, 1, 1]


def test_map_chunks_on_threads_are_the_chunks_in_order(puma, tmp_path):
    """The command line's runner (chunks handed out to threads) saves the same arrays, bit for bit,
    as one thread computing them in order."""
    from motorcap.capability.maps import GridAxis, MapSpec, assemble_map, compute_map_chunk
    from motorcap.cli.commands.chunked import on_cores
    from motorcap.distributed.chunks import ChunkStore, in_order, run_chunks

    spec = MapSpec("puma560", (GridAxis("j2", 0.5, 2.0, 41), GridAxis("j3", -3.0, -1.5, 37)),
                   tuple(puma.configuration("qg")), chunk_size=97)
    maps = []
    for name, runner in (("threads", on_cores), ("order", in_order)):
        store = ChunkStore(tmp_path / name, spec)
        assert run_chunks(compute_map_chunk, spec, store, runner=runner) == list(range(spec.chunks))
        maps.append(assemble_map(spec, store))
    for name in maps[0].variables:
        np.testing.assert_array_equal(maps[0][name], maps[1][name])


def test_an_error_in_the_forked_worker_reaches_the_caller_as_itself(monkeypatch):
    """A motorcap error raised by a call aside (a bad value found while the budget runs there)
    comes back with its type, message and values, for the command's one line."""
    from motorcap.exceptions import InvalidParameterError

    monkeypatch.setattr(threads, "idle_cpus", lambda samples=1: 2)
    monkeypatch.setattr(threads, "allowed_threads", lambda: 2)

    def bad() -> None:
        raise InvalidParameterError("--mass-sd", -1.0, "must be >= 0")

    there = threads.aside(bad)
    assert there is not None
    with pytest.raises(InvalidParameterError) as caught:
        there.result()
    assert str(caught.value) == "--mass-sd = -1: must be >= 0" and caught.value.reason == "must be >= 0"


def test_idle_cpus_takes_the_best_of_its_readings(monkeypatch):
    """A process that runs for an instant makes one reading of /proc/loadavg busy; the best of
    three readings sees the core free, and a core taken at every reading stays taken."""
    import builtins
    import io

    real_open = builtins.open
    running = [3, 1, 3, 2, 2, 2]  # this process and others, at each reading
    readings = iter(f"0.5 0.5 0.5 {r}/100 1\n" for r in running)

    def fake_open(path, *args, **kwargs):
        return io.StringIO(next(readings)) if path == "/proc/loadavg" else real_open(path, *args, **kwargs)

    monkeypatch.setattr(threads, "allowed_threads", lambda: 2)
    monkeypatch.setattr(builtins, "open", fake_open)
    assert threads.idle_cpus(3) == 2  # one of three readings: only this process runs
    assert threads.idle_cpus(3) == 1  # another process at every reading


def test_aside_computes_in_a_forked_process_and_leaves_none_behind(monkeypatch, tmp_path):
    """``aside``: a closure over this process's data (not picklable by reference) computed in a
    forked process (its pid is not ours); a worker that dies without a word is a
    ChildProcessError; ``close`` ends a worker still computing at once, and no process is left
    (it is reaped); with no idle core there is no worker: the caller computes."""
    import time

    monkeypatch.setattr(threads, "idle_cpus", lambda samples=1: 2)
    monkeypatch.setattr(threads, "allowed_threads", lambda: 2)
    local = {"x": 21}
    data = np.arange(5.0)
    done = threads.aside(lambda: (os.getpid(), float(data.sum()) * local["x"]))
    assert done is not None
    pid, total = done.result()
    assert pid != os.getpid() and total == 210.0
    died = threads.aside(lambda: os._exit(3))
    with pytest.raises(ChildProcessError):
        died.result()
    slow = threads.aside(lambda: (time.sleep(30), (tmp_path / "ran").touch()))
    child = slow._pid
    t0 = time.monotonic()
    slow.close()
    assert time.monotonic() - t0 < 2.0
    with pytest.raises(ProcessLookupError):
        os.kill(child, 0)  # ended and reaped
    assert not (tmp_path / "ran").exists()
    monkeypatch.setattr(threads, "idle_cpus", lambda samples=1: 1)
    assert threads.aside(lambda: 1) is None
