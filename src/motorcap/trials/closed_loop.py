"""Closed-loop trials: the actual robot driven by the model-based controller in time.

This stands in for the paper's hardware experiment (docs/method.md §11).  For every
(mass error, distance, speed) the whole trapezoidal motion is simulated from the
servo's static equilibrium at the start of the acceleration, at servo rate with
zero-order hold, torque saturation and RK4; the error is read when the reference
passes G.  All trials run in one batched numba call.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from motorcap.constraint.error import quasi_static_error
from motorcap.control.controller import Controller, ControllerKind, default_controller
from motorcap.dynamics.emit import FRICTION
from motorcap.dynamics.lanes import LANES, Kernel, lane_kernel
from motorcap.dynamics.states import ro
from motorcap.dynamics.threads import in_pieces, threads_deserved
from motorcap.exceptions import InvalidParameterError, ResourceLimitError
from motorcap.geometry import along
from motorcap.robots.model import Robot
from motorcap.tables import TableLike
from motorcap.task import ReachingTask
from motorcap.trials import servo_words as K
from motorcap.trials.agreement import with_agreement
from motorcap.trials.quasi_static import quasi_static_trials
from motorcap.trials.servo import (
    CONTROLLER_CODE,
    DEFAULT_RATE_HZ,
    FloatArray,
    ServoSettings,
    choose_servo,
    servo_time_constant,
)
from motorcap.trials.servo_code import servo_loop

if TYPE_CHECKING:
    import pandas as pd


def _static_start(model: Robot, actual: Robot, controller: Controller, q_ref: FloatArray) -> FloatArray:
    """Where the servo holds the actual robot at rest when commanded ``q_ref`` (..., n)."""
    q = q_ref.copy()
    moving = np.ones(q.shape[:-1], dtype=bool)
    g_model_ref = model.gravity_torques(q_ref)
    for _ in range(50):
        if controller.kind == "computed-torque":
            dtau = actual.gravity_torques(q) - model.gravity_torques(q)
            e = np.einsum("...ij,...j->...i", controller.compliance(model, q), dtau)
        else:
            e = (actual.gravity_torques(q) - g_model_ref) / controller.kp
        q_new = q_ref - e
        moving &= np.max(np.abs(q_new - q), axis=-1) >= 1e-15  # each row stops at its own fixed point
        if not moving.any():
            break
        q = np.where(moving[..., None], q_new, q)
    return q


def _path_accel(task: ReachingTask, idx: np.ndarray, rho: np.ndarray, settings: ServoSettings) -> np.ndarray:
    need = rho**2 / (2 * task.margin) if task.margin > 0 else np.full_like(rho, np.inf)
    if settings.accel_per_s2 is not None:
        a = np.full_like(rho, settings.accel_per_s2)
    elif settings.joint_accel_limit_rad_s2 is not None:
        lim = np.asarray(settings.joint_accel_limit_rad_s2, dtype=np.float64)
        diff = np.abs(task.theta_diff[idx])
        with np.errstate(divide="ignore"):
            a = np.min(np.where(diff > 0, lim / np.where(diff > 0, diff, 1.0), np.inf), axis=-1)
    else:
        a = need.copy()
    bad = np.flatnonzero(a < need * (1 - 1e-12))
    if bad.size:
        i = int(bad[0])
        raise InvalidParameterError(
            "acceleration", float(a[i]),
            f"too low to reach the cruise speed by S for T_mt = {1 / rho[i]:.4g} s (needs >= {need[i]:.4g} 1/s² "
            f"with margin {task.margin:g}): the cruise segment would not contain G; "
            "raise the acceleration or the margin")
    return a


def simulate(model: Robot, actual: Robot | Sequence[Robot], controller: Controller | None, q_pre: FloatArray,
             theta_diff: FloatArray, rho: FloatArray, accel: FloatArray, t_read: FloatArray, t_stop: FloatArray,
             settings: ServoSettings, *, actual_index: ArrayLike | None = None, record_every: int = 0,
             start: FloatArray | None = None, start_velocity: FloatArray | None = None,
             friction: bool = True, trial_ids: ArrayLike | None = None) -> dict[str, np.ndarray]:
    """Low-level batched run (B trials); see :func:`motorcap.trials._servo_kernel.run_groups`.

    ``actual`` is the actual robot, or several, trial ``b`` driving ``actual[actual_index[b]]``
    (``actual_index`` (B,) ints, default 0).  ``controller=None`` runs the robot passively
    (no torque).  The actual robot starts at ``start`` (default ``q_pre``) with
    ``start_velocity`` (default 0).  Returns the kernel's outputs by name (leading axis B);
    ``trajectory`` (B, k, 2n), the state after every ``record_every``-th tick.  ``trial_ids``
    (B,) key each trial's measurement noise (default ``0..B-1``), so a batch run in parts
    gives the same numbers.  Settings left ``None`` run at 1 kHz with one substep (nothing is
    chosen here: see :func:`choose_servo`).
    """
    settings = dataclasses.replace(settings, rate_hz=settings.rate_hz or DEFAULT_RATE_HZ,
                                   substeps=settings.substeps or 1)
    assert settings.rate_hz is not None and settings.substeps is not None
    robots = [actual] if isinstance(actual, Robot) else list(actual)
    _check_independent(model, robots)
    B, n = q_pre.shape
    if n != model.dof or any(r.dof != n for r in robots):
        raise InvalidParameterError("robots", [model.dof, *(r.dof for r in robots)],
                                    f"the model, the actual robots and q_pre ({n} columns) must have the same joints")
    which = np.zeros(B, dtype=np.int64) if actual_index is None else np.asarray(actual_index, dtype=np.int64)
    if which.shape != (B,) or (B and not 0 <= which.min() <= which.max() < len(robots)):
        raise InvalidParameterError("actual_index", which.shape, f"must be ({B},) indices into {len(robots)} robots")
    trials = [np.asarray(x, dtype=np.float64) for x in (
        q_pre, theta_diff, rho, accel, t_read, t_stop, q_pre if start is None else start,
        np.zeros((B, n)) if start_velocity is None else start_velocity)]
    k = int(np.ceil(np.max(t_stop) * settings.rate_hz / record_every)) + 1 if record_every and B else 0
    kernels = [lane_kernel(r.chain, "aba") for r in robots]
    # one kernel call runs robots of one structure: split by structure, then merge
    merged: dict[str, np.ndarray] = {}
    for aba in dict.fromkeys(kn.fn for kn in kernels):
        idx = [i for i, kn in enumerate(kernels) if kn.fn is aba]
        rows = np.flatnonzero(np.isin(which, idx))
        ids = np.arange(B) if trial_ids is None else np.asarray(trial_ids, dtype=np.int64)
        part = _simulate_structure(model, [robots[i] for i in idx], [kernels[i] for i in idx], controller,
                                   [x[rows] for x in trials], ids[rows], np.searchsorted(idx, which[rows]), settings, k,
                                   max(record_every, 1), friction)
        _merge_rows(merged, part, rows, B)
    return merged


def _check_independent(model: Robot, robots: Sequence[Robot] = ()) -> None:
    if any(r.coupling is not None for r in (model, *robots)):
        raise InvalidParameterError("robot", model.name, "its chain has mimic joints; the closed-loop simulation "
                                    "runs independent joints only: choose an end-effector before the gripper (--ee)")


def _merge_rows(merged: dict[str, np.ndarray], part: dict[str, np.ndarray], rows: np.ndarray, B: int) -> None:
    """Put the outputs ``part`` of trials ``rows`` into ``merged`` (arrays of B trials)."""
    for name, v in part.items():
        merged.setdefault(name, np.zeros((B, *v.shape[1:]), dtype=v.dtype))[rows] = v


def _simulate_structure(model: Robot, robots: list[Robot], kernels: list[Kernel], controller: Controller | None,
                        trials: list[FloatArray], ids: np.ndarray, which: np.ndarray, settings: ServoSettings,
                        k: int, record_every: int, friction: bool) -> dict[str, np.ndarray]:
    """:func:`simulate` for actual robots that share their lane kernels; ``ids`` (B,) are
    the trials' indices in the whole batch (their noise keys)."""
    B, n = trials[0].shape
    zeros = np.zeros(n)
    kind = "passive" if controller is None else controller.kind
    kp = zeros if controller is None else np.asarray(controller.kp)
    kv = zeros if controller is None else np.asarray(controller.kv)
    rate, substeps = float(settings.rate_hz or DEFAULT_RATE_HZ), int(settings.substeps or 1)
    # groups of LANES trials of one robot and of similar length run in lock step; each
    # robot's last group is padded with copies of its last trial
    ticks = np.ceil(trials[5] * rate - 1e-9)
    blocks: list[np.ndarray] = []
    back = np.empty(B, dtype=np.int64)  # where each trial runs
    for r in range(len(robots)):
        rows = np.flatnonzero(which == r)
        rows = rows[np.argsort(ticks[rows], kind="stable")]
        if rows.size:
            back[rows] = sum(b.size for b in blocks) + np.arange(rows.size)
            blocks.append(np.concatenate([rows, np.full(-rows.size % LANES, rows[-1])]))
    order = np.concatenate(blocks) if blocks else np.zeros(0, dtype=np.int64)
    Bp = order.size
    out = {name: np.zeros((Bp, n)) for name in ("q", "qd", "qref", "qdref", "edot")}
    ints = {name: np.zeros(Bp, dtype=np.int64) for name in ("saturated_ticks", "ticks", "velocity_exceeded", "failed",
                                                                 "evaluations")}
    peak = np.zeros((Bp, 2))
    traj = np.zeros((Bp, k, 2 * n))
    m = model.chain
    chains = [r.chain for r in robots]
    fr = [np.array([getattr(c, f) for c in chains]) if friction else np.zeros((len(robots), n))
          for f in ("viscous", "coulomb_pos", "coulomb_neg")]
    frm = (m.viscous, m.coulomb_pos, m.coulomb_neg) if friction else (zeros, zeros, zeros)
    km = lane_kernel(m, "rnea")
    mdiag = np.array([np.diagonal(r.mass_matrix(np.mean(trials[0][which == j], axis=0) if np.any(which == j)
                                                else np.zeros(n))) for j, r in enumerate(robots)])
    # the plant's kernels without their friction: the servo loop applies its own (smoothed) law
    plant = K.Plant(*ro(np.array([kn.zeroed(*FRICTION) for kn in kernels]), np.array([c.armature for c in chains]), *fr,
                        np.array([r.torque_limits for r in robots]), np.array([r.velocity_limits for r in robots]),
                        which[order[::LANES]], mdiag))
    gains_and_sensing = ro(kp, kv, np.full(n, settings.friction_smoothing_rad_s),
                           np.full(n, settings.quantization_rad), np.full(n, settings.noise_rad))
    servo = K.Servo(CONTROLLER_CODE[kind], *gains_and_sensing, int(settings.seed),  # type: ignore[call-arg,arg-type]
                    1.0 / rate, substeps, int(settings.band_substeps), int(settings.stiff_substeps),
                    not (settings.noise_rad > 0 or settings.quantization_rad > 0 or settings.encoder_velocity))
    ordered = K.Trials(ro(ids[order].astype(np.int64))[0], *ro(*(np.ascontiguousarray(x[order]) for x in trials)))
    results = K.Results(out["q"], out["qd"], out["qref"], out["qdref"], out["edot"], ints["saturated_ticks"],
                        ints["ticks"], ints["velocity_exceeded"], peak, ints["failed"], ints["evaluations"], traj,
                        record_every)
    model_in = K.Model(*ro(km.zeroed(*FRICTION), *frm))  # the servo adds the model's friction itself
    groups = Bp // LANES
    workers = _run_threads(groups)
    loop = servo_loop()
    words = K.describe(LANES, kernels[0].fn.address, km.fn.address, plant, model_in, servo, ordered, results)
    longest_first = np.argsort(-ticks[order].reshape(groups, LANES).max(axis=1), kind="stable")
    def piece(g: int, alive: object = (kernels, km, plant, model_in, servo, ordered, results)) -> None:
        """One group (step = groups).  It holds (``alive``) what the words point to: after an
        interrupt its thread finishes the piece, writing into these arrays, not freed memory."""
        loop(words, g, groups)

    in_pieces(piece, [int(g) for g in longest_first], workers)  # handed to threads as they free up
    return {**{name: v[back] for name, v in (out | ints).items()}, "peak_torque_ratio": peak[back, 0],
            "peak_applied_torque_ratio": peak[back, 1], "trajectory": traj[back]}


