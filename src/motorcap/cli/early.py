"""What a command starts before its own code loads: its ``early`` default names a function
here, which :func:`motorcap.cli.run.start_early` calls with the parsed arguments.

This module imports :mod:`motorcap.trials.warmup` (a quarter of a second) only for a closed loop,
so the work it starts runs while the command's own code (pandas, scipy, numba, the study)
loads.
"""

from __future__ import annotations

import argparse
import subprocess


def servo_loop(args: argparse.Namespace) -> subprocess.Popen[bytes] | None:
    """Start compiling the servo loop in a child process (:func:`motorcap.trials.warmup.start`)
    when the command runs a closed loop: a study (its file says whether; an unneeded child is
    ended), or ``--mode closed-loop``."""
    if getattr(args, "mode", "closed-loop") != "closed-loop":
        return None
    from motorcap.trials import warmup  # numba: only when a closed loop may run

    return warmup.start()
