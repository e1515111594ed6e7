"""Compile the closed-loop kernels in a second process while the first one computes.

On an empty cache the servo loop takes a third of a first ``motorcap reproduce`` to compile
(7 s of 23 s on 2 cores).  Its types do not depend on the robot (the plant's kernels are C
pointers), and the study runs the quasi-static experiment first, which does not need it; so
:func:`start` compiles it, for a one-joint pendulum, in a child process on the other core
meanwhile, and numba's on-disk cache hands it to the first process, which would otherwise
compile it itself.  Nothing is started when the cache already holds the servo loop, or when
no second CPU is free (:func:`threads_deserved`).

Run as ``python -m motorcap.trials.warmup``.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from motorcap.control.controller import Controller
from motorcap.dynamics.lanes import lane_kernel
from motorcap.dynamics.threads import threads_deserved
from motorcap.robots.model import Frame, Joint, Link, Robot
from motorcap.trials import _servo_kernel
from motorcap.trials.closed_loop import simulate
from motorcap.trials.servo import ServoSettings


def servo_loop_cached() -> bool:
    """Whether numba's cache (where ``NUMBA_CACHE_DIR`` or the install puts it) holds a compiled
    servo loop."""
    try:
        folder = Path(_servo_kernel.run_groups._cache._cache_path)
    except AttributeError:  # another numba: assume nothing is cached (the child then finds it fast)
        return False
    return any(folder.glob("_servo_kernel.run_groups-*.nbi"))


def start() -> subprocess.Popen[bytes] | None:
    """Compile the servo loop in a child process, unless it is cached or no second CPU is free;
    returns the process (or None)."""
    if servo_loop_cached() or threads_deserved(2, seconds_each=5.0) < 2:
        return None
    argv = [sys.executable, "-m", "motorcap.trials.warmup"]
    try:
        return subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL, env=os.environ.copy())
    except OSError:  # no process to spare: compile in this one when needed
        return None


def finish(process: subprocess.Popen[bytes] | None, robot: Robot, timeout_s: float = 120.0) -> None:
    """Compile ``robot``'s plant kernel (ABA) here, then wait for the child (it only fills the
    cache: its result and failure do not matter)."""
    if process is None:
        return
    lane_kernel(robot.chain, "aba")  # meanwhile: the other half of what the closed loop needs
    try:
        process.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        process.kill()


def pendulum() -> Robot:
    """A one-joint pendulum: its lane kernels compile in a fraction of a second, and the servo
    loop compiled for it serves every robot (the loop takes the kernels as C pointers)."""
    joint = Joint("j1", "revolute", np.eye(4), np.array([0.0, 0.0, 1.0]), torque_limit=100.0, velocity_limit=10.0,
                  viscous=0.1, coulomb_pos=0.1, coulomb_neg=-0.1)
    link = Link("l1", 1.0, np.array([0.3, 0.0, 0.0]), 0.01 * np.eye(3))
    return Robot("pendulum", (joint,), (link,), gravity=np.array([0.0, -9.81, 0.0]),
                 end_effector=Frame("tip", 0, np.eye(4)))


def compile_closed_loop() -> None:
    """A short closed-loop trial of :func:`pendulum`: compiles the servo loop into the cache."""
    robot = pendulum()
    ctrl = Controller("pd-feedforward", np.full(1, 100.0), np.full(1, 10.0))
    one = np.ones(1)
    simulate(robot, robot, ctrl, np.zeros((1, 1)), np.full((1, 1), 0.1), one, one, 0.002 * one, 0.002 * one,
             ServoSettings(rate_hz=1000.0, substeps=1))


if __name__ == "__main__":  # pragma: no cover - run in the child process
    compile_closed_loop()