def closed_loop_trials(model: Robot, task: ReachingTask, mass_errors: Sequence[float], speeds: TableLike, *,
                       controller: Controller | None = None, controller_kind: ControllerKind = "pd-feedforward",
                       settings: ServoSettings | None = None,
                       progress: Callable[[int, int], object] | None = None,
                       notice: Callable[[str], object] | None = None) -> pd.DataFrame:
    """The trials table of the closed-loop experiment, with the quasi-static prediction of
    each trial beside it (``qs_*`` columns) and the closed-loop diagnostics:

    ``e{i}_rad`` / ``qs_e{i}_rad`` joint errors at G; ``edot_norm_rad_s``; ``settle_ratio``
    (‖ė‖·τ_servo/‖e‖ at G, small = settled); ``cruise_time_constants`` (T_mt / τ_servo);
    ``saturated_ticks``, ``saturated``, ``peak_torque_ratio`` (max commanded |τ|/limit),
    ``peak_applied_torque_ratio`` (after clipping, <= 1),
    ``velocity_limit_exceeded``, ``servo_rate_hz``, ``substeps`` (RK4), ``stiff_substeps``
    (Rosenbrock steps on every tick, 0 for RK4); ``diverged`` flags a trial whose
    state blew up (its errors are NaN; the other trials are unaffected).

    The servo's own error apart: ``servo_own_d{x,y,z,_along}_m`` is the error of the same trial
    with the actual robot equal to the model (δ = 0; same friction, same noise), run in the
    same batched call, and ``model_part_d*_m`` / ``model_part_e{i}_rad`` the difference, the part
    that the model error causes and that quasi-static theory predicts.  Servo rate and
    substeps left ``None`` are chosen by :func:`choose_servo`.  ``progress(done, total)`` is
    called as the trials run (then they run in parts, with identical results); ``notice(text)``
    hears the estimated time before a long run starts (:func:`closed_loop_work`).
    """
    import pandas as pd

    settings = settings or ServoSettings()
    ctrl = controller or default_controller(model, task.q_goal, controller_kind)
    actuals = [model.with_mass_error(float(delta)) for delta in mass_errors]
    settings = choose_servo(model, ctrl, task.q_goal, settings, actuals).settings
    qs = quasi_static_trials(model, task, mass_errors, speeds, controller=ctrl)
    paths = _paths(task, speeds, settings)
    _check_size(model, actuals[0] if actuals else model, ctrl, paths,
                len(actuals) * (2 if settings.noise_rad > 0 else 1) + (settings.noise_rad <= 0), settings, notice)
    res_all = _run_with_twins(model, actuals, ctrl, paths, settings, progress)
    N = len(speeds)
    per_trial = settings.noise_rad > 0  # then each trial has its own twin (its own noise)
    frames = []
    for j, actual in enumerate(actuals):
        res = {name: v[j * N:(j + 1) * N] for name, v in res_all.items()}
        tw = (len(actuals) + (j if per_trial else 0)) * N
        twin = {name: v[tw:tw + N] for name, v in res_all.items()}
        block = qs.iloc[j * N:(j + 1) * N].reset_index(drop=True).copy()
        frames.append(_table_block(model, actual, ctrl, task, paths, settings, block, res, twin,
                                   model.forward_kinematics(res_all["qref"][:N]).position))
    out = pd.concat(frames, ignore_index=True)
    out["trial"] = np.arange(len(out))
    return out


