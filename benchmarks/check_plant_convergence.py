"""How close the closed-loop plant is to the ODE's solution, across the paper's grid.

Run:  python benchmarks/check_plant_convergence.py [--every K]
For a sample of the paper's closed-loop trials (every K-th T_mt of 0.18..1.00 s for each mass
error and distance; default K = 8), the independent reference of ``tests/reference_servo.py``
(Pinocchio plant with the PUMA's friction, scipy DOP853 at rtol 1e-10 between servo ticks, the
servo law written from its description) against motorcap's default closed loop. Prints the
worst relative difference in d_x and d_z, unsaturated and saturated trials apart. Slow: a few
seconds per reference trial.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tests.reference_servo import run_trial

import motorcap
from motorcap.control.controller import default_controller
from motorcap.task import reaching_task, tmt_sweep
from motorcap.trials.closed_loop import closed_loop_trials
from motorcap.trials.quasi_static import speeds_grid


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--every", type=int, default=8)
    args = ap.parse_args()
    puma = motorcap.load_robot("puma560")
    task = reaching_task(puma, puma.configuration("qg"))
    ctrl = default_controller(puma, task.q_goal)
    tmts = tmt_sweep(0.18, 1.0, 0.01)[:: args.every]
    deltas = (-0.01, -0.006, -0.002)
    table = closed_loop_trials(puma, task, deltas, speeds_grid(task, tmts))
    worst = {False: 0.0, True: 0.0}
    t0 = time.time()
    for _, row in table.iterrows():
        k = int(np.flatnonzero(np.isclose(task.distances_m, row["distance_m"]))[0])
        q = run_trial(row["mass_error"], task.q_pre[k], task.theta_diff[k], row["t_mt_s"], ctrl.kp, ctrl.kv,
                      puma.torque_limits)
        d_ref = puma.with_mass_error(row["mass_error"]).forward_kinematics(q).position \
            - puma.forward_kinematics(task.q_goal).position
        d = row[["dx_m", "dy_m", "dz_m"]].to_numpy(dtype=float)
        rel = np.abs(d - d_ref)[[0, 2]] / np.abs(d_ref)[[0, 2]]
        sat = bool(row["saturated"])
        worst[sat] = max(worst[sat], float(rel.max()))
        print(f"δ={row['mass_error']:+.3f} D={row['distance_m'] / 0.0254:4.0f} in T_mt={row['t_mt_s']:.2f} s "
              f"{'saturated ' if sat else ''}d_x {100 * rel[0]:.4f} %  d_z {100 * rel[1]:.4f} %", flush=True)
    print(f"{len(table)} trials against the DOP853 reference in {time.time() - t0:.0f} s: worst in d_x, d_z "
          f"{100 * worst[False]:.4f} % unsaturated (bound 0.1 %), {100 * worst[True]:.4f} % saturated (bound 0.5 %)")


if __name__ == "__main__":
    main()
