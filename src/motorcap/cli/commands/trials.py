"""``motorcap pip``, ``trials``, ``convert-log`` and ``fit``: the speed-accuracy constraint,
the virtual experiment, measured data and the fit of ``d = a + c ρ²``."""

from __future__ import annotations

import argparse
from typing import Any

from motorcap._io import atomic_write_text
from motorcap.cli.common import configuration, controller, gains, load, task_choice
from motorcap.cli.output import announce, print_json, progress_bar, say
from motorcap.human.datasets import load_dataset
from motorcap.tables import Table, read_csv
from motorcap.task import tmt_sweep
from motorcap.trials.agreement import agreement_counts, agreement_sentence
from motorcap.trials.closed_loop import run_closed_loop
from motorcap.trials.measured import errors_from_joint_log
from motorcap.trials.quasi_static import fitts_grid, quasi_static_table, speeds_grid
from motorcap.trials.servo import ServoSettings


def cmd_trials(args: argparse.Namespace) -> None:
    robot = load(args)
    gains(args, robot)  # a wrong gain count is said before the task is chosen (seconds on a new arm)
    choice = task_choice(args, robot)
    task = choice.task
    if args.fitts_speeds:
        speeds = fitts_grid(task, load_dataset(args.fitts_speeds))
    else:
        speeds = speeds_grid(task, tmt_sweep(*args.tmt))
    ctrl = controller(args, robot, task.q_goal)
    summary: dict[str, Any] = {"out": str(args.out), "mode": args.mode, "robot": robot.name,
                               "mass_errors": args.mass_errors, "distances_m": task.distances_m.tolist(),
                               "q_goal": task.q_goal.tolist(), "direction": task.direction.tolist(),
                               "chosen": list(choice.chosen), "choice_notes": list(choice.notes)}
    if args.mode == "quasi-static":
        table = quasi_static_table(robot, task, args.mass_errors, speeds, controller=ctrl)
    else:
        settings = ServoSettings(rate_hz=args.servo_rate, substeps=args.substeps, accel_per_s2=args.accel,
                                 quantization_rad=args.quantization, noise_rad=args.noise, seed=args.seed)
        from motorcap.trials import warmup  # numba: only for a closed loop

        warmup.finish(args.started, robot)  # the servo loop compiled meanwhile (cli/early.py)
        with progress_bar("closed loop", "trial") as bar:
            run = run_closed_loop(robot, task, args.mass_errors, speeds, ctrl, settings, progress=bar,
                                  notice=lambda text: announce(f"{robot.name}: {text}"))
        for note in run.notes:
            say(f"{robot.name}: chose {note}")
        table = Table.from_pandas(run.table)
        counts = agreement_counts(run.table)
        summary.update(servo_rate_hz=run.settings.rate_hz, substeps=run.settings.substeps,
                       servo_notes=list(run.notes), closed_loop=counts, verdict=agreement_sentence(counts))
    summary["trials"] = len(table)
    atomic_write_text(args.out, table.to_csv(float_format="%.17g"))
    if args.json:
        print_json(summary)
        return
    print(f"wrote {len(table)} {args.mode} trials of {robot.name} to {args.out}")
    if args.mode == "closed-loop":
        print(summary["verdict"])
        if summary["closed_loop"]["diverged_trials"]:
            print(f"{summary['closed_loop']['diverged_trials']} trials diverged (flagged in column 'diverged', "
                  "errors NaN): raise --substeps or --servo-rate, or lower --kp/--kv")


def cmd_convert_log(args: argparse.Namespace) -> None:
    robot = load(args)
    q_goal = configuration(robot, args.q)
    table = errors_from_joint_log(robot, read_csv(args.log), q_goal, source=str(args.log))
    atomic_write_text(args.out, Table.from_pandas(table).to_csv(float_format="%.17g"))
    print_json({"out": str(args.out), "trials": len(table)}) if args.json else print(
        f"wrote {len(table)} measured trials to {args.out}")