class _Paths(NamedTuple):
    """The reference of each speed's trial: (N,) distance index, T_mt, ρ, path acceleration,
    the read time at G and the stop time; (N, n) the path's start and joint displacement."""

    idx: np.ndarray
    T: FloatArray
    rho: FloatArray
    accel: FloatArray
    t_read: FloatArray
    t_stop: FloatArray
    q_pre: FloatArray
    theta: FloatArray


def _paths(task: ReachingTask, speeds: TableLike, settings: ServoSettings) -> _Paths:
    """The reference path runs s = 0 at q_pre, margin at S (cruise reached), 1 + margin at G."""
    assert settings.rate_hz is not None
    idx = np.asarray(speeds["distance_index"], dtype=np.int64)
    T = np.asarray(speeds["t_mt_s"], dtype=np.float64)
    rho = 1.0 / T
    accel = _path_accel(task, idx, rho, settings)
    s_pre = task.margin  # path from q_pre to S
    t_acc = rho / accel
    t_read = t_acc + (1.0 + s_pre - 0.5 * accel * t_acc**2) / rho
    t_stop = t_read + 1.0 / settings.rate_hz
    return _Paths(idx, T, rho, accel, t_read, t_stop, task.q_pre[idx], task.theta_diff[idx])


SECONDS_PER_JOINT_EVALUATION = 5e-8  # one plant evaluation (ABA) of one joint of one trial, one thread
# (measured on the project's 2-core x86_64 machine: benchmarks/bench_closed_loop.py)
BAND_COST = 1.4  # an evaluation in a friction band (a Rosenbrock stage: a linear solve besides) in RK4 ones
# (measured: TIAGo's closed loop, 87 % of it in the band, against the xArm7's, nearly none)


