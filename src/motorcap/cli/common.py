"""What several commands share once their robot is known: loading it, its target, gains and
controller, the reaching task motorcap chooses, and saying what was chosen."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from motorcap.cli.options import parse_floats
from motorcap.cli.output import say
from motorcap.control.controller import Controller, controller_with_gains
from motorcap.exceptions import InvalidParameterError
from motorcap.geometry import unit_direction
from motorcap.robots import load_robot
from motorcap.robots.model import Robot
from motorcap.tables import Table
from motorcap.task import ReachingTask, TaskChoice, choose_task
from motorcap.units import INCH


def configuration(robot: Robot, text: str) -> np.ndarray:
    """A named configuration (``qn``) or comma-separated radians."""
    if text and (text[0].isalpha() or text[0] == "_"):
        return np.asarray(robot.configuration(text), dtype=np.float64)
    q = parse_floats(text, "--q", robot.dof)
    outside = np.flatnonzero((q < robot.lower_limits) | (q > robot.upper_limits))
    if outside.size:
        j = int(outside[0])
        raise InvalidParameterError("--q", text, f"{robot.joint_names[j]} = {q[j]:.6g} is outside its limits "
                                    f"[{robot.lower_limits[j]:.6g}, {robot.upper_limits[j]:.6g}]; give a "
                                    "configuration the robot can take")
    return q


def load(args: argparse.Namespace, name: str | None = None) -> Robot:
    """The robot of ``args`` (or ``name``) with ``--ee``; says which end-effector it chose and warns."""
    robot = load_robot(name or args.robot, end_effector=getattr(args, "ee", None))
    for note in robot.notes:
        if note.startswith(("end-effector", "warning:")):
            say(f"{robot.name}: {note}")
    return robot


def robot_spec_name(text: str) -> str:
    """How a map or sweep spec names its robot: the built-in name, or the file's absolute path."""
    return str(Path(text).resolve()) if Path(text).exists() else text


def task_choice(args: argparse.Namespace, robot: Robot) -> TaskChoice:
    """The reaching task from ``--q``, ``--direction`` and ``--distances-in``, choosing what is not
    given (:func:`motorcap.task.choose_task`) and saying what it chose."""
    q = configuration(robot, args.q) if args.q else None
    distances = args.distances_in * INCH if args.distances_in is not None else None
    choice = choose_task(robot, q, args.direction, distances)
    for note in choice.notes:
        say(f"{robot.name}: chose {note}")
    for warning in choice.warnings:
        say(f"{robot.name}: {warning}")
    return choice


def human_task(args: argparse.Namespace, robot: Robot, conditions: Table) -> tuple[ReachingTask, Table]:
    """The reaching task for human ``conditions`` (``distance_m`` ...) and the conditions at its
    distances.  A robot with a named ``qg`` and no task options gets the human's distances; the
    conditions at distances the task does not have are left out, and said."""
    if args.distances_in is None and not args.q and args.direction is None and "qg" in robot.configurations:
        # the human's distances, in inches to 12 digits (as if given on the command line)
        args.distances_in = np.array([float(f"{d / INCH:.12g}") for d in sorted(set(conditions["distance_m"]))])
    task = task_choice(args, robot).task
    kept = np.isin(np.round(conditions["distance_m"], 9), np.round(task.distances_m, 9))
    if not kept.all():
        dropped = sorted({float(d) / INCH for d in conditions["distance_m"][~kept]})
        say(f"{robot.name}: human conditions at {', '.join(f'{d:g}' for d in dropped)} in left out "
            "(not distances of the task)")
    if not kept.any():
        raise InvalidParameterError("--distances-in", args.distances_in,
                                    "no human condition is at one of the task's distances")
    return task, conditions.take(kept)


def per_joint(name: str, values: np.ndarray | None, robot: Robot) -> tuple[float, ...] | None:
    """A parsed per-joint option as a tuple of ``robot.dof`` values (None where not given)."""
    if values is None:
        return None
    if values.size != robot.dof:
        raise InvalidParameterError(name, ",".join(f"{v:g}" for v in values),
                                    f"expected {robot.dof} comma-separated numbers, got {values.size}")
    return tuple(float(x) for x in values)


def gains(args: argparse.Namespace, robot: Robot) -> tuple[tuple[float, ...] | None, tuple[float, ...] | None]:
    """``--kp`` and ``--kv`` as per-joint tuples for ``robot`` (None where not given)."""
    return per_joint("--kp", args.kp, robot), per_joint("--kv", args.kv, robot)


def controller(args: argparse.Namespace, robot: Robot, q_ref: np.ndarray) -> Controller:
    return controller_with_gains(robot, q_ref, args.controller, *gains(args, robot))


def direction3(direction: object) -> tuple[float, float, float]:
    """A unit direction from a parsed ``--direction`` (``-y``, an array) or a task's vector."""
    u = unit_direction(direction)  # type: ignore[arg-type]
    return float(u[0]), float(u[1]), float(u[2])
