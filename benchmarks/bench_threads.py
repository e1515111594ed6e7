"""Parallel kernels on a shared machine: idle, and beside a CPU-bound competitor.

Run:  python benchmarks/bench_threads.py
Each figure is measured in a fresh process, on numba's default thread count and on one
thread (``NUMBA_NUM_THREADS=1``), idle and while another process spins on one core:
* inverse dynamics of 10^4 PUMA states in one call (ns per state);
* 20,000 small calls of 4 states (the shape of a Monte-Carlo sweep's work; µs per call).
motorcap runs small batches on one thread and lets idle OpenMP workers sleep
(motorcap.dynamics.threads), so the default should never be slower than one thread.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

WORK = r"""
import time, numpy as np, motorcap
p = motorcap.load_robot("puma560")
q = np.random.default_rng(0).uniform(-1, 1, (10000, 6)); s = q[:4].copy()
p.inverse_dynamics(q, q, q); p.inverse_dynamics(s, s, s)
t = time.perf_counter()
for _ in range(20): p.inverse_dynamics(q, q, q)
big = (time.perf_counter() - t) / 20 / 1e4 * 1e9
t = time.perf_counter()
for _ in range(20000): p.inverse_dynamics(s, s, s)
small = (time.perf_counter() - t) / 20000 * 1e6
print(big, small)
"""


def run(threads: str | None) -> tuple[float, float]:
    env = dict(os.environ)
    if threads:
        env["NUMBA_NUM_THREADS"] = threads
    out = subprocess.run([sys.executable, "-c", WORK], capture_output=True, text=True, env=env, check=True)
    big, small = map(float, out.stdout.split())
    return big, small


def main() -> None:
    print(f"machine: {os.cpu_count()} cores, affinity {len(os.sched_getaffinity(0))}")
    for load in (False, True):
        hog = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if load else None
        time.sleep(0.3)
        try:
            for name, threads in (("default threads", None), ("1 thread", "1")):
                big, small = run(threads)
                print(f"{'beside a busy process' if load else 'idle':22s} {name:16s} inverse dynamics 10^4 states: "
                      f"{big:6.0f} ns/state; 4-state calls: {small:6.1f} µs/call")
        finally:
            if hog is not None:
                hog.kill()


if __name__ == "__main__":
    main()
