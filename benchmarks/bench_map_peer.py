"""The 10^5-point capability map through the CLI against a per-point Pinocchio loop, same run.

Run:  python benchmarks/bench_map_peer.py [--competitor] [--repeat N]
(``--competitor``: the same while another process spins on one core; ``--repeat``: rounds of
one CLI run and one Pinocchio loop, interleaved, 5 by default: this VM's speed drifts by 2x)

``motorcap map puma560 --joints=j2=0.5:2:317,j3=-3:-1.5:317`` (100,489 configurations; a fresh
process each time, start-up, ``map.nc`` and the heat map included; the median) against the
same map computed the way one would with Pinocchio: per configuration, ``computeFrameJacobian``
(position rows), its SVD (numpy) for the condition number and the pseudo-inverse that gives the
joint velocity of a straight move along the task direction, ``rnea`` without gravity for the
velocity-product torques, ``computeGeneralizedGravity``, the PD servo's ``e = Δτ / Kp`` and
``d = -J e`` (the mass error scales every inertia, so ``Δτ = δ τ``).  The peer's pI_p and
intercept are checked against motorcap's ``map.nc`` first (on every 97th point).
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

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import motorcap

ARGS = ["map", "puma560", "--joints=j2=0.5:2:317,j3=-3:-1.5:317"]


def cli_seconds(out: Path) -> float:
    """One run into a new folder ``out`` (an existing map folder would resume from its chunks)."""
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "motorcap.cli", *ARGS, "--out", str(out)], check=True, capture_output=True)
    return time.perf_counter() - t


def pinocchio_map(q_all: np.ndarray, u: np.ndarray, D: float, delta: float, kp: np.ndarray):  # type: ignore[no-untyped-def]
    """(pI_p along u, intercept along u, condition number) per configuration, one at a time."""
    import pinocchio as pin
    from tests.conftest import pin_puma

    model, fid = pin_puma()
    data = model.createData()
    no_gravity = model.copy()
    no_gravity.gravity.linear = np.zeros(3)
    data0 = no_gravity.createData()
    zero = np.zeros(model.nv)
    out = np.empty((len(q_all), 3))
    for i, q in enumerate(q_all):
        J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
        U, s, Vt = np.linalg.svd(J, full_matrices=False)
        qd0 = D * (Vt.T @ ((U.T @ u) / s))
        h = pin.rnea(no_gravity, data0, q, qd0, zero)
        g = pin.computeGeneralizedGravity(model, data, q)
        c = -u @ (J @ (delta * h / kp))
        a = -u @ (J @ (delta * g / kp))
        out[i] = (1.0 / abs(c) if c else np.inf, a, s[0] / s[-1])
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--competitor", action="store_true", help="run beside a process spinning on one core")
    ap.add_argument("--repeat", type=int, default=5, help="interleaved rounds (the median is reported)")
    args = ap.parse_args()
    import xarray as xr

    from motorcap.capability.maps import MAP_DISTANCE_M
    from motorcap.control.controller import default_controller

    robot = motorcap.load_robot("puma560")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "map"
        cli_seconds(out)  # warm: kernel and numba caches
        grid = xr.open_dataset(out / "map.nc")
        q = grid["q_rad"].values.reshape(-1, robot.dof)
        ours = np.stack([grid[v].values.ravel() for v in ("pIp_along_per_m_s2", "intercept_along_m",
                                                          "condition_number")], axis=-1)
        ctrl = default_controller(robot, robot.configuration("qg"))
        u = np.array([1.0, 0.0, 0.0])
        check = slice(None, None, 97)
        theirs = pinocchio_map(q[check], u, MAP_DISTANCE_M, -0.01, ctrl.kp)
        finite = np.isfinite(ours[check]).all(axis=1)
        rel = np.abs(theirs[finite] - ours[check][finite]) / np.maximum(np.abs(ours[check][finite]), 1e-300)
        print(f"agreement on {finite.sum()} points: pI_p {rel[:, 0].max():.1e}, intercept {rel[:, 1].max():.1e}, "
              f"condition number {rel[:, 2].max():.1e} (largest relative difference)")
        spinner = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if args.competitor else None
        try:
            print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}; "
                  f"{'beside a process spinning on one core' if spinner else 'idle'}")
            times = []
            peer = []
            for k in range(args.repeat):  # interleaved
                times.append(cli_seconds(Path(tmp) / f"run{k}"))
                t = time.perf_counter()
                pinocchio_map(q, u, MAP_DISTANCE_M, -0.01, ctrl.kp)
                peer.append(time.perf_counter() - t)
            cli, pin_s = statistics.median(times), statistics.median(peer)
            print(f"{len(q):,} points: motorcap map through the CLI {cli:.2f} s (median of {args.repeat}: "
                  f"{', '.join(f'{t:.2f}' for t in times)}); per-point Pinocchio loop {pin_s:.2f} s "
                  f"({', '.join(f'{t:.2f}' for t in peer)}): {pin_s / cli:.1f}x")
        finally:
            if spinner:
                spinner.kill()


if __name__ == "__main__":
    main()
