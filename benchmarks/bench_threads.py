"""Parallel kernels on a shared machine: idle, and beside a CPU-bound competitor.

Run:  python benchmarks/bench_threads.py
Each run is a fresh process, on the default thread count and on one thread
(``NUMBA_NUM_THREADS=1``, which motorcap's thread pool honours), idle and while another process
spins on one core:
* inverse dynamics of 10^4 PUMA states in one call (ns per state);
* 20,000 small calls of 4 states (the shape of a Monte-Carlo sweep's work; µs per call);
* the closed-loop paper grid (996 trials with their twins; s);
* the 10^5-point map's chunks, computed and saved as ``motorcap map`` does (s).
motorcap runs small batches on one thread, gives a call no more threads than other processes
leave idle, and never starts numba's spinning OpenMP pool (motorcap.dynamics.threads), so the
default should never be slower than one thread.
"""

from __future__ import annotations

import os
import statistics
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
from motorcap.task import choose_task
from motorcap.trials.closed_loop import closed_loop_trials
from motorcap.trials.quasi_static import speeds_grid
from motorcap.task import tmt_sweep
task = choose_task(p, p.configuration("qg")).task
closed_loop_trials(p, task, [-0.01], speeds_grid(task, [1.0]))
t = time.perf_counter()
closed_loop_trials(p, task, [-0.01, -0.006, -0.002], speeds_grid(task, tmt_sweep(0.18, 1.0, 0.01)))
loop = time.perf_counter() - t
import tempfile
from pathlib import Path
from motorcap.capability.maps import GridAxis, MapSpec, compute_map_chunk
from motorcap.cli.commands.chunked import on_cores
from motorcap.distributed.chunks import ChunkStore, run_chunks
spec = MapSpec("puma560", (GridAxis("j2", 0.5, 2.0, 317), GridAxis("j3", -3.0, -1.5, 317)),
               tuple(p.configuration("qg")))
compute_map_chunk(spec, 0)
with tempfile.TemporaryDirectory() as tmp:
    t = time.perf_counter()
    run_chunks(compute_map_chunk, spec, ChunkStore(Path(tmp) / "m", spec), runner=on_cores)
    grid = time.perf_counter() - t
print(big, small, loop, grid)
"""


def run(threads: str | None) -> tuple[float, float, float, float]:
    env = dict(os.environ)
    if threads:
        env["NUMBA_NUM_THREADS"] = threads
    out = subprocess.run([sys.executable, "-c", WORK], capture_output=True, text=True, env=env, check=True)
    big, small, loop, grid = map(float, out.stdout.split())
    return big, small, loop, grid


ROUNDS = 4  # each figure is the median of this many runs, the modes interleaved A B B A (no order effect)


def main() -> None:
    print(f"machine: {os.cpu_count()} cores, affinity {len(os.sched_getaffinity(0))}; "
          f"median of {ROUNDS} runs, the modes in A B B A order (min-max)")
    for load in (False, True):
        hog = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if load else None
        time.sleep(0.3)
        try:
            modes = (("default threads", None), ("1 thread", "1"))
            runs: dict[str, list[tuple[float, float, float, float]]] = {name: [] for name, _ in modes}
            for r in range(ROUNDS):
                for name, threads in modes[::-1] if r % 2 else modes:  # ABBA: no order effect
                    runs[name].append(run(threads))
            for name, _ in modes:
                big, small, loop, grid = (sorted(x) for x in zip(*runs[name], strict=True))
                print(f"{'beside a busy process' if load else 'idle':22s} {name:16s} "
                      f"inverse dynamics 10^4 states: {statistics.median(big):4.0f} ns/state "
                      f"({big[0]:.0f}-{big[-1]:.0f}); "
                      f"4-state calls: {statistics.median(small):5.1f} µs/call ({small[0]:.1f}-{small[-1]:.1f}); "
                      f"closed-loop grid {statistics.median(loop):4.2f} s ({loop[0]:.2f}-{loop[-1]:.2f}); "
                      f"10^5-point map's chunks {statistics.median(grid):4.2f} s ({grid[0]:.2f}-{grid[-1]:.2f})")
        finally:
            if hog is not None:
                hog.kill()


if __name__ == "__main__":
    main()
