"""``motorcap experiment plan | ingest | identify``: the paper's experiment on the user's own arm.

``plan`` writes the trials as trajectories the arm's controller runs; ``ingest`` reads the
robot's log (a rosbag2 or a joint-log CSV) against the plan and writes the measured trials;
``identify`` fits the model error that explains them.
"""

from __future__ import annotations

import argparse
import dataclasses
from typing import Any

import numpy as np

from motorcap._io import atomic_write_text
from motorcap.cli.common import configuration, controller, human_task, load, per_joint, robot_spec_name, task_choice
from motorcap.cli.output import print_json, say
from motorcap.control.controller import Controller
from motorcap.exceptions import InvalidParameterError
from motorcap.experiment.files import read_plan, write_plan
from motorcap.experiment.identify import identify
from motorcap.experiment.ingest import align, check_alignment, measure
from motorcap.experiment.log import read_log
from motorcap.experiment.plan import Plan, build_plan, with_predictions, within_limits
from motorcap.human.datasets import DEFAULT_DATASET, human_conditions
from motorcap.robots import load_robot
from motorcap.robots.model import Robot
from motorcap.tables import Table, read_csv
from motorcap.task import ReachingTask, tmt_sweep
from motorcap.trials.closed_loop import run_closed_loop
from motorcap.trials.quasi_static import fitts_grid, quasi_static_trials, speeds_grid
from motorcap.trials.servo import ServoSettings, choose_servo
from motorcap.units import INCH


def _duration(seconds: float) -> str:
    m, s = divmod(seconds, 60.0)
    return f"{int(m)} min {s:.1f} s" if m else f"{s:.1f} s"


def cmd_plan(args: argparse.Namespace) -> None:
    robot = load(args)
    if args.tmt is not None:
        task = task_choice(args, robot).task
        speeds = speeds_grid(task, tmt_sweep(*args.tmt))
    else:
        conditions, _ = human_conditions(None, args.fitts_speeds or DEFAULT_DATASET)
        task, kept = human_task(args, robot, conditions)
        speeds = fitts_grid(task, kept)
    ctrl = controller(args, robot, task.q_goal)
    accel = per_joint("--accel-limits", args.accel_limits, robot)
    if args.tmt is None and args.fitts_speeds is None:
        speeds = _feasible_speeds(robot, task, speeds, ctrl, args, accel)
    actual = robot.with_mass_error(args.mass_error)
    servo = choose_servo(robot, ctrl, task.q_goal, ServoSettings(rate_hz=args.servo_rate), [actual])
    for note in servo.notes:
        say(f"{robot.name}: chose {note}")
    assert servo.settings.rate_hz is not None and servo.settings.substeps is not None
    home = configuration(robot, args.home) if args.home else None
    plan = build_plan(robot, robot_spec_name(args.robot), task, speeds, ctrl, servo_rate_hz=servo.settings.rate_hz,
                      substeps=servo.settings.substeps, rate_hz=args.rate, dwell_s=args.dwell, home=home,
                      repeats=args.repeats, limit_margin=args.limit_margin, accel_limits=accel)
    trials = plan.speeds()
    predicted = {"quasi-static": quasi_static_trials(robot, task, [args.mass_error], trials, controller=ctrl)[
        ["dx_m", "dy_m", "dz_m"]].to_numpy()}
    if args.mode == "closed-loop":
        from motorcap.trials import warmup  # numba: only for a closed loop

        warmup.finish(args.started, robot)
        run = run_closed_loop(robot, task, [args.mass_error], trials, ctrl, servo.settings)
        predicted["closed-loop"] = run.table[["dx_m", "dy_m", "dz_m"]].to_numpy()
    plan = with_predictions(plan, args.mass_error, predicted)
    write_plan(plan, args.out, force=args.force)
    summary = {"out": str(args.out), "robot": robot.name, "trials": len(plan.trials), "duration_s": plan.duration_s,
               "rate_hz": plan.rate_hz, "servo_rate_hz": plan.servo_rate_hz, "controller": plan.controller.kind,
               "kp": plan.controller.kp.tolist(), "kv": plan.controller.kv.tolist(),
               "joint_names": list(plan.joint_names), "direction": task.direction.tolist(),
               "distances_m": task.distances_m.tolist(), "predicted_mass_error": args.mass_error}
    if args.json:
        print_json(summary)
        return
    print(f"wrote the plan of {len(plan.trials)} trials of {robot.name} to {args.out}: the experiment lasts "
          f"{_duration(plan.duration_s)} ({plan.duration_s:.3f} s), sampled at {plan.rate_hz:g} Hz")
    print(f"the arm's controller: {plan.controller.kind} at {plan.servo_rate_hz:g} Hz, "
          f"kp = [{', '.join(f'{v:.4g}' for v in plan.controller.kp)}], "
          f"kv = [{', '.join(f'{v:.4g}' for v in plan.controller.kv)}]")
    print(f"run goals/trial_*.json in order (or plan.mcap); record /joint_states and the controller's state; then "
          f"`motorcap experiment ingest BAG --plan {args.out} --out trials.csv`")


