"""Batched inverse dynamics of the PUMA 560: motorcap vs Pinocchio's rnea called per state.

Run:  python benchmarks/bench_dynamics.py
Prints states/s for batch sizes 1, 100, 10^4, 10^5, the ratio to Pinocchio measured in
the same run, and the peak memory (RSS growth) of a batch of 10^5 measured in a child.
Then the generated lane kernels of the servo loop (motorcap.dynamics.lanes), inverse and
forward dynamics on one thread, against Pinocchio's rnea and aba called per state.
"""

from __future__ import annotations

import json
import os
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import motorcap


def best_time(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def states(robot: motorcap.Robot, count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    return tuple(rng.uniform(-1, 1, (count, robot.dof)) for _ in range(3))  # type: ignore[return-value]


def pinocchio_rate(count: int = 20000, algorithm: str = "rnea") -> float:
    import pinocchio as pin
    from tests.conftest import pin_puma

    model, _ = pin_puma()
    data = model.createData()
    q, qd, qdd = states(motorcap.load_robot("puma560"), count)

    fn = getattr(pin, algorithm)

    def run() -> None:
        for i in range(count):
            fn(model, data, q[i], qd[i], qdd[i])

    return count / best_time(run, 3)


def _peak_rss_mb() -> float:
    """Peak resident set of this process (VmHWM; unlike ru_maxrss it is not inherited across exec)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def peak_memory_child(count: int) -> None:
    """Peak resident memory of a process that computes one batch of ``count`` states."""
    robot = motorcap.load_robot("puma560")
    robot.inverse_dynamics(*states(robot, 10))  # compile / load cache
    warm = _peak_rss_mb()
    robot.inverse_dynamics(*states(robot, count))
    print(json.dumps({"warm_mb": warm, "peak_mb": _peak_rss_mb()}))


def main() -> None:
    robot = motorcap.load_robot("puma560")
    robot.inverse_dynamics(*states(robot, 10))  # warm up (numba compile or cache load)
    pin_rate = pinocchio_rate()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"numba threads {__import__('numba').get_num_threads()}")
    print(f"pinocchio rnea, one call per state: {pin_rate:,.0f} states/s")
    print(f"{'batch':>8s} {'motorcap states/s':>18s} {'x pinocchio':>12s}")
    for batch in (1, 100, 10_000, 100_000):
        q, qd, qdd = states(robot, batch)
        repeat = 200 if batch <= 100 else 20 if batch <= 10_000 else 5
        t = best_time(lambda q=q, qd=qd, qdd=qdd: robot.inverse_dynamics(q, qd, qdd), repeat)
        rate = batch / t
        print(f"{batch:>8d} {rate:>18,.0f} {rate / pin_rate:>12.1f}")
    lanes_report(robot, pin_rate)
    out = subprocess.run([sys.executable, __file__, "--memory", "100000"], capture_output=True, text=True, check=True)
    mem = json.loads(out.stdout)
    print(f"batch 100000: peak RSS of the whole process {mem['peak_mb']:.0f} MB "
          f"({mem['warm_mb']:.0f} MB after import and warm-up; "
          f"+{mem['peak_mb'] - mem['warm_mb']:.0f} MB for the batch)")


def lanes_report(robot: motorcap.Robot, pin_rnea: float) -> None:
    """The generated kernels alone, one thread, through the driver every public call uses."""
    import numpy as np

    from motorcap.dynamics.driver import drive
    from motorcap.dynamics.lanes import lane_kernel

    pin_aba = pinocchio_rate(algorithm="aba")
    q, qd, qdd = states(robot, 10_000)
    arm = robot.chain.armature[None].copy()
    for name, algorithm, inputs, peer in (("inverse (RNEA)", "rnea", (q, qd, qdd), pin_rnea),
                                          ("forward (ABA)", "aba", (q, qd, qdd, arm), pin_aba)):
        k = lane_kernel(robot.chain, algorithm)
        xs = [np.ascontiguousarray(x) for x in inputs]
        out = np.empty((len(q), k.outputs))
        P = np.ascontiguousarray(k.params)
        rate = len(q) / best_time(lambda k=k, xs=xs, out=out, P=P: drive(k.fn.address, P.ctypes.data, xs, out, 0,
                                                                        len(q)), 20)
        print(f"lane kernels, {name}, 1 thread, batch 10000: {rate:,.0f} states/s = "
              f"{rate / peer:.1f}x pinocchio per state ({peer:,.0f}/s)")


def one_state_report(robot: motorcap.Robot) -> None:
    """One state per call, the way a controller or an optimiser calls: motorcap's public calls
    against Pinocchio's rnea, aba, crba and computeGeneralizedGravity (median of 5 x 2000 calls)."""
    import timeit

    import pinocchio as pin
    from tests.conftest import pin_puma

    model, _ = pin_puma()
    data = model.createData()
    q, qd, qdd = (x[0] for x in states(robot, 1))

    def us(fn: object) -> float:
        fn()  # type: ignore[operator]
        return float(np.median([timeit.timeit(fn, number=2000) / 2000 for _ in range(5)])) * 1e6  # type: ignore[arg-type]

    pairs = (("inverse dynamics", lambda: robot.inverse_dynamics(q, qd, qdd),
              lambda: pin.rnea(model, data, q, qd, qdd)),
             ("forward dynamics", lambda: robot.forward_dynamics(q, qd, qdd), lambda: pin.aba(model, data, q, qd, qdd)),
             ("mass matrix", lambda: robot.mass_matrix(q), lambda: pin.crba(model, data, q)),
             ("gravity", lambda: robot.gravity_torques(q), lambda: pin.computeGeneralizedGravity(model, data, q)))
    print("one state per call (µs):")
    for name, ours, theirs in pairs:
        a, b = us(ours), us(theirs)
        print(f"  {name:17s} motorcap {a:6.1f}  pinocchio {b:5.2f}  ratio {a / b:5.1f}x slower")


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--memory":
        peak_memory_child(int(sys.argv[2]))
    else:
        main()
        one_state_report(motorcap.load_robot("puma560"))
