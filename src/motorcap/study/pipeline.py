"""Running a study end to end: trials, fits, closed loop, human data, feasibility, ranking.

The result holds tables and plain values only; reports and figures read it.  Progress is
reported through a callback (``progress(step_name)``), never printed here.
"""

from __future__ import annotations

import subprocess
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from motorcap.capability.fit import SpeedAccuracyFit, fit_speed_accuracy
from motorcap.compare.ranking import RankEntry, rank_robots
from motorcap.compare.transfer import feasibility, robot_fitts
from motorcap.constraint.conditioning import position_condition_number
from motorcap.control.controller import Controller, controller_with_gains, default_controller
from motorcap.human.datasets import human_conditions
from motorcap.human.fitts import FittsAnalysis, analyse_fitts
from motorcap.robots import load_robot
from motorcap.robots.model import Robot
from motorcap.study.spec import Study
from motorcap.task import ReachingTask, TaskChoice, choose_task, tmt_sweep
from motorcap.trials import warmup
from motorcap.trials.closed_loop import run_closed_loop
from motorcap.trials.quasi_static import fitts_grid, quasi_static_trials, speeds_grid
from motorcap.trials.servo import ServoSettings

STEPS = ("task", "quasi-static sweep", "fit", "human data", "Fitts speeds", "feasibility", "robot Fitts law",
         "ranking", "closed loop")


@dataclass(frozen=True)
class StudyResult:
    """All numbers of a study run (SI).  ``trials`` stacks the quasi-static sweep, the
    quasi-static Fitts-speed trials (``speeds = fitts``) and the closed-loop sweep."""

    study: Study
    robot: Robot
    task: ReachingTask
    controller: Controller
    trials: pd.DataFrame
    fit: SpeedAccuracyFit
    human: FittsAnalysis | None
    human_conditions: pd.DataFrame | None
    feasibility: pd.DataFrame | None
    robot_fitts: pd.DataFrame | None
    ranking: pd.DataFrame
    condition_number: float
    choices: tuple[str, ...] = ()  # what motorcap chose (task, servo) and why, in words


def _human(study: Study) -> pd.DataFrame | None:
    """The study's human conditions, or None when it has none."""
    if not (study.human_csv or study.human_dataset):
        return None
    return human_conditions(study.human_csv, study.human_dataset)[0]


def run_study(study: Study, progress: Callable[[str], Any] = lambda step: None,
              compiling: subprocess.Popen[bytes] | None = None) -> StudyResult:
    """Run every step of the study (see :data:`STEPS`), calling ``progress`` after each.

    ``compiling`` is a servo-loop warm-up already started (:func:`motorcap.trials.warmup.start`;
    the CLI starts it before the study's code loads); otherwise one is started here when the
    study has a closed loop."""
    if not study.closed_loop:
        warmup.stop(compiling)
        compiling = None
    elif compiling is None:
        compiling = warmup.start()
    try:
        return _run(study, progress, compiling)
    finally:
        warmup.stop(compiling)  # the study failed or was interrupted: the cache can wait


def _task(study: Study, robot: Robot) -> TaskChoice:
    """The study's reaching task, choosing what it leaves open."""
    q_goal = (None if study.target is None else np.asarray(robot.configuration(study.target))
              if isinstance(study.target, str) else np.asarray(study.target, dtype=np.float64))
    direction = (None if study.direction is None else study.direction if isinstance(study.direction, str)
                 else np.asarray(study.direction))
    return choose_task(robot, q_goal, direction, None if study.distances_m is None else np.asarray(study.distances_m))


