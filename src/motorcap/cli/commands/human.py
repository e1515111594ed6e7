"""``motorcap fitts``, ``feasibility`` and ``compare``: the human's Fitts' law, whether the robot
can reproduce the human's movements, and robots ranked by pI_p."""

from __future__ import annotations

import argparse

import numpy as np

from motorcap._io import atomic_write_text
from motorcap.cli.common import controller, gains, human_task, load, task_choice
from motorcap.cli.output import print_json
from motorcap.compare.budget import model_budget, random_mass_errors
from motorcap.compare.ranking import RankEntry, rank_robots
from motorcap.compare.transfer import feasibility
from motorcap.control.controller import controller_with_gains
from motorcap.exceptions import InvalidParameterError
from motorcap.human.datasets import human_conditions
from motorcap.report.budget import budget_summary, format_budget
from motorcap.report.human import feasibility_summary, format_feasibility, format_ranking
from motorcap.tables import Table
from motorcap.units import INCH


def cmd_feasibility(args: argparse.Namespace) -> None:
    robot = load(args)
    conditions, _ = human_conditions(args.human, args.dataset)
    task, kept = human_task(args, robot, conditions)
    if args.mode == "closed-loop":
        from motorcap.trials import warmup  # numba: only for a closed loop

        warmup.finish(args.started, robot)  # the servo loop compiled meanwhile (cli/early.py)
    ctrl = controller(args, robot, task.q_goal)
    table = feasibility(robot, kept, mass_error=args.mass_error, task=task, controller=ctrl, mode=args.mode)
    if args.json:
        s = feasibility_summary(table, robot.name, args.mass_error, args.mode)
        s["controller"] = {"kind": ctrl.kind, "kp": ctrl.kp.tolist(), "kv": ctrl.kv.tolist()}
        print_json(s)
    else:
        print(format_feasibility(table, f"{robot.name}, {args.mode}, mass error {args.mass_error:+g}, controller "
                                        f"{ctrl.kind} (kp = [{', '.join(f'{k:.4g}' for k in ctrl.kp)}])"))


def cmd_budget(args: argparse.Namespace) -> None:
    robot = load(args)
    if (args.width_in is None) != (args.tmt_s is None):
        raise InvalidParameterError("--width-in/--tmt-s", (args.width_in, args.tmt_s), "give both, or neither")
    if args.width_in is not None:
        if args.human or args.dataset:
            raise InvalidParameterError("--width-in", args.width_in[0], "give it or --human/--dataset, not both")
        W, T = float(args.width_in[0]), float(args.tmt_s[0])
        if not (np.isfinite(W) and W > 0 and np.isfinite(T) and T > 0):
            raise InvalidParameterError("--width-in/--tmt-s", (W, T), "must be finite and > 0 (in, s)")
        task = task_choice(args, robot).task
        conditions = Table({"distance_m": task.distances_m, "width_m": W * INCH, "mt_s": T})
    else:
        task, conditions = human_task(args, robot, human_conditions(args.human, args.dataset)[0])
    ctrl = controller(args, robot, task.q_goal)
    if args.mass_sd is not None and not (np.isfinite(args.mass_sd) and args.mass_sd > 0):
        raise InvalidParameterError("--mass-sd", args.mass_sd, "must be a relative SD > 0, e.g. 0.01")
    table = model_budget(robot, task, conditions, ctrl, mass_error=args.mass_error)
    random = random_mass_errors(table, args.mass_sd)
    if args.csv:
        atomic_write_text(args.csv, table.to_csv(index=False))
    if args.json:
        print_json(budget_summary(table, robot.name, args.mass_error, random))
    else:
        print(format_budget(table, f"{robot.name}: model-accuracy budget, quasi-static, along "
                                   f"{np.round(task.direction, 3).tolist()}, controller {ctrl.kind}", random=random))


def cmd_compare(args: argparse.Namespace) -> None:
    if args.distances_in is None:
        args.distances_in = np.array([2.0])
    entries = []
    for name in args.robots:
        robot = load(args, name)
        task = task_choice(args, robot).task
        kp, kv = gains(args, robot)
        for kind in args.controllers:
            ctrl = controller_with_gains(robot, task.q_goal, kind, kp, kv)
            for k, D in enumerate(task.distances_m):
                for delta in args.mass_errors:
                    label = f"{robot.name} {kind} δ={delta:+.2%}"
                    if task.distances_m.size > 1:
                        label += f" D={D / INCH:g} in"
                    entries.append(RankEntry(label, robot, robot.with_mass_error(delta), ctrl, task.q_goal,
                                             task.theta_diff[k], task.direction))
    table = rank_robots(entries)
    if args.json:
        print_json({"ranking": table.records(),
                    "units": {"pIp_per_m_s2": "1/(m·s²) with rho = 1/T_mt", "c_m_s2": "m·s²", "a_m": "m"}})
    else:
        print(format_ranking(table))
