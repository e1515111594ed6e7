"""Calls on one state and on 100: motorcap's prepared calls against Pinocchio, in the same run.

Run:  python benchmarks/bench_small_batch.py [--urdf PATH] [--competitor]
(``--competitor``: the same while another process spins on one core)

For the PUMA 560 (or the arm of ``--urdf``, read by motorcap and by Pinocchio), one state per
call, the way a controller or an optimiser calls: ``robot.prepared(friction=False)``'s inverse dynamics,
forward dynamics, mass matrix and gravity (result allocated, and into ``out=``), the public
``robot.inverse_dynamics`` etc., and Pinocchio's ``rnea``, ``aba``, ``crba`` (which fills the
upper triangle only) and ``computeGeneralizedGravity``.  Then 100 states: one prepared call
against a Python loop of 100 Pinocchio calls.  Each figure is the best of 15 rounds of
interleaved measurements (ours, then Pinocchio's), in µs per call; numbers agree first.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import timeit
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import motorcap


def best_us(fns: list, number: int, rounds: int = 15) -> list[float]:
    """Per call, µs: the best of ``rounds`` rounds of ``number`` calls of each function, interleaved."""
    for fn in fns:
        fn()
    best = [float("inf")] * len(fns)
    for _ in range(rounds):
        for i, fn in enumerate(fns):
            best[i] = min(best[i], timeit.timeit(fn, number=number) / number * 1e6)
    return best


def peer(robot: motorcap.Robot, urdf: str | None):  # type: ignore[no-untyped-def]
    """Pinocchio's model of the same robot, and its data."""
    from tests.conftest import pin_puma, pin_urdf

    model, _ = pin_urdf(Path(urdf), robot) if urdf else pin_puma()
    return model, model.createData()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--urdf", help="an arm's URDF instead of the PUMA 560")
    ap.add_argument("--competitor", action="store_true", help="run beside a process spinning on one core")
    args = ap.parse_args()
    import pinocchio as pin

    robot = motorcap.load_urdf(args.urdf) if args.urdf else motorcap.load_robot("puma560")
    fast = robot.prepared(friction=False)  # Pinocchio's models have no joint friction
    model, data = peer(robot, args.urdf)
    rng = np.random.default_rng(0)
    n = robot.dof
    q, qd, x = (rng.uniform(-1, 1, n) for _ in range(3))
    pin.crba(model, data, q)
    M_pin = np.triu(data.M) + np.triu(data.M, 1).T
    agree = {"inverse dynamics": np.abs(fast.inverse_dynamics(q, qd, x) - pin.rnea(model, data, q, qd, x)).max(),
             "forward dynamics": np.abs(fast.forward_dynamics(q, qd, x) - pin.aba(model, data, q, qd, x)).max(),
             "mass matrix": np.abs(fast.mass_matrix(q) - M_pin).max(),
             "gravity": np.abs(fast.gravity_torques(q) - pin.computeGeneralizedGravity(model, data, q)).max()}
    spinner = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if args.competitor else None
    try:
        print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
              f"pinocchio {pin.__version__}; {robot.name} ({n} joints); "
              f"{'beside a process spinning on one core' if spinner else 'idle'}")
        tau, M = np.empty(n), np.empty((n, n))
        rows = (("inverse dynamics", lambda: fast.inverse_dynamics(q, qd, x),
                 lambda: fast.inverse_dynamics(q, qd, x, tau), lambda: robot.inverse_dynamics(q, qd, x, friction=False),
                 lambda: pin.rnea(model, data, q, qd, x)),
                ("forward dynamics", lambda: fast.forward_dynamics(q, qd, x),
                 lambda: fast.forward_dynamics(q, qd, x, tau), lambda: robot.forward_dynamics(q, qd, x, friction=False),
                 lambda: pin.aba(model, data, q, qd, x)),
                ("mass matrix", lambda: fast.mass_matrix(q), lambda: fast.mass_matrix(q, M),
                 lambda: robot.mass_matrix(q), lambda: pin.crba(model, data, q)),
                ("gravity", lambda: fast.gravity_torques(q), lambda: fast.gravity_torques(q, tau),
                 lambda: robot.gravity_torques(q), lambda: pin.computeGeneralizedGravity(model, data, q)))
        print("one state per call, µs (best of 15 interleaved rounds of 5000 calls):")
        print(f"  {'':17s} {'prepared':>9s} {'out=':>7s} {'public':>7s} {'pinocchio':>10s} "
              f"{'prepared/pinocchio':>19s}  max |difference|")
        for name, a, b, c, d in rows:
            ta, tb, td = best_us([a, b, d], 5000)
            (tc,) = best_us([c], 500, 5)
            print(f"  {name:17s} {ta:9.2f} {tb:7.2f} {tc:7.1f} {td:10.2f} {ta / td:18.2f}x  {agree[name]:.1e}")
        Q, QD, X = (rng.uniform(-1, 1, (100, n)) for _ in range(3))

        def pin_loop() -> None:
            for i in range(100):
                pin.rnea(model, data, Q[i], QD[i], X[i])

        def pin_aba_loop() -> None:
            for i in range(100):
                pin.aba(model, data, Q[i], QD[i], X[i])

        ours, theirs, ours_f, theirs_f = best_us([lambda: fast.inverse_dynamics(Q, QD, X), pin_loop,
                                                  lambda: fast.forward_dynamics(Q, QD, X), pin_aba_loop], 200)
        print(f"100 states per call, µs: inverse dynamics {ours:.1f} against a loop of pin.rnea {theirs:.1f} "
              f"({theirs / ours:.1f}x); forward {ours_f:.1f} against pin.aba {theirs_f:.1f} ({theirs_f / ours_f:.1f}x)")
    finally:
        if spinner:
            spinner.kill()


if __name__ == "__main__":
    main()