def _ranking(study: Study, robot: Robot, task: ReachingTask, ctrl: Controller) -> tuple[pd.DataFrame, list[str]]:
    """Fig. 3: the study's controllers and mass errors, and the other robots each on its own task
    at the first distance; and what was chosen for those robots."""
    entries, notes = [], []
    for ck in study.compare_controllers:
        c = ctrl if ck == study.controller else default_controller(robot, task.q_goal, ck)  # type: ignore[arg-type]
        for delta in study.mass_errors:
            label = f"{robot.name} {ck} δ={delta:+.1%}" if study.compare_robots else f"{ck} δ={delta:+.1%}"
            entries.append(RankEntry(label, robot, robot.with_mass_error(delta), c, task.q_goal,
                                     task.theta_diff[0], task.direction))
    for other_name in study.compare_robots:
        other = load_robot(other_name)
        other_choice = choose_task(other, distances_m=task.distances_m[:1])
        other_task = other_choice.task
        notes += [f"chose {other.name}: {note}" for note in other_choice.notes]
        for ck in study.compare_controllers:
            c = default_controller(other, other_task.q_goal, ck)  # type: ignore[arg-type]
            for delta in study.mass_errors:
                entries.append(RankEntry(f"{other.name} {ck} δ={delta:+.1%}", other, other.with_mass_error(delta), c,
                                         other_task.q_goal, other_task.theta_diff[0], other_task.direction))
    return rank_robots(entries, rho=1.0 / study.tmt_s[0]), notes


def _run(study: Study, progress: Callable[[str], Any], compiling: Any) -> StudyResult:
    """The steps of :data:`STEPS`, the closed loop last: it is the only one that needs the servo
    loop, which a child process may still be compiling meanwhile (:mod:`motorcap.trials.warmup`)."""
    robot = load_robot(study.robot, end_effector=study.end_effector)
    choice = _task(study, robot)
    task = choice.task
    ctrl = controller_with_gains(robot, task.q_goal, study.controller, study.kp, study.kv)  # type: ignore[arg-type]
    progress("task")
    sweep = quasi_static_trials(robot, task, study.mass_errors, speeds_grid(task, tmt_sweep(*study.tmt_s)),
                                controller=ctrl).assign(speeds="sweep")
    progress("quasi-static sweep")
    fit = fit_speed_accuracy(sweep)
    progress("fit")
    conditions = _human(study)
    human = analyse_fitts(conditions, study.human_csv or str(study.human_dataset)) if conditions is not None else None
    progress("human data")
    parts = [sweep]
    fitts_trials = None
    usable = None  # the human conditions whose distance is one of the task's
    if conditions is not None:
        usable = conditions[np.isin(np.round(conditions["distance_m"], 9), np.round(task.distances_m, 9))]
        if not usable.empty:
            fitts_trials = quasi_static_trials(robot, task, study.mass_errors, fitts_grid(task, usable),
                                               controller=ctrl).assign(speeds="fitts")
            parts.append(fitts_trials)
    progress("Fitts speeds")
    feas = None
    if usable is not None and fitts_trials is not None:
        first = fitts_trials[fitts_trials["mass_error"] == study.mass_errors[0]].reset_index(drop=True)
        feas = feasibility(robot, usable.reset_index(drop=True), mass_error=study.mass_errors[0], task=task,
                           controller=ctrl, trials=first)
    progress("feasibility")
    rf = None
    if conditions is not None:
        rf = robot_fitts(robot, task, sorted(set(conditions["width_m"].round(12))), mass_error=study.mass_errors[0],
                         controller=ctrl)
    progress("robot Fitts law")
    ranking, ranking_notes = _ranking(study, robot, task, ctrl)
    progress("ranking")
    servo_notes: tuple[str, ...] = ()
    if study.closed_loop:
        warmup.finish(compiling, robot)
        settings = ServoSettings(rate_hz=study.servo_rate_hz, substeps=study.substeps,
                                 quantization_rad=study.quantization_rad, noise_rad=study.noise_rad, seed=study.seed)
        run = run_closed_loop(robot, task, study.mass_errors, speeds_grid(task, tmt_sweep(*study.tmt_s)), ctrl,
                              settings)
        servo_notes = run.notes
        parts.append(run.table.assign(speeds="sweep"))
    progress("closed loop")
    trials = pd.concat(parts, ignore_index=True)
    trials["trial"] = np.arange(len(trials))
    choices = [*choice.notes, *choice.warnings, *servo_notes, *ranking_notes]
    return StudyResult(study, robot, task, ctrl, trials, fit, human, conditions, feas, rf, ranking,
                       float(position_condition_number(robot, task.q_goal)), tuple(choices))
