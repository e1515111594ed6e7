"""Thread counts of parallel kernel calls (motorcap.dynamics.threads); the timings beside a busy
process are in benchmarks/bench_threads.py."""

from __future__ import annotations

import os

import numba
import numpy as np

from motorcap.dynamics import threads


def test_small_batches_run_on_one_thread_and_the_count_is_restored():
    before = numba.get_num_threads()
    with threads.threads_for(10) as n:
        assert n == 1 and numba.get_num_threads() == 1
    assert numba.get_num_threads() == before


def test_large_batches_use_at_most_the_affinity_and_the_idle_cpus(monkeypatch):
    assert threads.allowed_threads() <= len(os.sched_getaffinity(0))
    monkeypatch.setattr(threads, "idle_cpus", lambda: 1)  # another process holds the other core
    with threads.threads_for(10**6) as n:
        assert n == 1
    monkeypatch.setattr(threads, "idle_cpus", lambda: 64)
    with threads.threads_for(10**6) as n:
        assert n == threads.allowed_threads()


def test_one_thread_inside_a_dask_worker(monkeypatch):
    monkeypatch.setattr(threads, "_in_dask_worker", lambda: True)
    with threads.threads_for(10**6) as n:
        assert n == 1


def test_results_do_not_depend_on_the_thread_count(puma):
    q = np.random.default_rng(1).uniform(-1, 1, (threads.PARALLEL_MIN_STATES + 5, 6))
    big = puma.inverse_dynamics(q, q, q)
    small = np.concatenate([puma.inverse_dynamics(q[i:i + 7], q[i:i + 7], q[i:i + 7]) for i in range(0, len(q), 7)])
    np.testing.assert_array_equal(big, small)
