"""The command line as a user meets it: start-up, a 10^5-point map, a 10^4-sample sweep, and the
first ``motorcap reproduce`` on empty caches.  Every figure is a fresh process.

Run:  python benchmarks/bench_cli.py [--no-cold]
* ``import motorcap`` and ``motorcap --help`` (targets 0.3 s and 0.5 s);
* ``motorcap map puma560`` over 317 x 317 joint configurations, files and figure included
  (target 2 s wall; median of 5) and its peak RSS (target 500 MB);
* 10^4 samples of the default PUMA sweep in-process (target 2 s; linear in samples);
* ``motorcap reproduce`` with empty kernel caches (``MOTORCAP_CACHE`` and ``NUMBA_CACHE_DIR``
  pointed at new folders; the install's own caches are left alone), then warm (target 15 s).
"""

from __future__ import annotations

import os
import platform
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

MAP = ["map", "puma560", "--joints=j2=0.5:2:317,j3=-3:-1.5:317"]
SWEEP = r"""
import time, numpy as np, motorcap
from motorcap.montecarlo.sweep import SweepSpec, compute_sweep_chunk
p = motorcap.load_robot("puma560")
qg = tuple(p.configuration("qg")); D = (0.0508, 0.1016, 0.2032, 0.4064)
cond = ((0.0508, 0.00635, 0.392),)
compute_sweep_chunk(SweepSpec("puma560", qg, D, cond, 100, chunk_size=100), 0)
for n in (2500, 10000):
    spec = SweepSpec("puma560", qg, D, cond, n, seed=1, chunk_size=2000)
    t = time.perf_counter()
    for c in range(spec.chunks):
        compute_sweep_chunk(spec, c)
    print(n, time.perf_counter() - t)
"""


def wall(argv: list[str], env: dict[str, str] | None = None, cwd: str | None = None) -> tuple[float, float]:
    """Wall seconds and peak RSS (MB) of one fresh process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    t = time.perf_counter()
    subprocess.run(argv, check=True, capture_output=True, env=env, cwd=cwd)
    elapsed = time.perf_counter() - t
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return elapsed, max(peak, before) / 1024


def motorcap(*args: str) -> list[str]:
    return [sys.executable, "-m", "motorcap.cli", *args]


def main() -> None:
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}")
    wall(motorcap("--help"))  # the file system's caches
    imp = statistics.median(wall([sys.executable, "-c", "import motorcap"])[0] for _ in range(5))
    hlp = statistics.median(wall(motorcap("--help"))[0] for _ in range(5))
    print(f"import motorcap: {imp:.2f} s; motorcap --help: {hlp:.2f} s (median of 5)")
    with tempfile.TemporaryDirectory() as tmp:
        wall(motorcap(*MAP, "--out", f"{tmp}/warm"))
        runs = [wall(motorcap(*MAP, "--out", f"{tmp}/m{i}")) for i in range(5)]
    times = sorted(t for t, _ in runs)
    print(f"motorcap map, 100489 points, files and figure: median {statistics.median(times):.2f} s "
          f"(min {times[0]:.2f}, max {times[-1]:.2f}); peak RSS {max(m for _, m in runs):.0f} MB")
    out = subprocess.run([sys.executable, "-c", SWEEP], capture_output=True, text=True, check=True).stdout.split()
    (n1, t1), (n2, t2) = (out[0:2], out[2:4])
    print(f"sweep in-process: {n1} samples {float(t1):.2f} s, {n2} samples {float(t2):.2f} s "
          f"({float(t2) / float(t1):.1f}x for 4x the samples)")
    if "--no-cold" in sys.argv:
        return
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, MOTORCAP_CACHE=f"{tmp}/kernels", NUMBA_CACHE_DIR=f"{tmp}/numba")
        cold, _ = wall(motorcap("reproduce", "--out", f"{tmp}/r1"), env)
        warm, _ = wall(motorcap("reproduce", "--out", f"{tmp}/r2"), env)
        shutil.rmtree(f"{tmp}/numba", ignore_errors=True)
    print(f"motorcap reproduce: cold (empty caches) {cold:.1f} s, warm {warm:.1f} s")


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    main()
