"""Running a study end to end: trials, fits, closed loop, human data, feasibility, ranking.

The result holds tables and plain values only; reports and figures read it.  Progress is
reported through a callback (``progress(step_name)``), never printed here.
"""

from __future__ import annotations

import contextlib
import subprocess
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from motorcap.arrays import inverse_abs
from motorcap.capability.fit import SpeedAccuracyFit, fit_speed_accuracy
from motorcap.compare.budget import COLUMNS as BUDGET_COLUMNS
from motorcap.compare.ranking import RankEntry, rank_robots
from motorcap.compare.transfer import feasibility, robot_fitts
from motorcap.constraint.conditioning import position_condition_number
from motorcap.control.controller import Controller, default_controller
from motorcap.dynamics.threads import Aside, aside
from motorcap.experiment.files import read_plan
from motorcap.experiment.identify import Identification, identify
from motorcap.experiment.ingest import align, check_alignment, measure
from motorcap.experiment.log import read_log
from motorcap.experiment.plan import Plan
from motorcap.human.fitts import FittsAnalysis, analyse_fitts
from motorcap.robots import load_robot
from motorcap.robots.model import Robot
from motorcap.study.setup import Setup, budget_key, setup, study_budget
from motorcap.study.spec import Study
from motorcap.tables import read_csv
from motorcap.task import ReachingTask, choose_task, tmt_sweep
from motorcap.trials import warmup
from motorcap.trials.closed_loop import run_closed_loop
from motorcap.trials.measured import normalize_measured
from motorcap.trials.quasi_static import fitts_grid, quasi_static_trials, speeds_grid
from motorcap.trials.schema import validate_trials
from motorcap.trials.servo import ServoSettings

STEPS = ("task", "human data", "quasi-static sweep", "fit", "Fitts speeds", "feasibility", "robot Fitts law",
         "ranking", "closed loop", "model budget", "measured")


@dataclass(frozen=True)
class Measured:
    """The experiment on the real arm: its ``trials`` (``mode = measured``), the model error that
    explains them (None without a plan), and per distance the measured pI_p along the motion
    with its 95 % interval beside the analytic one (at the identified mass error when there is
    one): ``pip`` columns ``distance_m``, ``n``, the fit's ``a_m``, ``c_m_s2``, ``ci95_c_m_s2``,
    ``pIp_per_m_s2``, ``pIp_low``, ``pIp_high``, ``analytic_pIp_per_m_s2``, ``analytic_mass_error``."""

    trials: pd.DataFrame
    identification: Identification | None
    pip: pd.DataFrame
    notes: tuple[str, ...] = ()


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
    measured: Measured | None = None
    budget: pd.DataFrame | None = None  # the model-accuracy budget at the human conditions (compare.budget)


def run_study(study: Study, progress: Callable[[str], Any] = lambda step: None,
              compiling: subprocess.Popen[bytes] | None = None, budget: Aside | None = None) -> StudyResult:
    """Run every step of the study (see :data:`STEPS`), calling ``progress`` after each.

    ``compiling`` is a servo-loop warm-up already started (:func:`motorcap.trials.warmup.start`;
    the CLI starts it before the study's code loads); otherwise one is started here when the
    study has a closed loop.  ``budget`` is the study's model budget already computing
    (:func:`motorcap.study.setup.budget_aside`; the CLI starts it too), taken when it was
    computed on this set-up; otherwise it is computed here, beside the steps."""
    if not study.closed_loop:
        warmup.stop(compiling)
        compiling = None
    elif compiling is None:
        compiling = warmup.start()
    try:
        with contextlib.ExitStack() as stack:  # a worker computing beside the steps ends with them
            return _run(study, progress, compiling, budget, stack)
    finally:
        warmup.stop(compiling)  # the study failed or was interrupted: the cache can wait


