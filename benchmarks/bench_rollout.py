"""The paper's closed-loop grid: motorcap's servo kernel against ``mujoco.rollout`` of the same trials.

Run:  python benchmarks/bench_rollout.py [--threads N] [--repeat K] [--competitor]
(``--competitor``: the same while another process spins on one core; each time is the best of
``--repeat`` runs, 3 by default, for both)
The PUMA 560 without friction (MuJoCo's friction loss is a constraint, not motorcap's smoothed
law, so both run the rigid-body part alone) is written as MJCF from motorcap's own model.  First
the model agreement: mass matrix (``mj_fullM``, armature included), bias forces (``qfrc_bias``
against RNEA with q̈ = 0) and the end-effector position at random states.  Then the grid (3 mass
errors × 4 distances × T_mt 0.18..1.00 s, 996 trials and their 332 δ = 0 twins, 1 kHz) as
``mujoco.rollout``: the PD + feedforward servo as one ``general`` actuator per joint
(``τ = kp (ctrl − q) − kv q̇``, ``ctrl = q_d + (kv q̇_d + τ_ff)/kp``, the force clipped to the
torque limit), its open-loop ``ctrl`` sequence from the reference and the model's RNEA; each trial
runs to its own read time (trials of equal length share a call) on the same thread count.
MuJoCo with ``Euler`` evaluates the actuators once per 1 ms step, a zero-order hold like the
servo's; with ``RK4`` it does the same work per tick as motorcap (4 evaluations) but
re-evaluates the PD law within the tick.  Prints both times, the ratio, and how far the errors
at G agree with motorcap's.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import motorcap
from motorcap.control.controller import default_controller
from motorcap.geometry import along
from motorcap.task import reaching_task, tmt_sweep
from motorcap.trials.closed_loop import _paths, _static_start, closed_loop_trials
from motorcap.trials.quasi_static import speeds_grid
from motorcap.trials.servo import ServoSettings

DELTAS = (-0.01, -0.006, -0.002)


def frictionless_puma() -> motorcap.Robot:
    """The PUMA without friction, with the two published inertia tensors that are not physical (link 1's
    is only Izz, link 3's breaks A + B >= C, which MuJoCo refuses) made physical for both simulators:
    link 1's Ixx = Iyy = Izz / 2 (it only turns about z), link 3's Izz = Ixx + Iyy."""
    puma = motorcap.load_robot("puma560")
    links = list(puma.links)
    I1 = links[0].inertia.copy()
    I1[0, 0] = I1[1, 1] = I1[2, 2] / 2
    I3 = links[2].inertia.copy()
    I3[2, 2] = I3[0, 0] + I3[1, 1]
    links[0] = dataclasses.replace(links[0], inertia=I1)
    links[2] = dataclasses.replace(links[2], inertia=I3)
    return puma.replace(links=tuple(links), joints=tuple(dataclasses.replace(j, viscous=0.0, coulomb_pos=0.0,
                                                                             coulomb_neg=0.0) for j in puma.joints))


def _quat(R: np.ndarray) -> str:
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R).reshape(-1))
    return " ".join(f"{x:.17g}" for x in q)


def mjcf(robot: motorcap.Robot, ctrl, integrator: str) -> str:
    """The robot as MJCF: one body per joint at its placement, the link's inertia about its COM."""
    body, close = "", ""
    for j, link in zip(robot.joints, robot.links, strict=True):
        T = j.placement
        I = link.inertia
        full = " ".join(f"{x:.17g}" for x in (I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]))
        body += (f'<body name="{link.name}" pos="{" ".join(f"{x:.17g}" for x in T[:3, 3])}" quat="{_quat(T[:3, :3])}">'
                 f'<joint name="{j.name}" type="hinge" axis="{" ".join(f"{x:.17g}" for x in j.axis)}" '
                 f'armature="{j.armature:.17g}" limited="false"/>'
                 f'<inertial pos="{" ".join(f"{x:.17g}" for x in link.com)}" mass="{max(link.mass, 1e-12):.17g}" '
                 f'fullinertia="{full}"/>')
        close += "</body>"
    ee = robot.end_effector.offset[:3, 3]
    body += f'<site name="ee" pos="{" ".join(f"{x:.17g}" for x in ee)}"/>' + close
    acts = "".join(f'<general joint="{j.name}" gainprm="{kp:.17g}" biastype="affine" biasprm="0 {-kp:.17g} {-kv:.17g}" '
                   f'forcelimited="true" forcerange="{-lim:.17g} {lim:.17g}"/>'
                   for j, kp, kv, lim in zip(robot.joints, ctrl.kp, ctrl.kv, robot.torque_limits, strict=True))
    B = robot.base
    g = " ".join(f"{x:.17g}" for x in robot.gravity)
    base = " ".join(f"{x:.17g}" for x in B[:3, 3])
    return (f'<mujoco><option timestep="0.001" integrator="{integrator}" gravity="{g}"><flag contact="disable" '
            f'constraint="disable"/></option><worldbody><body name="base" pos="{base}" '
            f'quat="{_quat(B[:3, :3])}">{body}</body></worldbody><actuator>{acts}</actuator></mujoco>')