SLOWER = (1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0)  # the human's movement times × these, when too few fit
ENOUGH = 0.75  # of the conditions must fit the limits


def _feasible_speeds(robot: Robot, task: ReachingTask, speeds: Table, ctrl: Controller,
                     args: argparse.Namespace, accel: tuple[float, ...] | None) -> Table:
    """The default speeds (Fitts' conditions) the arm can run within its limits; the others are
    left out and said.  When fewer than :data:`ENOUGH` of them fit, the conditions' movement
    times are stretched by the smallest of :data:`SLOWER` at which that many do (said too).
    Speeds the user asks for are refused instead, by :func:`build_plan`."""
    def check(table: Table) -> list[str | None]:
        return within_limits(robot, task, table, ctrl, rate_hz=args.rate, limit_margin=args.limit_margin,
                             accel_limits=accel)

    problems = check(speeds)
    if sum(p is None for p in problems) < ENOUGH * len(problems):
        first = next(p for p in problems if p is not None)
        for factor in SLOWER:
            slower = speeds.with_columns({"t_mt_s": speeds["t_mt_s"] * factor})
            problems = check(slower)
            if sum(p is None for p in problems) >= ENOUGH * len(problems):
                say(f"{robot.name}: its limits allow few of the human's speeds ({str(first).split('; ')[0]}), so the "
                    f"plan runs the conditions {factor:g} times slower; give --tmt for other speeds")
                speeds = slower
                break
        else:
            raise InvalidParameterError("plan speeds", "fitts1954-1oz", f"too few conditions fit the arm's limits "
                                        f"even {SLOWER[-1]:g} times slower: {first}; give --tmt")
    keep = [p is None for p in problems]
    for k, p in enumerate(problems):
        if p is not None:
            D, T = task.distances_m[int(speeds["distance_index"][k])], float(speeds["t_mt_s"][k])
            say(f"{robot.name}: left out the condition D = {D / INCH:.4g} in, MT = {T:.4g} s: "
                f"{p.split(': ', 1)[-1].split('; ')[0]}")
    return speeds.take(keep)


def _plan_robot(args: argparse.Namespace, plan: Plan) -> Robot:
    robot = load_robot(args.robot or plan.robot, end_effector=plan.end_effector or None)
    if robot.joint_names != plan.joint_names:
        raise InvalidParameterError("--robot", args.robot or plan.robot,
                                    f"its joints {list(robot.joint_names)} are not the plan's {list(plan.joint_names)}")
    return robot


