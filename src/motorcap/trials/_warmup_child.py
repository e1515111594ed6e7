"""The child process of :mod:`motorcap.trials.warmup`: one short closed-loop trial of a
one-joint pendulum, which builds the servo loop into the kernel cache
(:mod:`motorcap.trials.servo_code`) on the way.

Run as ``python -m motorcap.trials._warmup_child``.
"""

from __future__ import annotations

import numpy as np

from motorcap.control.controller import Controller
from motorcap.robots.model import Frame, Joint, Link, Robot
from motorcap.trials.closed_loop import simulate
from motorcap.trials.servo import ServoSettings


def pendulum() -> Robot:
    """A one-joint pendulum: its lane kernels compile in milliseconds, and the servo loop
    compiled for it serves every robot (the loop takes the kernels as C functions)."""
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
