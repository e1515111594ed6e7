"""The commands on one configuration, warm, against importing numpy, scipy and pandas, same run.

Run:  python benchmarks/bench_commands.py [--rounds K] [--competitor] [--reproduce]
(``--competitor``: the same while another process spins on one core; ``--reproduce``: also
``motorcap reproduce --quick`` and ``motorcap reproduce``, report and figures written)

Each command is a fresh process (``python -m motorcap.cli ...``) on the PUMA 560, output to a
pipe; the peer is ``python -c "import numpy, scipy, pandas"``, what any scientific Python
command pays before it starts.  Rounds are interleaved (every command, then the peer, K times;
5 by default) and the median is printed, with the ratio to the peer.  ``fit`` reads a trials
table written once before.  Python may write its bytecode caches here
(``PYTHONDONTWRITEBYTECODE`` is dropped), as it does for an installed motorcap: otherwise an
editable checkout compiles motorcap's modules from source at every start (0.1-0.15 s).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PEER = [sys.executable, "-c", "import numpy, scipy, pandas"]


def commands(folder: Path, reproduce: bool = False) -> dict[str, list[str]]:
    table = folder / "trials.csv"
    cli = [sys.executable, "-m", "motorcap.cli"]
    studies = {"reproduce --quick": [*cli, "reproduce", "--quick", "--out", str(folder / "quick")],
               "reproduce": [*cli, "reproduce", "--out", str(folder / "full")]} if reproduce else {}
    return {**studies,
            "--help": [*cli, "--help"],
            "info": [*cli, "info", "puma560"],
            "pip": [*cli, "pip", "puma560", "--q", "qg", "--qdot0=0,-0.3,0.5,0,-0.2,0"],
            "fit": [*cli, "fit", str(table)],
            "fitts": [*cli, "fitts"],
            "trials (quasi-static)": [*cli, "trials", "puma560", "--out", str(folder / "again.csv")],
            "feasibility": [*cli, "feasibility", "puma560"],
            "compare": [*cli, "compare", "puma560", "ur5"],
            }


ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def seconds(argv: list[str]) -> float:
    t = time.perf_counter()
    subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ENV)
    return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--competitor", action="store_true", help="run beside a process spinning on one core")
    ap.add_argument("--reproduce", action="store_true", help="time the paper's study too (quick and full)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        subprocess.run([sys.executable, "-m", "motorcap.cli", "trials", "puma560", "--out", str(folder / "trials.csv")],
                       check=True, stdout=subprocess.DEVNULL)
        cmds = commands(folder, args.reproduce)
        for argv in [*cmds.values(), PEER]:  # warm: caches, page cache
            seconds(argv)
        spinner = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if args.competitor else None
        try:
            times: dict[str, list[float]] = {name: [] for name in [*cmds, "peer"]}
            for _ in range(args.rounds):
                for name, argv in cmds.items():
                    times[name].append(seconds(argv))
                times["peer"].append(seconds(PEER))
        finally:
            if spinner:
                spinner.kill()
    peer = statistics.median(times["peer"])
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}; "
          f"{'beside a process spinning on one core' if args.competitor else 'idle'}; median of {args.rounds}")
    label = 'python -c "import numpy, scipy, pandas"'
    print(f"  {label:42s} {peer:5.2f} s")
    for name in cmds:
        t = statistics.median(times[name])
        print(f"  motorcap {name:33s} {t:5.2f} s  ({t / peer:.2f}x the imports)")


if __name__ == "__main__":
    main()