def _pending_budget(s: Setup, early: Aside | None, stack: contextlib.ExitStack) -> Callable[[], pd.DataFrame | None]:
    """The model budget of the set-up study, to be called for when the steps need it: the early
    worker's (``early``) when it was computed on this set-up (:func:`budget_key`), else that of a
    worker forked now to compute beside the steps, else computed when called for."""
    key = budget_key(s) if s.usable is not None and len(s.usable) else None
    if early is None and key is not None:
        early = aside(lambda: study_budget(s))
    if early is not None:
        stack.callback(early.close)

    def taken() -> pd.DataFrame | None:
        found: tuple[str, list[dict[str, Any]]] | None = ("", [])  # no worker's: computed here
        if early is not None:
            with contextlib.suppress(ChildProcessError):  # the worker died without a result
                found = early.result()
        if not ((found is None and key is None) or (found is not None and found[0] == key)):
            found = study_budget(s)  # computed on another set-up than this one, or by no worker
        return None if found is None else pd.DataFrame(found[1], columns=BUDGET_COLUMNS)

    return taken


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
        notes += [f"{other.name}: {note}" for note in other_choice.notes]
        for ck in study.compare_controllers:
            c = default_controller(other, other_task.q_goal, ck)  # type: ignore[arg-type]
            for delta in study.mass_errors:
                entries.append(RankEntry(f"{other.name} {ck} δ={delta:+.1%}", other, other.with_mass_error(delta), c,
                                         other_task.q_goal, other_task.theta_diff[0], other_task.direction))
    return rank_robots(entries, rho=1.0 / study.tmt_s[0]).to_pandas(), notes


def _run(study: Study, progress: Callable[[str], Any], compiling: Any, early: Aside | None,
         stack: contextlib.ExitStack) -> StudyResult:
    """The steps of :data:`STEPS`, the closed loop last: it is the only one that needs the servo
    loop, which a child process may still be compiling meanwhile (:mod:`motorcap.trials.warmup`).
    The model budget is the early one when it fits, else computed in a forked worker beside the
    others where a core is idle, from as soon as the study is set up; ``stack`` ends it."""
    s = setup(study, read_plan(study.measured_plan) if study.measured_plan else None)
    study, robot, choice, ctrl, plan, conditions, usable = (s.study, s.robot, s.choice, s.ctrl, s.plan, s.conditions,
                                                            s.usable)
    task = choice.task
    progress("task")
    human = analyse_fitts(conditions, study.human_csv or str(study.human_dataset)) if conditions is not None else None
    pending_budget = _pending_budget(s, early, stack)
    progress("human data")
    sweep = quasi_static_trials(robot, task, study.mass_errors, speeds_grid(task, tmt_sweep(*study.tmt_s)),
                                controller=ctrl).assign(speeds="sweep")
    progress("quasi-static sweep")
    fit = fit_speed_accuracy(sweep)
    progress("fit")
    parts = [sweep]
    fitts_trials = None
    if usable is not None and len(usable):
        fitts_trials = quasi_static_trials(robot, task, study.mass_errors, fitts_grid(task, usable),
                                           controller=ctrl).assign(speeds="fitts")
        parts.append(fitts_trials)
    progress("Fitts speeds")
    feas = None
    if usable is not None and fitts_trials is not None:
        first = fitts_trials[fitts_trials["mass_error"] == study.mass_errors[0]].reset_index(drop=True)
        feas = feasibility(robot, usable, mass_error=study.mass_errors[0], task=task, controller=ctrl,
                           trials=first).to_pandas()
    progress("feasibility")
    rf = None
    if conditions is not None:
        rf = robot_fitts(robot, task, sorted(set(np.round(conditions["width_m"], 12).tolist())),
                         mass_error=study.mass_errors[0], controller=ctrl)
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
    budget = pending_budget()  # computed meanwhile in a forked worker, or now
    progress("model budget")
    measured = _measured(study, robot, task, ctrl, plan)
    if measured is not None:
        parts.append(measured.trials.assign(speeds="measured"))
    progress("measured")
    trials = pd.concat(parts, ignore_index=True)
    trials["trial"] = np.arange(len(trials))
    choices = [*choice.notes, *choice.warnings, *servo_notes, *ranking_notes]
    return StudyResult(study, robot, task, ctrl, trials, fit, human,
                       None if conditions is None else conditions.to_pandas(), feas, rf, ranking,
                       float(position_condition_number(robot, task.q_goal)), tuple(choices), measured, budget)


