"""What a command starts before its own code loads: its ``early`` default names a function
here, which :func:`motorcap.cli.run.start_early` calls with the parsed arguments.

This module imports :mod:`motorcap.trials.warmup` only for a closed loop, and the study's set-up
only for a study, so the work it starts runs while the command's own code (pandas, the study's
steps, the report) loads.
"""

from __future__ import annotations

import argparse
import contextlib
import subprocess
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from motorcap.study.spec import Study


def servo_loop(args: argparse.Namespace) -> subprocess.Popen[bytes] | None:
    """Start compiling the servo loop in a child process (:func:`motorcap.trials.warmup.start`)
    when the command runs a closed loop: a study (its file says whether; an unneeded child is
    ended), or ``--mode closed-loop``."""
    if getattr(args, "mode", "closed-loop") != "closed-loop":
        return None
    from motorcap.trials import warmup  # numba: only when a closed loop may run

    return warmup.start()


def study(args: argparse.Namespace) -> subprocess.Popen[bytes] | None:
    """For ``reproduce`` and ``study``: the servo loop's warm-up (:func:`servo_loop`), and the
    study set up and its model budget computing in a forked worker while the command's code
    loads (``args.aside``, :func:`motorcap.study.setup.budget_aside`; None where no core is idle
    or the study does not load: the command then says why)."""
    started = servo_loop(args)
    from motorcap.study.setup import budget_aside  # the set-up's modules, none of them pandas

    args.aside = None
    with contextlib.suppress(Exception):  # the command loads the study again, and says what is wrong
        args.aside = budget_aside(study_of(args))
    return started


def study_of(args: argparse.Namespace) -> Study:
    """The study a ``reproduce`` or ``study`` command runs (``--quick``: its quick variant)."""
    from motorcap.study.spec import load_study, paper_study

    if args.handler == "study:cmd_reproduce":
        return paper_study(quick=args.quick)
    chosen = load_study(args.file)
    return chosen.quick() if args.quick else chosen
