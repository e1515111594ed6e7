"""Every published arm that ``motorcap robots`` lists, through every command a new user runs first,
with nothing but its name: ``info``, ``trials``, ``feasibility``, ``trials --mode closed-loop`` and
``experiment plan``.  Prints a Markdown table (arm, format, DOF, end-effector, task chosen, the
exit status and wall time of each command) for docs/catalogue.md.

Run:  python benchmarks/catalogue.py [NAME ...] [--timeout S] [--commands info,place,...]
Each command is a fresh process with warm caches (run it twice for the second figures).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time

COMMANDS = {
    "info": ["info", "{robot}", "--json"],
    "trials": ["trials", "{robot}", "--out", "{tmp}/t.csv", "--json"],
    "feasibility": ["feasibility", "{robot}", "--json"],
    "closed loop": ["trials", "{robot}", "--mode", "closed-loop", "--out", "{tmp}/c.csv"],
    "plan": ["experiment", "plan", "{robot}", "--out", "{tmp}/plan", "--force"],
    "place": ["place", "{robot}", "--task", "2,0.25,0.5", "--out", "{tmp}/place"],
}


def run(argv: list[str], timeout: float) -> tuple[int | str, float, str, str]:
    t0 = time.perf_counter()
    try:
        done = subprocess.run([sys.executable, "-m", "motorcap.cli", *argv], capture_output=True, text=True,
                              timeout=timeout, env={**os.environ, "CI": "1"})
    except subprocess.TimeoutExpired:
        return "timeout", time.perf_counter() - t0, "", ""
    return done.returncode, time.perf_counter() - t0, done.stdout, done.stderr


def main() -> None:
    import motorcap

    p = argparse.ArgumentParser()
    p.add_argument("names", nargs="*")
    p.add_argument("--timeout", type=float, default=600.0)
    p.add_argument("--commands", default=",".join(COMMANDS), help="which columns to run (default: all)")
    args = p.parse_args()
    chosen = {k: v for k, v in COMMANDS.items() if k in args.commands.split(",")}
    chosen.setdefault("info", COMMANDS["info"])  # the DOF and end-effector columns come from it
    names = args.names or sorted(motorcap.published_robots())
    print(f"machine: {platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}, "
          f"motorcap {motorcap.__version__}\n")
    print("| arm | format | DOF | end-effector | task (direction, distances in) | "
          + " | ".join(chosen) + " |")
    print("|---|---|---|---|---|" + "---|" * len(chosen))
    for name in names:
        with tempfile.TemporaryDirectory() as tmp:
            cells, info, task = [], {}, ""
            for label, cmd in chosen.items():
                code, wall, out, err = run([a.replace("{robot}", name).replace("{tmp}", tmp) for a in cmd],
                                           args.timeout)
                if label == "info" and code == 0:
                    info = json.loads(out)
                if label == "trials" and code == 0:
                    s = json.loads(out)
                    u = [round(x, 3) for x in s["direction"]]
                    task = f"{u}, {', '.join(f'{d / 0.0254:g}' for d in s['distances_m'])}"
                why = "" if code == 0 else f" ({(err.strip().splitlines() or ['?'])[-1][:80]})"
                cells.append(f"{'ok' if code == 0 else code} {wall:.1f} s{why}")
            path = motorcap.published_robots().get(name, ("", None))[1]
            kind = "MJCF" if path is not None and path.suffix == ".xml" else "URDF"
            ee = (info.get("end_effector") or {}).get("frame", "?")
            print(f"| {name} | {kind} | {info.get('dof', '?')} | {ee} | {task} | "
                  + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