def _run_threads(groups: int) -> int:
    """The threads a run of ``groups`` groups of lanes gets (a group: a millisecond or more, handed
    out as threads free up), in the run and in its estimate alike."""
    return threads_deserved(max(1, groups), seconds_each=1e-3, pieces=True)


def _seconds(model: Robot, evaluations: float, band: float, threads: int) -> float:
    return (evaluations + (BAND_COST - 1.0) * band) * model.dof * SECONDS_PER_JOINT_EVALUATION / threads


class ClosedLoopWork(NamedTuple):
    """The work of a closed-loop run before it starts: ``evaluations`` of the plant's dynamics
    (ABA, all trials and their δ = 0 twins), of which ``band`` fall in Coulomb friction bands
    (joints moving slower than their friction's smoothing allows RK4 to follow), and
    ``seconds`` the wall time that makes on the CPUs free now; ``band_joints`` (names) the joints
    whose bands cost most; ``substeps`` the RK4 steps per servo tick the plant's stiffness needs."""

    evaluations: float
    band: float
    seconds: float
    band_joints: tuple[str, ...]
    substeps: int = 1
    stiff_substeps: int = 0

    def describe(self) -> str:
        why = ""
        if self.stiff_substeps:
            why = (f"; every servo tick {self.stiff_substeps} steps of the L-stable Rosenbrock method "
                   f"({2 * self.stiff_substeps} plant evaluations, {self.stiff_substeps / 2:.3g}x an RK4 tick), "
                   "which the joints' own viscous damping needs (a stiff plant: a light joint with a damped axis)")
        elif self.band > 0.5 * self.evaluations:
            why = (f"; {100 * self.band / self.evaluations:.0f} % of it integrates the Coulomb friction band of "
                   f"{', '.join(self.band_joints)} (joints slow or stuck in their friction in this task)")
        elif self.substeps > 1:
            why = (f"; {self.substeps} RK4 steps per servo tick, which the joints' own viscous damping needs "
                   "(a stiff plant)")
        return f"about {self.seconds:.0f} s ({self.evaluations:.3g} plant evaluations){why}"


