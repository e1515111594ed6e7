"""Compile the closed-loop kernels in a second process while the first one computes.

On an empty cache the servo loop is most of a first ``motorcap reproduce``: numba takes 6-20 s
to compile it, and everything else the study computes, under 2 s.  It does not depend on the
robot (the plant's kernels are C functions), so :func:`start` builds it, for a one-joint
pendulum, in a child process (:mod:`motorcap.trials._warmup_child`) on another core, and the
kernel cache hands it to this process (:mod:`motorcap.trials.servo_code`), which would
otherwise build it itself.  The closed-loop commands start the child before their own code
loads; the study runs the closed loop last.  Nothing is started when the cache already holds
the servo loop, or when no second CPU is free (:func:`threads_deserved`).

This module imports neither numba nor the study's code: starting costs milliseconds.
"""

from __future__ import annotations

import os
import subprocess
import sys

from motorcap.dynamics.chain import HasChain
from motorcap.dynamics.lanes import lane_kernel
from motorcap.dynamics.threads import threads_deserved
from motorcap.trials.servo_code import cached_servo_loop


def servo_loop_cached() -> bool:
    """Whether the kernel cache holds the compiled servo loop (it is then linked, once)."""
    return cached_servo_loop() is not None


def start() -> subprocess.Popen[bytes] | None:
    """Compile the servo loop in a child process, unless it is cached or no second CPU is free;
    returns the process (or None)."""
    if servo_loop_cached() or threads_deserved(2, seconds_each=5.0) < 2:
        return None
    argv = [sys.executable, "-m", "motorcap.trials._warmup_child"]
    try:
        return subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL, env=os.environ.copy())
    except OSError:  # no process to spare: compile in this one when needed
        return None


def finish(process: subprocess.Popen[bytes] | None, robot: HasChain, timeout_s: float = 120.0) -> None:
    """Compile ``robot``'s plant kernel (ABA) here, then wait for the child (it only fills the
    cache: its result and failure do not matter)."""
    if process is None:
        return
    lane_kernel(robot.chain, "aba")  # meanwhile: the other half of what the closed loop needs
    try:
        process.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        process.kill()


def stop(process: subprocess.Popen[bytes] | None) -> None:
    """End the child if it still runs (the command failed, or needs no closed loop)."""
    if process is not None and process.poll() is None:
        process.kill()
        process.wait()