def cmd_ingest(args: argparse.Namespace) -> None:
    plan = read_plan(args.plan)
    robot = _plan_robot(args, plan)
    log = read_log(args.log, plan.joint_names, args.topic)
    al = align(plan, log)
    if args.time_offset is not None:
        if not np.isfinite(args.time_offset):
            raise InvalidParameterError("--time-offset", args.time_offset, "must be a finite number of seconds")
        al = dataclasses.replace(al, offset_s=np.full(len(plan.trials), float(args.time_offset) - log.origin_s),
                     sigma_s=np.zeros(len(plan.trials)))
    check_alignment(plan, log, al)
    table, notes = measure(robot, plan, log, al)
    atomic_write_text(args.out, table.to_csv(index=False, float_format="%.17g"))
    offsets = table["time_offset_s"].to_numpy()
    summary: dict[str, Any] = {
        "out": str(args.out), "log": str(args.log), "measured_from": log.measured_from,
        "reference_from": log.reference_from, "alignment": al.anchor, "trials": len(table),
        "planned_trials": len(plan.trials),
        "missing_trials": sorted(set(range(len(plan.trials))) - set(table["plan_trial"].tolist())),
        "time_offset_s": float(np.median(offsets)), "time_offset_spread_s": float(np.ptp(offsets)),
        "time_offset_given": args.time_offset is not None,
        "encoder_sigma_rad": table.attrs["encoder_sigma_rad"], "quantization_rad": table.attrs["quantization_rad"],
        "max_bound_m": float(table[["bound_dx_m", "bound_dy_m", "bound_dz_m"]].to_numpy().max()),
        "notes": [*log.notes, *notes]}
    for line in summary["notes"]:
        say(line)
    if al.anchor != "reference":
        say("warning: the log has no controller reference (JointTrajectoryControllerState), so its clock was matched "
            "to the measured motion: a lag proportional to speed cannot be told from a clock offset, and the error "
            "along the motion is not measured; record the controller's state topic")
    if args.json:
        print_json(summary)
        return
    how = "given by --time-offset" if args.time_offset is not None else f"aligned by the {al.anchor}"
    print(f"wrote {len(table)} of {len(plan.trials)} trials, measured, to {args.out}")
    print(f"log clock = plan clock + {summary['time_offset_s']:.6f} s ({how}; spread across trials "
          f"{summary['time_offset_spread_s'] * 1e3:.3g} ms)")
    print(f"measured positions from {log.measured_from}; encoder noise at rest "
          f"[{', '.join(f'{v:.2g}' for v in summary['encoder_sigma_rad'])}] rad; errors at G known to within "
          f"{summary['max_bound_m'] * 1e6:.3g} µm (worst axis and trial)")


def cmd_identify(args: argparse.Namespace) -> None:
    plan = read_plan(args.plan)
    robot = _plan_robot(args, plan)
    table = read_csv(args.file)
    from motorcap.trials import warmup  # numba: only for a closed loop

    warmup.finish(args.started, robot)
    result = identify(robot, plan, table, per_link=args.per_link, friction=args.friction, source=str(args.file))
    if args.json:
        print_json(result.to_json())
        return
    print(result.sentence())
    print(f"{'parameter':<28}{'estimate':>14}{'std. error':>14}{'95 % ±':>14}")
    for p, e, s, c in zip(result.parameters, result.estimate, result.se, result.ci95, strict=True):
        unit = {"nm": " N·m", "n": " N", "nms": " N·m·s/rad", "ns": " N·s/m"}.get(p.rsplit("_", 1)[-1], "")
        scale, unit = ((100.0, " %") if p.startswith("mass_error") else (1e6, " µm") if p.startswith("constant")
                       else (1.0, unit))
        print(f"{p:<28}{e * scale:>12.4g}{unit}{s * scale:>12.4g}{unit}{c * scale:>12.4g}{unit}")
    print(f"{result.trials} trials, {result.dof} residual degrees of freedom; RMS of the measured errors "
          f"{result.rms_measured_m * 1e6:.3g} µm, of the servo's own part {result.rms_servo_own_m * 1e6:.3g} µm, "
          f"left after the fit {result.rms_residual_m * 1e6:.3g} µm")
