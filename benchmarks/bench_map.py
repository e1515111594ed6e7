"""Analytic pI_p maps of the PUMA 560: 10^5 configurations in-process, scaling with the number
of points, and the speed-up of a local Dask cluster of 2 workers over 1 (same run).

Run:  python benchmarks/bench_map.py
"""

from __future__ import annotations

import os
import platform
import shutil
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import motorcap
from motorcap.capability.maps import GridAxis, MapSpec, compute_map_chunk
from motorcap.distributed.chunks import ChunkStore, run_chunks


def spec(points: int, chunk: int) -> MapSpec:
    robot = motorcap.load_robot("puma560")
    n2 = 250
    return MapSpec("puma560", (GridAxis("j2", 0.5, 2.0, n2), GridAxis("j3", -3.0, -1.6, points // n2)),
                   tuple(robot.configuration("qg")), task=(0.1016, 0.00635, 0.484), chunk_size=chunk)


def timed(s: MapSpec, client=None) -> float:
    folder = Path(tempfile.mkdtemp())
    try:
        t0 = time.perf_counter()
        run_chunks(compute_map_chunk, s, ChunkStore(folder / "m", s), client=client)
        return time.perf_counter() - t0
    finally:
        shutil.rmtree(folder)


def main() -> None:
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores")
    timed(spec(1000, 1000))  # compile / load cache
    print("in-process:")
    for points in (25_000, 50_000, 100_000):
        t = timed(spec(points, 25_000))
        print(f"  {points:>7d} configurations: {t:.2f} s ({points / t:,.0f} per s)")
    from distributed import Client, LocalCluster

    s = spec(100_000, 12_500)
    rates = {}
    for workers in (1, 2):
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cl, \
                Client(cl) as client:
            timed(spec(1000, 500), client)  # warm the workers
            rates[workers] = timed(s, client)
            print(f"local cluster, {workers} worker(s): 100000 configurations in {rates[workers]:.2f} s")
    print(f"speed-up of 2 workers over 1: {rates[1] / rates[2]:.2f}x")


if __name__ == "__main__":
    main()