def agreement(robot: motorcap.Robot, ctrl) -> tuple[float, float, float]:
    """Worst relative differences of M, bias forces and end-effector position at 20 random states."""
    import mujoco

    m = mujoco.MjModel.from_xml_string(mjcf(robot, ctrl, "Euler"))
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    worst = [0.0, 0.0, 0.0]
    M = np.zeros((m.nv, m.nv))
    for _ in range(20):
        q, qd = rng.uniform(-2, 2, robot.dof), rng.uniform(-1, 1, robot.dof)
        d.qpos[:], d.qvel[:] = q, qd
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, M)
        ours_M = robot.mass_matrix(q)
        ours_b = robot.inverse_dynamics(q, qd, np.zeros(robot.dof))
        ours_p = robot.forward_kinematics(q).position
        worst[0] = max(worst[0], np.abs(M - ours_M).max() / np.abs(ours_M).max())
        worst[1] = max(worst[1], np.abs(d.qfrc_bias - ours_b).max() / np.abs(ours_b).max())
        worst[2] = max(worst[2], np.abs(d.site_xpos[0] - ours_p).max() / np.abs(ours_p).max())
    return worst[0], worst[1], worst[2]


def mujoco_grid(robot, task, speeds, ctrl, integrator: str, threads: int) -> tuple[float, np.ndarray]:
    """Every trial (and its twins) through mujoco.rollout; returns the wall time and d_along (J+1, N)."""
    import mujoco
    from mujoco import rollout

    settings = ServoSettings(rate_hz=1000.0, substeps=1)
    P = _paths(task, speeds, settings)
    actuals = [robot.with_mass_error(x) for x in (*DELTAS, 0.0)]
    models = [mujoco.MjModel.from_xml_string(mjcf(a, ctrl, integrator)) for a in actuals]
    datas = [mujoco.MjData(models[0]) for _ in range(threads)]
    ticks = np.floor(P.t_read * 1000.0).astype(int) + 1  # state i is at (i + 1) ms: the last two bracket t_read
    # the reference and its feedforward at every tick of every trial, outside the timed part
    refs = []
    for b in range(len(speeds)):
        t = np.arange(ticks[b]) * 1e-3
        t_acc = P.rho[b] / P.accel[b]
        s = np.where(t < t_acc, 0.5 * P.accel[b] * t**2, 0.5 * P.accel[b] * t_acc**2 + P.rho[b] * (t - t_acc))
        sd = np.where(t < t_acc, P.accel[b] * t, P.rho[b])
        sdd = np.where(t < t_acc, P.accel[b], 0.0)
        q = P.q_pre[b] + s[:, None] * P.theta[b]
        qd, qdd = sd[:, None] * P.theta[b], sdd[:, None] * P.theta[b]
        ff = robot.inverse_dynamics(q, qd, qdd)
        refs.append((q + (ctrl.kv * qd + ff) / ctrl.kp)[None])
    starts = [_static_start(robot, a, ctrl, P.q_pre) for a in actuals]
    d_along = np.zeros((len(actuals), len(speeds)))
    t0 = time.perf_counter()
    for length in np.unique(ticks):
        rows = np.flatnonzero(ticks == length)
        batch_models = [m for m in models for _ in rows]
        nstate = mujoco.mj_stateSize(models[0], mujoco.mjtState.mjSTATE_FULLPHYSICS)
        init = np.zeros((len(batch_models), nstate))
        init[:, 1:1 + robot.dof] = np.concatenate([s[rows] for s in starts])  # [time, qpos, qvel, ...]
        control = np.concatenate([refs[b] for b in rows] * len(models))
        state, _ = rollout.rollout(batch_models, datas, init, control, persistent_pool=True)
        q_end = state[:, -2:, 1:1 + robot.dof]  # the ticks around the read time
        frac = P.t_read[rows] * 1000.0 - (length - 1)
        q_read = q_end[:, 0] + np.tile(frac, len(models))[:, None] * (q_end[:, 1] - q_end[:, 0])
        for j, a in enumerate(actuals):
            qj = q_read[j * len(rows):(j + 1) * len(rows)]
            goal = robot.forward_kinematics(task.q_goal).position
            d_along[j, rows] = along(a.forward_kinematics(qj).position - goal, task.direction)
    wall = time.perf_counter() - t0
    rollout.shutdown_persistent_pool()
    return wall, d_along


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=min(2, os.cpu_count() or 1))
    ap.add_argument("--competitor", action="store_true", help="run beside a process spinning on one core")
    ap.add_argument("--repeat", type=int, default=3, help="best of this many runs of each")
    args = ap.parse_args()
    import subprocess

    import mujoco

    spinner = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if args.competitor else None
    try:
        compare(args.threads, mujoco.__version__, spinner is not None, args.repeat)
    finally:
        if spinner is not None:
            spinner.kill()