def closed_loop_work(model: Robot, paths: _Paths, runs: int, settings: ServoSettings) -> ClosedLoopWork:
    """Estimate :class:`ClosedLoopWork` of ``runs`` copies (mass errors and twins) of ``paths``.

    Each tick costs ``4 × substeps`` evaluations (RK4) or ``2 × stiff_substeps`` (Rosenbrock, on
    a stiff plant), or ``2 × band_substeps`` (the Rosenbrock steps of the friction band) while a
    moving joint's reference speed is below the speed ``v*`` at which its Coulomb slope
    ``Tc sech²(v/v_eps)/v_eps`` stops being stiff for one tick (the kernel's own rule, at the
    model's joint inertia at G).
    """
    assert settings.rate_hz is not None
    sub = float(settings.substeps or 1)
    period = 1.0 / settings.rate_hz
    ticks = np.ceil(paths.t_stop * settings.rate_hz)  # (N,)
    c = model.chain
    fc = np.maximum(c.coulomb_pos, -c.coulomb_neg)
    inertia = np.diagonal(model.mass_matrix(paths.q_pre.mean(axis=0) if len(paths.q_pre) else np.zeros(model.dof)))
    v_eps = settings.friction_smoothing_rad_s
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = sub * inertia * v_eps / (period * fc)  # sech²(v*/v_eps) at the edge of the band
        v_star = np.where(ratio < 1.0, v_eps * np.arccosh(1.0 / np.sqrt(np.minimum(ratio, 1.0))), 0.0)  # (n,)
        theta = np.abs(paths.theta)  # (N, n)
        joint_accel = paths.accel[:, None] * theta
        t_band = np.where(paths.rho[:, None] * theta <= v_star, np.inf, v_star / joint_accel + period)
    t_band = np.where((theta > 0) & (v_star > 0), t_band, 0.0)  # (N, n)
    band_ticks = np.minimum(np.ceil(t_band.max(axis=1, initial=0.0) * settings.rate_hz), ticks)
    tick, band_tick = _tick_costs(settings)
    per = tick * (ticks - band_ticks) + band_tick * band_ticks
    evaluations = runs * float(per.sum())
    band = runs * float((band_tick * band_ticks).sum())
    cost = np.sum(np.minimum(np.ceil(t_band * settings.rate_hz), ticks[:, None]), axis=0)  # per joint
    names = tuple(model.joint_names[i] for i in np.argsort(-cost) if cost[i] > 0.2 * cost.max(initial=0.0) > 0)[:3]
    threads = _run_threads(len(paths.T) * runs // LANES)
    if settings.stiff_substeps:  # every evaluation a Rosenbrock stage, as in a band
        band = evaluations
    return ClosedLoopWork(evaluations, band, _seconds(model, evaluations, band, threads), names, int(sub),
                          int(settings.stiff_substeps))


def _tick_costs(settings: ServoSettings) -> tuple[float, float]:
    """Plant evaluations of a servo tick out of a friction band and in one (the kernel's rule)."""
    sub = float(settings.substeps or 1)
    stiff = float(settings.stiff_substeps)
    tick = 2.0 * stiff if stiff else 4.0 * sub
    return tick, 2.0 * max(sub, stiff, settings.band_substeps)


MAX_CLOSED_LOOP_S = 3600.0


NOTICE_S = 5.0  # a closed loop estimated longer is announced before it starts (the estimate can be
# 1.5x short on a slow hour of a shared machine: every run that may pass 10 s is announced)
PILOT_S = 10.0  # an arm with Coulomb friction whose band might take longer is measured on a pilot first


def _pilot(model: Robot, actual: Robot, ctrl: Controller, paths: _Paths, settings: ServoSettings,
           work: ClosedLoopWork, runs: int) -> ClosedLoopWork:
    """The work measured on a pilot: one group of lanes (the shortest and the median trial of
    each distance), run and its plant evaluations counted; stick-slip of a joint its gains
    cannot free puts a trial in its friction band throughout, which the reference alone does
    not show.  The seconds follow from the evaluations as :func:`closed_loop_work`'s do, not from
    the pilot's own time: its lanes mix trials in and out of the band, which the run's groups
    (trials of like length) do not, and it took six times longer per trial (the xArm7)."""
    assert settings.rate_hz is not None
    rows = np.unique(np.concatenate([[g[np.argmin(paths.T[g])], g[np.argsort(paths.T[g])[len(g) // 2]]]
                                     for g in (np.flatnonzero(paths.idx == i) for i in np.unique(paths.idx))]))
    rows = rows[:LANES]
    start = _static_start(model, actual, ctrl, paths.q_pre[rows])
    res = simulate(model, actual, ctrl, paths.q_pre[rows], paths.theta[rows], paths.rho[rows], paths.accel[rows],
                   paths.t_read[rows], paths.t_stop[rows], settings, start=start)  # one group: one thread
    ticks = np.ceil(paths.t_stop * settings.rate_hz)
    scale = runs * float(ticks.sum()) / float(ticks[rows].sum())
    tick, band_tick = _tick_costs(settings)
    evaluations = float(res["evaluations"].sum()) * scale
    out_of_band = tick * float(ticks[rows].sum())
    band = evaluations if settings.stiff_substeps else (
        max(0.0, float(res["evaluations"].sum()) - out_of_band) * scale / max(1.0 - tick / band_tick, 1e-9))
    threads = _run_threads(len(paths.T) * runs // LANES)
    band = min(band, evaluations)
    seconds = _seconds(model, evaluations, band, threads)
    if seconds <= work.seconds:
        return work
    return ClosedLoopWork(evaluations, band, seconds, _slowest(model, res), int(settings.substeps or 1),
                          int(settings.stiff_substeps))


def _slowest(model: Robot, res: dict[str, np.ndarray]) -> tuple[str, ...]:
    """The joints slowest relative to their reference at G in a pilot (the stuck ones)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        lag = np.nanmean(np.abs(res["qdref"] - res["qd"]) / np.abs(res["qdref"]), axis=0)
    return tuple(model.joint_names[i] for i in np.argsort(-np.nan_to_num(lag))[:2])


def _check_size(model: Robot, actual: Robot, ctrl: Controller, paths: _Paths, runs: int,
                settings: ServoSettings, notice: Callable[[str], object] | None = None) -> ClosedLoopWork:
    """The run's work (:func:`closed_loop_work`, measured on a pilot when the arm has Coulomb
    friction and the run is more than a few groups); announced through ``notice`` when longer
    than :data:`NOTICE_S`, refused past :data:`MAX_CLOSED_LOOP_S`."""
    _check_independent(model)
    work = closed_loop_work(model, paths, runs, settings)
    c = model.chain
    tick, band_tick = _tick_costs(settings)
    band_factor = band_tick / tick  # a band tick against one out of the band
    for pilot in (False, True):
        if work.seconds > MAX_CLOSED_LOOP_S:
            raise ResourceLimitError("the closed-loop run", work.describe(), f"{MAX_CLOSED_LOOP_S:.0f} s",
                                     "use fewer movement times, mass errors or distances, a lower --servo-rate or "
                                     "fewer --substeps")
        if (not pilot and np.any(np.maximum(c.coulomb_pos, -c.coulomb_neg) > 0)
                and work.seconds * band_factor > PILOT_S and len(paths.T) * runs > 4 * LANES):
            work = _pilot(model, actual, ctrl, paths, settings, work, runs)
    if notice is not None and work.seconds > NOTICE_S:
        notice(f"the closed loop will take {work.describe()}")
    return work


def _run_with_twins(model: Robot, actuals: list[Robot], ctrl: Controller, paths: _Paths, settings: ServoSettings,
                    progress: Callable[[int, int], object] | None) -> dict[str, np.ndarray]:
    """Every trial, then its δ = 0 twins (the actual robot equal to the model) in the same batched
    call: one per speed, or one per trial when measurement noise makes each trial's own."""
    J, N = len(actuals), len(paths.T)
    twin = model.with_mass_error(0.0)
    T_twins = J if settings.noise_rad > 0 else 1
    which = np.r_[np.repeat(np.arange(J), N), np.full(T_twins * N, J)]
    ids = np.r_[np.arange(J * N), np.arange(T_twins * N)]
    start = np.concatenate([_static_start(model, actual, ctrl, paths.q_pre) for actual in actuals]
                           + [_static_start(model, twin, ctrl, paths.q_pre)] * T_twins)
    tiled = [np.tile(x, (J + T_twins,) + (1,) * (x.ndim - 1))
             for x in (paths.q_pre, paths.theta, paths.rho, paths.accel, paths.t_read, paths.t_stop)]
    return _simulate_in_parts(model, [*actuals, twin], ctrl, tiled, settings, which, start, progress, ids)


def _table_block(model: Robot, actual: Robot, ctrl: Controller, task: ReachingTask, paths: _Paths,
                 settings: ServoSettings, block: pd.DataFrame, res: dict[str, np.ndarray],
                 twin: dict[str, np.ndarray], q_ref_pos: FloatArray) -> pd.DataFrame:
    """The trials of one mass error: its quasi-static ``block`` with the closed-loop columns (the
    columns it has keep their places, the new ones follow in order; one frame built at once)."""
    import pandas as pd

    q_act, q_ref = res["q"], res["qref"]
    d = actual.forward_kinematics(q_act).position - q_ref_pos
    d0 = model.with_mass_error(0.0).forward_kinematics(twin["q"]).position - q_ref_pos
    e = q_ref - q_act
    e0 = q_ref - twin["q"]
    _, e_qs = quasi_static_error(model, actual, ctrl, task.q_goal, paths.theta * paths.rho[:, None])
    B = len(block)
    cols: dict[str, np.ndarray] = {name: block[name].to_numpy() for name in block.columns}
    for axis, col in zip("xyz", ("dx_m", "dy_m", "dz_m"), strict=True):
        cols[f"qs_d{axis}_m"] = cols[col]
    cols["qs_d_along_m"] = cols["d_along_m"]
    cols["mode"] = np.full(B, "closed-loop", dtype=object)
    cols["dx_m"], cols["dy_m"], cols["dz_m"] = d[:, 0], d[:, 1], d[:, 2]
    cols["d_along_m"] = along(d, task.direction)
    for name, v in (("servo_own", d0), ("model_part", d - d0)):
        for k, axis in enumerate("xyz"):
            cols[f"{name}_d{axis}_m"] = v[:, k]
        cols[f"{name}_d_along_m"] = along(v, task.direction)
    for i in range(model.dof):
        cols[f"e{i + 1}_rad"] = e[:, i]
        cols[f"qs_e{i + 1}_rad"] = e_qs[:, i]
        cols[f"model_part_e{i + 1}_rad"] = e[:, i] - e0[:, i]
    cols |= _diagnostics(res, e, servo_time_constant(model, ctrl, task.q_goal), paths.T, settings)
    bad = (res["failed"] > 0) | (twin["failed"] > 0)
    cols["diverged"] = bad
    if bad.any():
        for name in ["dx_m", "dy_m", "dz_m", "d_along_m", *(f"e{i + 1}_rad" for i in range(model.dof)),
                     *(f"model_part_e{i + 1}_rad" for i in range(model.dof)), "edot_norm_rad_s", "settle_ratio",
                     *(f"{p}_d{a}_m" for p in ("servo_own", "model_part") for a in ("x", "y", "z", "_along"))]:
            cols[name] = np.where(bad, np.nan, cols[name])
    return pd.DataFrame(cols, index=block.index)


def _diagnostics(res: dict[str, np.ndarray], e: FloatArray, tau_servo: float, T: FloatArray,
                 settings: ServoSettings) -> dict[str, np.ndarray]:
    """The servo's state at G (settling, saturation, limits) and its settings, as columns."""
    edot = np.linalg.norm(res["edot"], axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        settle = edot * tau_servo / np.linalg.norm(e, axis=-1)
    return {"edot_norm_rad_s": edot, "settle_ratio": settle, "cruise_time_constants": T / tau_servo,
            "saturated_ticks": res["saturated_ticks"], "saturated": res["saturated_ticks"] > 0,
            "peak_torque_ratio": res["peak_torque_ratio"],
            "peak_applied_torque_ratio": res["peak_applied_torque_ratio"],
            "velocity_limit_exceeded": res["velocity_exceeded"] > 0,
            "servo_rate_hz": np.full(len(edot), settings.rate_hz), "substeps": np.full(len(edot), settings.substeps),
            "stiff_substeps": np.full(len(edot), settings.stiff_substeps),
            "plant_evaluations": res["evaluations"]}


def _simulate_in_parts(model: Robot, actuals: list[Robot], ctrl: Controller, tiled: list[FloatArray],
                       settings: ServoSettings, which: np.ndarray, start: FloatArray,
                       progress: Callable[[int, int], object] | None,
                       trial_ids: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """:func:`simulate` over all trials, in about ten parts when ``progress`` is given (trial ids
    keep the noise of each trial, so the parts give the numbers of one call)."""
    B = tiled[0].shape[0]
    q_pre, theta, rho, accel, t_read, t_stop = tiled
    ids = np.arange(B) if trial_ids is None else trial_ids
    if progress is None:
        return simulate(model, actuals, ctrl, q_pre, theta, rho, accel, t_read, t_stop, settings, actual_index=which,
                        start=start, trial_ids=ids)
    size = max(4 * LANES, -(-B // 10))
    merged: dict[str, np.ndarray] = {}
    for lo in range(0, B, size):
        rows = np.arange(lo, min(B, lo + size))
        part = simulate(model, actuals, ctrl, q_pre[rows], theta[rows], rho[rows], accel[rows], t_read[rows],
                        t_stop[rows], settings, actual_index=which[rows], start=start[rows], trial_ids=ids[rows])
        _merge_rows(merged, part, rows, B)
        progress(int(rows[-1]) + 1, B)
    return merged


def errors_at_goal(model: Robot, actuals: Sequence[Robot], controller: Controller, task: ReachingTask,
                   speeds: TableLike, settings: ServoSettings) -> FloatArray:
    """The closed-loop end-effector error at G (A, N, 3) m, ``d = p_actual - p_reference``, of
    every speed row (N) for every actual robot (A) under the model's ``controller``: the same
    trials as :func:`closed_loop_trials` (start at the servo's rest, no noise), for robots that
    differ in their inertial parameters (mass errors per link, for example)."""
    settings = choose_servo(model, controller, task.q_goal, settings, actuals).settings
    paths = _paths(task, speeds, settings)
    _check_size(model, actuals[0] if actuals else model, controller, paths, len(actuals), settings)
    A, N = len(actuals), len(paths.T)
    which = np.repeat(np.arange(A), N)
    start = np.concatenate([_static_start(model, actual, controller, paths.q_pre) for actual in actuals])
    tiled = [np.tile(x, (A,) + (1,) * (x.ndim - 1))
             for x in (paths.q_pre, paths.theta, paths.rho, paths.accel, paths.t_read, paths.t_stop)]
    q_pre, theta, rho, accel, t_read, t_stop = tiled
    res = simulate(model, list(actuals), controller, q_pre, theta, rho, accel, t_read, t_stop, settings,
                   actual_index=which, start=start)
    if np.any(res["failed"] > 0):
        raise InvalidParameterError("closed loop", int(np.sum(res["failed"] > 0)),
                                    "trials diverged; raise --servo-rate or lower the gains")
    p_ref = model.forward_kinematics(res["qref"][:N]).position
    return np.stack([actuals[a].forward_kinematics(res["q"][a * N:(a + 1) * N]).position - p_ref for a in range(A)])


class ClosedLoopRun(NamedTuple):
    """The closed-loop trials (with the agreement columns), the servo settings used, and what was
    chosen for them, in words."""

    table: pd.DataFrame
    settings: ServoSettings
    notes: tuple[str, ...]


def run_closed_loop(model: Robot, task: ReachingTask, mass_errors: Sequence[float], speeds: TableLike,
                    controller: Controller, settings: ServoSettings,
                    progress: Callable[[int, int], object] | None = None,
                    notice: Callable[[str], object] | None = None) -> ClosedLoopRun:
    """The closed-loop experiment as the commands run it: the servo chosen for the model and its
    actual robots (:func:`~motorcap.trials.servo.choose_servo`), the trials, and their agreement
    with the quasi-static prediction (:func:`~motorcap.trials.agreement.with_agreement`)."""
    servo = choose_servo(model, controller, task.q_goal, settings, [model.with_mass_error(d) for d in mass_errors])
    table = closed_loop_trials(model, task, mass_errors, speeds, controller=controller, settings=servo.settings,
                               progress=progress, notice=notice)
    return ClosedLoopRun(with_agreement(table), servo.settings, tuple(servo.notes))
