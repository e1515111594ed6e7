"""The paper's closed-loop grid: motorcap's batched servo kernel vs a per-trial Python loop over Pinocchio.

Run:  python benchmarks/bench_closed_loop.py
Grid: 3 mass errors × 4 distances × T_mt 0.18..1.00 s step 0.01 (996 trials, plus 332 δ = 0
twins for the servo's own error), 1 kHz, RK4 with substeps where Coulomb friction is stiff.
motorcap's figure is the whole ``closed_loop_trials`` call (stability check, static start,
quasi-static prediction, table), after a warm-up that compiles or loads the kernels; the
trials run in lock-step lanes of 8 over generated ABA/RNEA code (motorcap.dynamics.lanes).
The peer runs a sample of the same trials as a plain Python loop: each servo tick one
``pin.rnea`` of the model (feedforward), the PD law, saturation, and RK4 with four
``pin.aba`` of the actual robot (mass error applied, friction off for both).  Figures:
wall time, trial-steps per second, the ratio, peak memory.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import motorcap
from motorcap.control.controller import default_controller
from motorcap.task import reaching_task, tmt_sweep
from motorcap.trials.closed_loop import closed_loop_trials
from motorcap.trials.quasi_static import speeds_grid

DELTAS = (-0.01, -0.006, -0.002)


def grid():
    robot = motorcap.load_robot("puma560")
    task = reaching_task(robot, robot.configuration("qg"))
    return robot, task, speeds_grid(task, tmt_sweep(0.18, 1.0, 0.01))


def trial_steps(table) -> int:
    # ticks per trial: the reference reaches G after (2 margin + 1) T_mt with the default trapezoid
    return int(np.sum(np.ceil((2 * 0.3 + 1) * table["t_mt_s"].to_numpy() * 1000 - 1e-9) + 1))


def motorcap_run() -> tuple[float, int]:
    robot, task, speeds = grid()
    closed_loop_trials(robot, task, [-0.01], speeds.take(np.arange(2)))  # compile / load cache
    t0 = time.perf_counter()
    table = closed_loop_trials(robot, task, DELTAS, speeds)
    return time.perf_counter() - t0, trial_steps(table)


def pinocchio_run(sample: int = 12) -> tuple[float, int]:
    import pinocchio as pin
    from tests.conftest import pin_puma

    robot, task, speeds = grid()
    model, _ = pin_puma()
    actual = model.copy()
    for i in range(1, actual.njoints):
        inert = actual.inertias[i]
        actual.inertias[i] = pin.Inertia(inert.mass * 0.99, inert.lever, inert.inertia * 0.99)
    dm, da = model.createData(), actual.createData()
    ctrl = default_controller(robot, task.q_goal)
    kp, kv, lim = np.asarray(ctrl.kp), np.asarray(ctrl.kv), robot.torque_limits
    rows = speeds.take(np.linspace(0, len(speeds) - 1, sample).astype(int))
    steps = 0
    h = 1e-3
    t0 = time.perf_counter()
    for row in rows.records():
        k = int(row["distance_index"])
        T = float(row["t_mt_s"])
        rho, m = 1 / T, task.margin
        a = rho**2 / (2 * m)
        t_acc = rho / a
        t_read = t_acc + 1 / rho
        theta, q_pre = task.theta_diff[k], task.q_pre[k]
        q, v = q_pre.copy(), np.zeros(6)
        for tick in range(int(np.ceil((t_read + h) / h - 1e-9))):
            t = tick * h
            if t < t_acc:
                s, sd, sdd = 0.5 * a * t * t, a * t, a
            else:
                s, sd, sdd = m + rho * (t - t_acc), rho, 0.0
            qr, vr, ar = q_pre + s * theta, sd * theta, sdd * theta
            tau = pin.rnea(model, dm, qr, vr, ar) + kp * (qr - q) + kv * (vr - v)
            tau = np.clip(tau, -lim, lim)
            k1v = pin.aba(actual, da, q, v, tau)
            k1q = v
            k2v = pin.aba(actual, da, q + 0.5 * h * k1q, v + 0.5 * h * k1v, tau)
            k2q = v + 0.5 * h * k1v
            k3v = pin.aba(actual, da, q + 0.5 * h * k2q, v + 0.5 * h * k2v, tau)
            k3q = v + 0.5 * h * k2v
            k4v = pin.aba(actual, da, q + h * k3q, v + h * k3v, tau)
            k4q = v + h * k3v
            q = q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
            v = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
            steps += 1
    return time.perf_counter() - t0, steps


def _peak_rss_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def main() -> None:
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, numba threads "
          f"{__import__('numba').get_num_threads()}")
    wall, steps = motorcap_run()
    pin_wall, pin_steps = pinocchio_run()
    ours, theirs = steps / wall, pin_steps / pin_wall
    print(f"motorcap: full grid 996 trials, {steps:,} trial-steps in {wall:.2f} s wall = {ours:,.0f} trial-steps/s "
          "(counting the table's trials only: the 332 δ = 0 twins that separate the servo's own error run in the "
          "same call, and the PUMA's friction with its adaptive substeps near rest, are on top)")
    print(f"pinocchio per-trial Python loop: {pin_steps:,} trial-steps in {pin_wall:.2f} s = {theirs:,.0f} "
          f"trial-steps/s (would take {steps / theirs:.0f} s for the grid)")
    print(f"ratio: {ours / theirs:.1f}x")
    out = subprocess.run([sys.executable, __file__, "--memory"], capture_output=True, text=True, check=True)
    print(f"peak RSS of a process running the full grid: {json.loads(out.stdout)['peak_mb']:.0f} MB")


if __name__ == "__main__":
    if sys.argv[1:] == ["--memory"]:
        motorcap_run()
        print(json.dumps({"peak_mb": _peak_rss_mb()}))
    else:
        main()