def compare(threads: int, version: str, competitor: bool, repeat: int) -> None:
    robot = frictionless_puma()
    task = reaching_task(robot, robot.configuration("qg"))
    speeds = speeds_grid(task, tmt_sweep(0.18, 1.0, 0.01))
    ctrl = default_controller(robot, task.q_goal)
    print(f"machine: {platform.machine()}, {os.cpu_count()} CPUs, {threads} threads each; MuJoCo {version}, "
          f"motorcap {motorcap.__version__}; {'beside a process spinning on one core' if competitor else 'idle'}")
    m, b, p = agreement(robot, ctrl)
    print(f"model agreement at 20 random states (worst relative): mass matrix {m:.1e}, bias forces {b:.1e}, "
          f"end-effector {p:.1e}")
    os.environ["NUMBA_NUM_THREADS"] = str(threads)
    closed_loop_trials(robot, task, [-0.01], speeds.take(np.arange(2)), controller=ctrl)  # compile / load caches
    ours = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        table = closed_loop_trials(robot, task, DELTAS, speeds, controller=ctrl)
        ours = min(ours, time.perf_counter() - t0)
    ours_d = table["d_along_m"].to_numpy().reshape(len(DELTAS), -1)
    ours_part = table["model_part_d_along_m"].to_numpy().reshape(len(DELTAS), -1)
    print(f"motorcap closed_loop_trials (RK4, zero-order hold, the whole table): {ours:.2f} s (best of {repeat})")
    for integrator in ("Euler", "RK4"):
        runs = [mujoco_grid(robot, task, speeds, ctrl, integrator, threads) for _ in range(repeat)]
        wall, d = min(runs, key=lambda run: run[0])
        rel = np.abs(d[:len(DELTAS)] - ours_d) / np.abs(ours_d)
        part = d[:len(DELTAS)] - d[len(DELTAS)]  # each trial minus its δ = 0 twin: the model error's part
        rel_part = np.abs(part - ours_part) / np.abs(ours_part)
        print(f"mujoco.rollout {integrator:5s}: {wall:.2f} s (best of {repeat}) = {wall / ours:.1f}x motorcap's time; "
              f"against motorcap's, d along the task differs by median {np.median(rel):.1e} (worst {rel.max():.1e}), "
              f"its model-error part by median {np.median(rel_part):.1e} (worst {rel_part.max():.1e})")


if __name__ == "__main__":
    main()
