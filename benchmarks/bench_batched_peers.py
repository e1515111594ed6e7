"""motorcap's public batched dynamics against Pinocchio's own batched C++, same run, same threads.

Run:  python benchmarks/bench_batched_peers.py
PUMA 560, batches of 1, 100, 10^4 and 10^5 states, on numba's default thread count and the
same count for Pinocchio: ``inverse_dynamics`` against ``pin.rneaInParallel``,
``forward_dynamics`` against ``pin.abaInParallel`` (friction off, armature on, both sides),
``mass_matrix`` against ``pin.crba`` called per state. Prints ns per state and the ratio
(> 1: motorcap faster). Targets of the open issue: >= 5x both parallel peers at 10^4.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.bench_dynamics import best_time
from tests.conftest import pin_puma

import motorcap


def compare(robot: motorcap.Robot, model, threads: int, batch: int) -> None:
    import pinocchio as pin

    rng = np.random.default_rng(0)
    q, v, a = (rng.uniform(-1, 1, (batch, 6)) for _ in range(3))
    qT, vT, aT = (np.asfortranarray(x.T) for x in (q, v, a))
    pool = pin.ModelPool(model, max(threads, 1))
    tau = robot.inverse_dynamics(q, v, a, friction=False)
    tauT = np.asfortranarray(tau.T)
    data = model.createData()
    n_crba = min(batch, 2000)
    reps = 5 if batch >= 10_000 else 50
    rows = [
        ("inverse dynamics", lambda: robot.inverse_dynamics(q, v, a, friction=False),
         lambda: pin.rneaInParallel(threads, pool, qT, vT, aT), "rneaInParallel", batch),
        ("forward dynamics", lambda: robot.forward_dynamics(q, v, tau, friction=False),
         lambda: pin.abaInParallel(threads, pool, qT, vT, tauT), "abaInParallel", batch),
        ("mass matrix", lambda: robot.mass_matrix(q),
         lambda: [pin.crba(model, data, q[i]) for i in range(n_crba)], "crba per state", n_crba),
    ]
    for name, ours, theirs, peer, peer_states in rows:
        ours(), theirs()
        t_ours = best_time(ours, reps) / batch * 1e9
        t_peer = best_time(theirs, reps) / peer_states * 1e9
        print(f"batch {batch:>6}: {name:16s} motorcap {t_ours:9.0f} ns/state   {peer:15s} {t_peer:9.0f} ns/state"
              f"   ratio {t_peer / t_ours:5.2f}x")


def main() -> None:
    robot = motorcap.load_robot("puma560")
    model, _ = pin_puma()
    threads = numba.get_num_threads()
    print(f"threads: {threads} (motorcap and Pinocchio alike)")
    for batch in (1, 100, 10_000, 100_000):
        compare(robot, model, threads, batch)


if __name__ == "__main__":
    main()
