"""``motorcap pip``: Eq. 3 at one configuration (a module of its own, so that it loads no
tables, fitting or closed-loop code)."""

from __future__ import annotations

import argparse

import numpy as np

from motorcap.cli.common import configuration, controller, load, per_joint
from motorcap.cli.output import print_json
from motorcap.constraint.error import pseudo_index
from motorcap.geometry import unit_direction
from motorcap.report.pip import format_pip, pip_summary


def cmd_pip(args: argparse.Namespace) -> None:
    robot = load(args)
    q = configuration(robot, args.q)
    qdot0 = np.asarray(per_joint("--qdot0", args.qdot0, robot))
    actual = robot.with_mass_error(args.mass_error)
    ctrl = controller(args, robot, q)
    direction = unit_direction(args.direction) if args.direction is not None else None
    result = pseudo_index(robot, actual, ctrl, q, qdot0, allow_singular=args.allow_singular)
    summary = pip_summary(robot.name, q, qdot0, args.mass_error, ctrl, result, direction)
    print_json(summary) if args.json else print(format_pip(summary))
