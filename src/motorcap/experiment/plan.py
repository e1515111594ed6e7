"""The plan a real arm runs: every trial of the reaching task as an executable joint trajectory.

One experiment clock from 0 s.  Each trial is, in order of execution:

1. a *move-in*: a quintic (rest-to-rest, zero velocity and acceleration at both ends) from
   where the arm is (the home position, or the previous trial's stop E) to the trial's
   pre-motion position; slow enough for the velocity and acceleration limits (a fraction of
   them) and checked against the torque limits;
2. a *rest* of ``dwell_s`` at the pre-motion position, so the trial starts from rest;
3. the *trapezoid*: constant path acceleration from the pre-motion position to S (cruise
   reached exactly at S), constant velocity ``θ_diff / T_mt`` through G, then constant
   deceleration to a stop at E.  The cruise lasts until the second plan sample after G, so
   any interpolator that reads the samples (a joint_trajectory_controller's splines) has a
   straight line around G;
4. a *dwell* of ``dwell_s`` at E.

The instant ``t_G`` at which the reference passes G defines the measurement; it is kept
exactly (it need not fall on a sample).  The reference is known in closed form at any time
(:meth:`Plan.reference`), which is what the ingestion compares the log with.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from motorcap.arrays import frozen_array
from motorcap.control.controller import Controller
from motorcap.exceptions import InvalidParameterError, ResourceLimitError, TableError
from motorcap.robots.model import Robot
from motorcap.tables import TableLike, as_table
from motorcap.task import ReachingTask
from motorcap.units import INCH

FloatArray = NDArray[np.float64]

DEFAULT_RATE_HZ = 500.0
DEFAULT_DWELL_S = 1.0
DEFAULT_LIMIT_MARGIN = 0.9  # a trial may use this fraction of each velocity, acceleration and torque limit
MOVE_SPEED_FRACTION = 0.25  # the moves between trials: this fraction of the velocity limit at most
MOVE_SPEED_UNKNOWN = 0.5  # rad/s (m/s) when a joint has no velocity limit
MOVE_ACCEL_UNKNOWN = 1.0  # rad/s² (m/s²) when a joint has no acceleration limit
MOVE_MIN_S = 1.0
MAX_SAMPLES = 5_000_000  # samples of one plan (a few hours at 500 Hz)
QUINTIC_PEAK_SPEED = 1.875  # max of d/dx (10x³ - 15x⁴ + 6x⁵) on [0, 1]
QUINTIC_PEAK_ACCEL = 10.0 / math.sqrt(3.0)  # max |d²/dx²|


@dataclass(frozen=True)
class Segment:
    """One piece of the reference, on the experiment clock from ``t0_s`` to ``t1_s``.

    ``kind`` is ``rest`` (at ``q0``), ``move`` (quintic from ``q0`` to ``q1``) or ``trapezoid``
    (path ``s`` from 0 at ``q0`` to ``length`` at ``q1``, ``q = q0 + s θ``: acceleration
    ``accel`` 1/s² until the cruise speed ``rho`` 1/s, cruise until ``t_decel_s``, then
    ``decel`` 1/s² to rest).  ``trial`` is the trial it belongs to, -1 for the moves between
    trials."""

    kind: str
    trial: int
    t0_s: float
    t1_s: float
    q0: FloatArray
    q1: FloatArray
    theta: FloatArray | None = None
    rho: float = 0.0
    accel: float = 0.0
    t_decel_s: float = 0.0
    decel: float = 0.0
    length: float = 0.0

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"kind": self.kind, "trial": self.trial, "t0_s": self.t0_s, "t1_s": self.t1_s,
                               "q0": self.q0.tolist(), "q1": self.q1.tolist()}
        if self.kind == "trapezoid":
            assert self.theta is not None
            out.update(theta=self.theta.tolist(), rho=self.rho, accel=self.accel, t_decel_s=self.t_decel_s,
                       decel=self.decel, length=self.length)
        return out

    @staticmethod
    def from_json(d: dict[str, Any]) -> Segment:
        n = len(d["q0"])
        theta = frozen_array(d["theta"], (n,), "theta") if d["kind"] == "trapezoid" else None
        return Segment(str(d["kind"]), int(d["trial"]), float(d["t0_s"]), float(d["t1_s"]),
                       frozen_array(d["q0"], (n,), "q0"), frozen_array(d["q1"], (n,), "q1"), theta,
                       float(d.get("rho", 0.0)), float(d.get("accel", 0.0)), float(d.get("t_decel_s", 0.0)),
                       float(d.get("decel", 0.0)), float(d.get("length", 0.0)))


@dataclass(frozen=True)
class PlannedTrial:
    """One trial of the plan: which condition (``condition`` indexes the speeds table, ``repeat``
    counts its repetitions), its distance and movement time, and the experiment-clock times
    (s) at which its move-in starts, the arm rests at the pre-motion position, the motion
    starts, the reference passes S, G and E, and the dwell ends."""

    id: int
    condition: int
    repeat: int
    distance_index: int
    distance_m: float
    width_m: float
    t_mt_s: float
    t_move_s: float
    t_rest_s: float
    t_motion_s: float
    t_s_s: float
    t_g_s: float
    t_e_s: float
    t_end_s: float


@dataclass(frozen=True)
class Plan:
    """An experiment plan: the robot and task it was made for, the arm's controller (kind,
    gains, servo rate), the sampling rate, the trials and the reference's segments.

    ``robot`` is how the robot was named (a built-in or published name, or a file's absolute
    path) and ``end_effector`` its end-effector frame; ``joint_names`` (n,) the order of every
    joint vector.  ``predicted`` holds per trial the errors at G that motorcap predicts
    (``{mode: (N, 3) m}``) at the mass error ``predicted_mass_error``."""

    robot: str
    end_effector: str
    joint_names: tuple[str, ...]
    task: ReachingTask
    controller: Controller
    servo_rate_hz: float
    substeps: int
    rate_hz: float
    dwell_s: float
    limit_margin: float
    home: FloatArray
    trials: tuple[PlannedTrial, ...]
    segments: tuple[Segment, ...]
    predicted_mass_error: float = float("nan")
    predicted: dict[str, FloatArray] = dataclasses.field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        """The experiment's length on its clock (s)."""
        return self.segments[-1].t1_s

    @property
    def dof(self) -> int:
        return len(self.joint_names)

    def sample_times(self) -> FloatArray:
        """The plan's sample times (k,) s: every ``1/rate_hz`` from 0 to the end."""
        k = math.floor(self.duration_s * self.rate_hz + 1e-9)
        return np.arange(k + 1) / self.rate_hz

    def trial_at(self, t: ArrayLike) -> NDArray[np.int64]:
        """The trial (..., ) each time belongs to: -1 on the moves between trials."""
        idx = self._segment_index(np.asarray(t, dtype=np.float64))
        return np.array([s.trial for s in self.segments], dtype=np.int64)[idx]

    def _segment_index(self, t: FloatArray) -> NDArray[np.intp]:
        starts = np.array([s.t0_s for s in self.segments])
        return np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(self.segments) - 1)

    def reference(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The reference at plan times ``t`` (...,) s: positions, velocities and accelerations,
        each (..., n) in rad, rad/s, rad/s² (m for prismatic joints).  Before 0 it is the home
        position, after the end the last stop, both at rest."""
        t = np.asarray(t, dtype=np.float64)
        flat = t.reshape(-1)
        n = self.dof
        q, qd, qdd = (np.zeros((flat.size, n)) for _ in range(3))
        seg = self._segment_index(flat)
        for i in np.unique(seg):
            rows = np.flatnonzero(seg == i)
            q[rows], qd[rows], qdd[rows] = _evaluate(self.segments[int(i)], flat[rows])
        shape = (*t.shape, n)
        return q.reshape(shape), qd.reshape(shape), qdd.reshape(shape)

    def samples(self) -> pd.DataFrame:
        """The sampled plan: ``trial``, ``t_s`` and per joint ``q_<joint>_rad``,
        ``qd_<joint>_rad_s``, ``qdd_<joint>_rad_s2``."""
        t = self.sample_times()
        q, qd, qdd = self.reference(t)
        cols: dict[str, Any] = {"trial": self.trial_at(t), "t_s": t}
        for j, name in enumerate(self.joint_names):
            cols[f"q_{name}_rad"] = q[:, j]
        for j, name in enumerate(self.joint_names):
            cols[f"qd_{name}_rad_s"] = qd[:, j]
        for j, name in enumerate(self.joint_names):
            cols[f"qdd_{name}_rad_s2"] = qdd[:, j]
        return pd.DataFrame(cols)

    def speeds(self) -> pd.DataFrame:
        """The trials' conditions as the speeds table of :mod:`motorcap.trials` (one row per
        trial, in the plan's order): ``distance_index``, ``t_mt_s``, ``width_m``."""
        return pd.DataFrame({"distance_index": [tr.distance_index for tr in self.trials],
                             "t_mt_s": [tr.t_mt_s for tr in self.trials],
                             "width_m": [tr.width_m for tr in self.trials]})


def _evaluate(seg: Segment, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Positions, velocities and accelerations (m, n) of one segment at times ``t`` (m,)."""
    m = t.size
    if seg.kind == "rest":
        return np.tile(seg.q0, (m, 1)), np.zeros((m, seg.q0.size)), np.zeros((m, seg.q0.size))
    if seg.kind == "move":
        T = seg.t1_s - seg.t0_s
        x = np.clip((t - seg.t0_s) / T, 0.0, 1.0)[:, None]
        s = x**3 * (10 - 15 * x + 6 * x**2)
        ds = 30 * x**2 * (1 - x) ** 2
        dds = 60 * x * (1 - x) * (1 - 2 * x)
        delta = seg.q1 - seg.q0
        return seg.q0 + s * delta, ds * delta / T, dds * delta / T**2
    assert seg.theta is not None
    s, ds, dds = trapezoid_path(t - seg.t0_s, seg.rho, seg.accel, seg.t_decel_s - seg.t0_s, seg.decel, seg.length)
    return seg.q0 + s[:, None] * seg.theta, ds[:, None] * seg.theta, dds[:, None] * seg.theta


def trapezoid_path(tau: FloatArray, rho: float, accel: float, t_decel: float, decel: float,
                   length: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The trapezoid's path ``s``, ``ds/dt``, ``d²s/dt²`` at times ``tau`` (m,) s after the motion
    starts: acceleration ``accel`` until the cruise speed ``rho``, cruise until ``t_decel``,
    then deceleration ``decel`` until ``s = length`` (and rest there)."""
    t_a = rho / accel
    s_a = 0.5 * accel * t_a**2
    s_d = s_a + rho * (t_decel - t_a)
    t_stop = t_decel + rho / decel
    tau = np.maximum(tau, 0.0)
    u = tau - t_decel
    s = np.select([tau < t_a, tau < t_decel, tau < t_stop],
                  [0.5 * accel * tau**2, s_a + rho * (tau - t_a), s_d + rho * u - 0.5 * decel * u**2], length)
    ds = np.select([tau < t_a, tau < t_decel, tau < t_stop], [accel * tau, np.full_like(tau, rho), rho - decel * u],
                   0.0)
    dds = np.select([tau < t_a, tau < t_decel, tau < t_stop], [np.full_like(tau, accel), np.zeros_like(tau),
                                                               np.full_like(tau, -decel)], 0.0)
    return s, ds, dds


def _on_grid(t: float, rate: float) -> float:
    """The first sample time at or after ``t`` (a sample every ``1/rate`` s from 0)."""
    return math.ceil(t * rate - 1e-9) / rate


def move_duration(robot: Robot, q0: FloatArray, q1: FloatArray, accel_limits: FloatArray | None,
                  rate: float) -> float:
    """The quintic's duration (s, on the sample grid) from ``q0`` to ``q1`` (n,): at most
    :data:`MOVE_SPEED_FRACTION` of each velocity limit and half of each acceleration limit
    (or :data:`MOVE_SPEED_UNKNOWN`, :data:`MOVE_ACCEL_UNKNOWN` where none is known), and at
    least :data:`MOVE_MIN_S`."""
    delta = np.abs(q1 - q0)
    v = np.where(np.isfinite(robot.velocity_limits), MOVE_SPEED_FRACTION * robot.velocity_limits, MOVE_SPEED_UNKNOWN)
    a = np.full(robot.dof, MOVE_ACCEL_UNKNOWN) if accel_limits is None else np.where(
        np.isfinite(accel_limits), 0.5 * accel_limits, MOVE_ACCEL_UNKNOWN)
    T = max(MOVE_MIN_S, float(np.max(QUINTIC_PEAK_SPEED * delta / v)),
            float(np.max(np.sqrt(QUINTIC_PEAK_ACCEL * delta / a))))
    return _on_grid(T, rate)


def build_plan(robot: Robot, robot_name: str, task: ReachingTask, speeds: TableLike, controller: Controller, *,
               servo_rate_hz: float, substeps: int, rate_hz: float = DEFAULT_RATE_HZ,
               dwell_s: float = DEFAULT_DWELL_S, home: ArrayLike | None = None, repeats: int = 1,
               limit_margin: float = DEFAULT_LIMIT_MARGIN, accel_limits: ArrayLike | None = None) -> Plan:
    """The plan of every row of ``speeds`` (``distance_index``, ``t_mt_s``, ``width_m``), each
    run ``repeats`` times in a row, from ``home`` (n,) (default: the first trial's pre-motion
    position).  Refuses, naming trial, joint, time and what to change, a plan that leaves a
    joint's position limits or uses more than ``limit_margin`` of a velocity, acceleration
    (``accel_limits`` (n,), when known) or torque limit of the nominal model ``robot``."""
    for name, v, lo in (("--rate", rate_hz, 1.0), ("--dwell", dwell_s, 0.0), ("--servo-rate", servo_rate_hz, 1.0)):
        if not (math.isfinite(v) and v >= lo):
            raise InvalidParameterError(name, v, f"must be finite and >= {lo:g}")
    if rate_hz > 1e5:
        raise InvalidParameterError("--rate", rate_hz, "must be <= 100000 Hz (a controller reads a few kHz at most)")
    if not (isinstance(repeats, int) and 1 <= repeats <= 1000):
        raise InvalidParameterError("--repeats", repeats, "must be a whole number in [1, 1000]")
    if not (0 < limit_margin <= 1):
        raise InvalidParameterError("--limit-margin", limit_margin, "must be in (0, 1]")
    acc = None if accel_limits is None else np.asarray(accel_limits, dtype=np.float64)
    if acc is not None and (acc.shape != (robot.dof,) or np.any(~(acc > 0))):
        raise InvalidParameterError("--accel-limits", accel_limits, f"need {robot.dof} limits > 0 (rad/s²)")
    rows = [(c, r) for c in range(len(speeds)) for r in range(repeats)]
    idx = np.asarray(speeds["distance_index"], dtype=np.int64)
    T_mt = np.asarray(speeds["t_mt_s"], dtype=np.float64)
    width = np.asarray(speeds["width_m"], dtype=np.float64)
    home_q = task.q_pre[idx[0]] if home is None else np.asarray(home, dtype=np.float64)
    _check_positions(robot, home_q, "--home")
    m = task.margin
    if not m > 0:
        raise InvalidParameterError("task margin", m, "a plan needs a margin > 0 before S and after G")
    segments: list[Segment] = []
    trials: list[PlannedTrial] = []
    t, here = 0.0, home_q
    for k, (c, rep) in enumerate(rows):
        j = int(idx[c])
        q_pre, q_end, theta = task.q_pre[j], task.q_end[j], task.theta_diff[j]
        t_move = t
        if np.max(np.abs(q_pre - here)) > 0:
            T = move_duration(robot, here, q_pre, acc, rate_hz)
            segments.append(Segment("move", -1, t, t + T, frozen_array(here, here.shape, "q"),
                                    frozen_array(q_pre, q_pre.shape, "q")))
            t += T
        t_rest = t
        t_motion = _on_grid(t + dwell_s, rate_hz)
        segments.append(Segment("rest", k, t, t_motion, frozen_array(q_pre, q_pre.shape, "q"),
                                frozen_array(q_pre, q_pre.shape, "q")))
        rho = 1.0 / float(T_mt[c])
        accel = rho**2 / (2 * m)
        t_s = t_motion + rho / accel
        t_g = t_s + float(T_mt[c])
        t_decel = _on_grid(t_g, rate_hz) + 2.0 / rate_hz  # straight through the samples around G
        length = 1.0 + 2.0 * m
        s_decel = m + rho * (t_decel - t_s)
        if s_decel >= length:
            raise InvalidParameterError(
                "--rate", rate_hz, f"too low for trial {k}: two samples after G the cruise would pass E; raise --rate")
        decel = rho**2 / (2 * (length - s_decel))
        t_e = t_decel + rho / decel
        segments.append(Segment("trapezoid", k, t_motion, t_e, frozen_array(q_pre, q_pre.shape, "q"),
                                frozen_array(q_end, q_end.shape, "q"), frozen_array(theta, theta.shape, "theta"),
                                rho, accel, t_decel, decel, length))
        t_end = _on_grid(t_e + dwell_s, rate_hz)
        segments.append(Segment("rest", k, t_e, t_end, frozen_array(q_end, q_end.shape, "q"),
                                frozen_array(q_end, q_end.shape, "q")))
        trials.append(PlannedTrial(k, c, rep, j, float(task.distances_m[j]), float(width[c]), float(T_mt[c]),
                                   t_move, t_rest, t_motion, t_s, t_g, t_e, t_end))
        t, here = t_end, q_end
        if t * rate_hz > MAX_SAMPLES:
            raise ResourceLimitError("the plan", f"more than {MAX_SAMPLES:,} samples ({t / 3600:.2g} h at "
                                     f"{rate_hz:g} Hz by trial {k})", f"{MAX_SAMPLES:,} samples",
                                     "use fewer speeds or --repeats, a shorter --dwell or a lower --rate")
    plan = Plan(robot_name, robot.end_effector.name if robot.end_effector else "", robot.joint_names, task,
                controller, float(servo_rate_hz), int(substeps), float(rate_hz), float(dwell_s), float(limit_margin),
                frozen_array(home_q, home_q.shape, "home"), tuple(trials), tuple(segments))
    check_limits(robot, plan, acc)
    return plan


def within_limits(robot: Robot, task: ReachingTask, speeds: TableLike, controller: Controller, *,
                  rate_hz: float = DEFAULT_RATE_HZ, limit_margin: float = DEFAULT_LIMIT_MARGIN,
                  accel_limits: ArrayLike | None = None) -> list[str | None]:
    """For each row of ``speeds``, why its trial alone leaves the limits that
    :func:`build_plan` checks (the words of its refusal), or None when it fits."""
    out: list[str | None] = []
    speeds = as_table(speeds)
    for k in range(len(speeds)):
        try:
            build_plan(robot, robot.name, task, speeds.take([k]), controller, servo_rate_hz=1000.0, substeps=1,
                       rate_hz=rate_hz, dwell_s=0.0, limit_margin=limit_margin, accel_limits=accel_limits)
        except InvalidParameterError as exc:
            out.append(exc.reason)
        else:
            out.append(None)
    return out


def _check_positions(robot: Robot, q: FloatArray, what: str) -> None:
    if q.shape != (robot.dof,) or not np.all(np.isfinite(q)):
        raise InvalidParameterError(what, q, f"must be {robot.dof} finite joint values")
    bad = np.flatnonzero((q < robot.lower_limits) | (q > robot.upper_limits))
    if bad.size:
        j = int(bad[0])
        raise InvalidParameterError(what, q, f"joint {robot.joint_names[j]} at {q[j]:.6g} is outside its limits "
                                             f"[{robot.lower_limits[j]:.6g}, {robot.upper_limits[j]:.6g}]")


def _check_times(plan: Plan) -> FloatArray:
    """The times at which the limits are checked: every sample, at least every millisecond,
    and both sides of every corner of the trapezoids (where velocity and acceleration peak)."""
    step = min(1.0 / plan.rate_hz, 1e-3)
    t = [np.arange(int(plan.duration_s / step) + 1) * step]
    for s in plan.segments:
        if s.kind == "trapezoid":
            corners = np.array([s.t0_s + s.rho / s.accel, s.t_decel_s, s.t1_s])
            t.append(np.concatenate([corners - 1e-9, corners + 1e-9]))
    return np.unique(np.clip(np.concatenate(t), 0.0, plan.duration_s))


def check_limits(robot: Robot, plan: Plan, accel_limits: FloatArray | None = None) -> None:
    """Refuse a plan that leaves a position limit or uses more than ``plan.limit_margin`` of a
    velocity, acceleration (when ``accel_limits`` (n,) are known) or torque limit (nominal model,
    friction and motor inertia included), naming the trial, joint, time and option to change."""
    t = _check_times(plan)
    q, qd, qdd = plan.reference(t)
    f = plan.limit_margin
    unit = ["rad" if j.kind == "revolute" else "m" for j in robot.actuated]
    torque = ["N·m" if j.kind == "revolute" else "N" for j in robot.actuated]
    # (what, value, how far beyond the limit, units and the limit's words per joint)
    checks: list[tuple[str, FloatArray, FloatArray, list[str], list[str]]] = [
        ("position", q, np.maximum(robot.lower_limits - q, q - robot.upper_limits), unit,
         [f"outside its limits [{lo:.6g}, {hi:.6g}] {u}" for lo, hi, u in
          zip(robot.lower_limits, robot.upper_limits, unit, strict=True)])]
    magnitudes = [("velocity", qd, robot.velocity_limits, [f"{u}/s" for u in unit])]
    if accel_limits is not None:
        magnitudes.append(("acceleration", qdd, accel_limits, [f"{u}/s²" for u in unit]))
    magnitudes.append(("torque", robot.inverse_dynamics(q, qd, qdd), robot.torque_limits, torque))
    for what, value, lim, units in magnitudes:
        checks.append((what, value, np.abs(value) - f * lim, units,
                       [f"beyond {f:.0%} of its limit {x:.4g} {u}" for x, u in zip(lim, units, strict=True)]))
    for what, value, excess, units, limit_text in checks:
        over = excess > 1e-9 * np.maximum(1.0, np.abs(value))
        if not over.any():
            continue
        first = int(np.flatnonzero(over.any(axis=1))[0])  # the first piece of the plan that leaves a limit:
        trial = int(plan.trial_at(t[first]))  # its worst instant and joint
        piece = np.flatnonzero(plan.trial_at(t) == trial)
        ii, jj = np.unravel_index(int(np.argmax(np.where(over[piece], excess[piece], -np.inf))), over[piece].shape)
        i, j = int(piece[ii]), int(jj)
        raise InvalidParameterError(
            f"plan {what}", float(value[i, j]),
            f"{_trial_words(plan, trial)}: joint {robot.joint_names[j]} {'is at' if what == 'position' else 'needs'} "
            f"{value[i, j]:.4g} {units[j]} at t = {t[i]:.4f} s, {limit_text[j]}; {_fix(what, trial)}")


def _trial_words(plan: Plan, trial: int) -> str:
    if trial < 0:
        return "the move between trials"
    tr = plan.trials[trial]
    return f"trial {trial} (D = {tr.distance_m / INCH:.4g} in, T_mt = {tr.t_mt_s:.4g} s)"


def _fix(what: str, trial: int) -> str:
    if trial < 0:
        return ("give --accel-limits (the moves use half of them) or --home inside the limits" if what != "position"
                else "give --home inside the limits")
    if what == "position":
        return "choose another --q or --direction, or smaller --distances-in"
    return ("slow the trials down (a larger START in --tmt, or other --fitts-speeds), give smaller --distances-in, "
            "or raise --limit-margin (now the fraction of each limit a trial may use)")


def plan_to_json(plan: Plan) -> dict[str, Any]:
    """``plan.json``: everything needed to rebuild the plan exactly (floats kept to the last bit)."""
    task = plan.task
    return {
        "format": "motorcap-plan", "version": 1, "robot": plan.robot, "end_effector": plan.end_effector,
        "joint_names": list(plan.joint_names), "direction": task.direction.tolist(), "rate_hz": plan.rate_hz,
        "duration_s": plan.duration_s, "dwell_s": plan.dwell_s, "limit_margin": plan.limit_margin,
        "controller": {"kind": plan.controller.kind, "kp": plan.controller.kp.tolist(),
                       "kv": plan.controller.kv.tolist(), "servo_rate_hz": plan.servo_rate_hz,
                       "substeps": plan.substeps},
        "task": {"q_goal": task.q_goal.tolist(), "distances_m": task.distances_m.tolist(),
                 "q_start": task.q_start.tolist(), "theta_diff": task.theta_diff.tolist(), "margin": task.margin},
        "home": plan.home.tolist(),
        "predicted_mass_error": plan.predicted_mass_error,
        "trials": [_trial_json(plan, tr) for tr in plan.trials],
        "segments": [s.to_json() for s in plan.segments],
    }


def _trial_json(plan: Plan, tr: PlannedTrial) -> dict[str, Any]:
    out = {f.name: getattr(tr, f.name) for f in dataclasses.fields(tr)}
    out["width_m"] = None if not math.isfinite(tr.width_m) else tr.width_m
    for mode, d in plan.predicted.items():
        out[f"predicted_{mode.replace('-', '_')}_d_m"] = [float(x) for x in d[tr.id]]
    return out


def plan_from_json(d: dict[str, Any], source: str = "plan.json") -> Plan:
    """The :class:`Plan` that :func:`plan_to_json` wrote."""
    if not isinstance(d, dict) or d.get("format") != "motorcap-plan":
        raise TableError(source, "not a motorcap plan (write one with `motorcap experiment plan`)")
    try:
        names = tuple(str(x) for x in d["joint_names"])
        n = len(names)
        t = d["task"]
        k = len(t["distances_m"])
        task = ReachingTask(str(d["robot"]), frozen_array(t["q_goal"], (n,), "q_goal"),
                            frozen_array(d["direction"], (3,), "direction"),
                            frozen_array(t["distances_m"], (k,), "distances"),
                            frozen_array(t["q_start"], (k, n), "q_start"),
                            frozen_array(t["theta_diff"], (k, n), "theta_diff"), float(t["margin"]))
        c = d["controller"]
        ctrl = Controller(c["kind"], np.asarray(c["kp"], dtype=np.float64), np.asarray(c["kv"], dtype=np.float64))
        fields = [f.name for f in dataclasses.fields(PlannedTrial)]
        trials = tuple(_trial_from_json(tr, fields) for tr in d["trials"])
        segments = tuple(Segment.from_json(s) for s in d["segments"])
        predicted = {}
        for mode in ("quasi-static", "closed-loop"):
            key = f"predicted_{mode.replace('-', '_')}_d_m"
            if trials and key in d["trials"][0]:
                predicted[mode] = np.array([tr[key] for tr in d["trials"]], dtype=np.float64)
        pme = d.get("predicted_mass_error")
        return Plan(str(d["robot"]), str(d["end_effector"]), names, task, ctrl, float(c["servo_rate_hz"]),
                    int(c["substeps"]), float(d["rate_hz"]), float(d["dwell_s"]), float(d["limit_margin"]),
                    frozen_array(d["home"], (n,), "home"), trials, segments,
                    float("nan") if pme is None else float(pme), predicted)
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise TableError(source, f"malformed plan ({type(exc).__name__}: {exc}); write it anew with "
                                 "`motorcap experiment plan`") from None


def _trial_from_json(tr: dict[str, Any], fields: list[str]) -> PlannedTrial:
    ints = {"id", "condition", "repeat", "distance_index"}
    values: dict[str, Any] = {f: int(tr[f]) if f in ints else float("nan") if tr[f] is None else float(tr[f])
                              for f in fields}
    return PlannedTrial(**values)


def with_predictions(plan: Plan, mass_error: float, predicted: dict[str, FloatArray]) -> Plan:
    """The plan with its predicted errors at G (``{mode: (N, 3) m}``) at ``mass_error``."""
    return dataclasses.replace(plan, predicted_mass_error=float(mass_error), predicted=dict(predicted))