def _measured(study: Study, robot: Robot, task: ReachingTask, ctrl: Controller, plan: Plan | None) -> Measured | None:
    """The study's measured trials: the log ingested against the plan, or the trials table; the
    model error that explains them (with a plan); the measured pI_p per distance."""
    if not (study.measured_log or study.measured_trials):
        return None
    notes: list[str] = []
    if study.measured_log:
        assert plan is not None
        log = read_log(study.measured_log, plan.joint_names, list(study.measured_topics) or None)
        al = align(plan, log)
        check_alignment(plan, log, al)
        table, more = measure(robot, plan, log, al)
        notes += [f"measured: {n}" for n in (*log.notes, *more)]
    else:
        assert study.measured_trials is not None
        raw = read_csv(study.measured_trials)
        trials = raw if "plan_trial" in raw.columns else normalize_measured(raw, study.measured_trials)
        table = validate_trials(trials, study.measured_trials).to_pandas()
    ident = None
    if plan is not None and "plan_trial" in table.columns:
        ident = identify(robot, plan, table, friction=study.measured_friction,  # type: ignore[arg-type]
                         source=study.measured_trials or str(study.measured_log))
        notes.append(f"measured: {ident.sentence()}")
    return Measured(table, ident, _measured_pip(robot, task, ctrl, table, ident), tuple(notes))


def _measured_pip(robot: Robot, task: ReachingTask, ctrl: Controller, table: pd.DataFrame,
                  ident: Identification | None) -> pd.DataFrame:
    """Per distance with at least three distinct speeds: the fitted pI_p along the motion, its
    95 % interval (from c's), and the analytic pI_p (Eq. 9) at the identified mass error."""
    delta = ident.value("mass_error")[0] if ident is not None and "mass_error" in ident.parameters else -0.01
    rows = []
    for D, g in table.groupby("distance_m"):
        if g["rho_per_s"].nunique() < 3:
            continue
        p = fit_speed_accuracy(g.assign(mass_error=np.nan), group_by=("distance_m",),
                               axes=("along",)).params.records()[0]
        c, h = abs(float(p["c_m_s2"])), float(p["ci95_c_m_s2"])
        k = int(np.argmin(np.abs(task.distances_m - float(D))))  # type: ignore[arg-type]
        qs = quasi_static_trials(robot, task, [delta], pd.DataFrame({"distance_index": [k], "t_mt_s": [1.0],
                                                                     "width_m": [np.nan]}), controller=ctrl)
        rows.append({"distance_m": float(D), "n": int(p["n"]), "a_m": float(p["a_m"]),  # type: ignore[arg-type]
                     "c_m_s2": float(p["c_m_s2"]), "ci95_c_m_s2": h,
                     "pIp_per_m_s2": float(inverse_abs(c)), "pIp_low": 1.0 / (c + h) if c + h > 0 else np.inf,
                     "pIp_high": 1.0 / (c - h) if c > h else np.inf,
                     "analytic_pIp_per_m_s2": float(inverse_abs(float(qs["analytic_c_along_m_s2"].iloc[0]))),
                     "analytic_mass_error": delta})
    return pd.DataFrame(rows, columns=["distance_m", "n", "a_m", "c_m_s2", "ci95_c_m_s2", "pIp_per_m_s2", "pIp_low",
                                       "pIp_high", "analytic_pIp_per_m_s2", "analytic_mass_error"])
