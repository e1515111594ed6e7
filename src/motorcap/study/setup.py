"""What a study runs on, before any of its steps: the robot, the reaching task, the controller (the
experiment's plan's, when it has one) and the human conditions at the task's distances.

Nothing here imports pandas, so the command line can set a study up and start its model budget
in a forked worker (:func:`budget_aside`) while its own code loads: the budget then computes on
the core that the imports leave idle.
The pipeline sets the study up the same way (:func:`setup`) and takes the early budget only
when it was computed on exactly its inputs (:func:`budget_key`).
"""

from __future__ import annotations

import dataclasses
import hashlib
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from motorcap.compare.budget import budget_rows
from motorcap.control.controller import Controller, controller_with_gains
from motorcap.dynamics.threads import Aside, aside
from motorcap.exceptions import InvalidParameterError
from motorcap.human.datasets import human_conditions
from motorcap.robots import load_robot
from motorcap.robots.model import Robot
from motorcap.study.spec import Study
from motorcap.tables import Table
from motorcap.task import TaskChoice, choose_task

if TYPE_CHECKING:
    from motorcap.experiment.plan import Plan  # imports pandas


@dataclass(frozen=True)
class Setup:
    """A study set up: ``study`` (with the plan's servo rate when it sets none), its ``robot``,
    the task ``choice``, the controller ``ctrl``, the experiment's ``plan`` (or None), the human
    ``conditions`` and those of them at the task's distances, ``usable`` (None without human data)."""

    study: Study
    robot: Robot
    choice: TaskChoice
    ctrl: Controller
    plan: Plan | None
    conditions: Table | None
    usable: Table | None


def setup(study: Study, plan: Plan | None = None) -> Setup:
    """The robot, task, controller and human conditions of ``study``; with its measured ``plan``
    (read by the caller: its reader imports pandas), the plan's task, controller and servo rate."""
    robot = load_robot(study.robot, end_effector=study.end_effector)
    if plan is not None:
        if plan.joint_names != robot.joint_names:
            raise InvalidParameterError("[measured] plan", study.measured_plan,
                                        f"was made for the joints {list(plan.joint_names)}, not {robot.name}'s "
                                        f"{list(robot.joint_names)}")
        choice = TaskChoice(plan.task, (), (f"the task, the controller and the {plan.servo_rate_hz:g} Hz servo of "
                                            f"the experiment's plan in {study.measured_plan}",))
        ctrl = plan.controller
        if study.servo_rate_hz is None:
            study = dataclasses.replace(study, servo_rate_hz=plan.servo_rate_hz)
    else:
        choice = _task(study, robot)
        ctrl = controller_with_gains(robot, choice.task.q_goal, study.controller, study.kp,  # type: ignore[arg-type]
                                     study.kv)
    conditions = usable = None
    if study.human_csv or study.human_dataset:
        conditions = human_conditions(study.human_csv, study.human_dataset)[0]
        distances = np.round(choice.task.distances_m, 9)
        usable = conditions.take(np.isin(np.round(conditions["distance_m"], 9), distances))
    return Setup(study, robot, choice, ctrl, plan, conditions, usable)


def _task(study: Study, robot: Robot) -> TaskChoice:
    """The study's reaching task, choosing what it leaves open."""
    q_goal = (None if study.target is None else np.asarray(robot.configuration(study.target))
              if isinstance(study.target, str) else np.asarray(study.target, dtype=np.float64))
    direction = (None if study.direction is None else study.direction if isinstance(study.direction, str)
                 else np.asarray(study.direction))
    return choose_task(robot, q_goal, direction, None if study.distances_m is None else np.asarray(study.distances_m))


def budget_key(s: Setup) -> str:
    """A digest of everything the model budget of ``s`` is computed from."""
    task, ctrl = s.choice.task, s.ctrl
    parts = [task.q_goal, task.direction, task.distances_m, task.theta_diff, np.asarray(ctrl.kp), np.asarray(ctrl.kv),
             np.asarray(s.study.mass_errors[:1])]
    parts += [] if s.usable is None else [s.usable[c] for c in ("distance_m", "width_m", "mt_s")]
    digest = hashlib.sha256(f"{s.robot.name}|{ctrl.kind}|{s.robot.dof}".encode())
    for p in parts:
        digest.update(np.ascontiguousarray(p, dtype=np.float64).tobytes() + b"|")
    return digest.hexdigest()


def study_budget(s: Setup) -> tuple[str, list[dict[str, Any]]] | None:
    """The model budget's rows of the set-up study (:func:`motorcap.compare.budget.budget_rows`)
    with :func:`budget_key`; None when it has no human conditions at the task's distances."""
    if s.usable is None or not len(s.usable):
        return None
    return budget_key(s), budget_rows(s.robot, s.choice.task, s.usable, s.ctrl, mass_error=s.study.mass_errors[0])


def budget_aside(study: Study) -> Aside | None:
    """The study set up and its model budget computed in a forked worker from now on; None when no
    core is idle, or the study has a measured plan (whose reader imports pandas: the pipeline
    computes that budget beside its steps).  The worker's result is :func:`study_budget`'s, or
    the exception it raised."""
    return None if study.measured_plan else aside(lambda: study_budget(setup(study)))
