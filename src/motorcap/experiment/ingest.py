"""A robot's log against its plan: the clock alignment and the measured error at G of each trial.

1. *Clock.*  The log's clock is ``t_log = t_plan + τ``.  A coarse ``τ`` comes from the
   cross-correlation of the joint speed (plan against log, 10 ms grid); then, trial by trial,
   a search of ±2 s and Gauss–Newton on the positions give each trial's own ``τ_k`` (a plan
   sent as one goal per trial has a gap before each).  The anchor is the controller's recorded
   reference when the log has it: it *is* the plan, so ``τ_k`` is exact to the samples' timing.
   Without it the measured positions are matched to the plan over the move into the trial
   (slow, where the tracking error is smallest, less a constant per trial); a tracking error
   that follows the speed (friction the model lacks, a viscous error, a latency) then cannot be
   told from a clock offset: on the stand-in arm of the tests, with 0.8 N·m of unmodelled
   friction, the clock comes out 1.5–5 ms late, and the error along the motion is not measured
   (said in the output).
2. *Error at G.*  ``e(t) = q_measured(t) - q_plan(t - τ_k)`` at the samples around ``t_G +
   τ_k``, interpolated linearly at that instant; ``d = FK(q_G + e) - FK(q_G)``.
3. *Uncertainty.*  Per joint, the encoder noise (the spread of the measured positions at rest,
   in the second half of each rest and dwell, from second differences) and quantization (the step of the measured
   values' lattice, ``step/√12``); the interpolation error ``|ë| (t_G - t_i)(t_{i+1} - t_G) / 2``
   from the second differences of ``e``; and the clock's ``σ_τ`` with the stamps' own jitter
   (the spread of the intervals about whole multiples of the usual one), times the speed at G.
   Mapped to the end-effector by the position Jacobian at G.  The stated bound per axis is
   ``3σ`` of the random parts plus the interpolation and ``3σ_τ`` parts, added in magnitude.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from motorcap.exceptions import LogFileError
from motorcap.experiment.log import JointLog
from motorcap.experiment.plan import Plan
from motorcap.geometry import along
from motorcap.robots.model import Robot

FloatArray = NDArray[np.float64]
COARSE_STEP_S = 0.01
LOCAL_SEARCH_S = 2.0
WIDE_SEARCH_S = 20.0  # a trial not found beside its neighbours' offsets is searched this far from the coarse one
MAX_SPAN_S = 48 * 3600.0
MAX_GAP_FACTOR = 5.0  # samples bracketing G further apart than this many median intervals: not measured
REFERENCE_RMS_RAD = 2e-3  # the recorded reference may differ from the plan by this much (controller's splines)
MEASURED_RMS_RAD = 0.05  # the measured motion may differ from the plan by this much (tracking error)


@dataclass(frozen=True)
class Alignment:
    """Per trial of the plan (N,): ``offset_s`` τ_k (log = plan + τ), its ``sigma_s``, the RMS
    position residual after alignment ``rms_rad``, and ``covered`` (the log has the trial);
    ``anchor`` is ``reference`` or ``measured motion``; ``coarse_s`` the global estimate."""

    anchor: str
    coarse_s: float
    offset_s: FloatArray
    sigma_s: FloatArray
    rms_rad: FloatArray
    covered: NDArray[np.bool_]


def _interp(t_new: FloatArray, t: FloatArray, q: FloatArray) -> FloatArray:
    """``q`` (k, n) at times ``t`` (k,), linearly interpolated at ``t_new`` (...,) → (..., n)."""
    flat = t_new.reshape(-1)
    out = np.stack([np.interp(flat, t, q[:, j]) for j in range(q.shape[1])], axis=-1)
    return out.reshape(*t_new.shape, q.shape[1])


def coarse_offset(plan: Plan, t: FloatArray, q: FloatArray) -> float:
    """The clock offset (s) that best lines up the joint speed of the log (``q`` (k, n) at ``t``)
    with the plan's, on a :data:`COARSE_STEP_S` grid (FFT cross-correlation)."""
    span = float(t[-1] - t[0])
    if span > MAX_SPAN_S:
        raise LogFileError("log", f"spans {span / 3600:.3g} h; cut it to the experiment (at most "
                                  f"{MAX_SPAN_S / 3600:g} h)")
    h = COARSE_STEP_S
    tp = np.arange(0.0, plan.duration_s, h)
    _, qd_p, _ = plan.reference(tp)
    vp = np.linalg.norm(qd_p, axis=-1)
    tl = np.arange(t[0], t[-1], h)
    if tl.size < 3:
        raise LogFileError("log", f"covers {span:.3g} s; a trial needs more")
    ql = _interp(tl, t, q)
    vl = np.linalg.norm(np.diff(ql, axis=0), axis=-1) / h
    tl = tl[:-1] + 0.5 * h
    from scipy import signal  # 0.4 s to import: only when a log is aligned

    c = signal.correlate(vl - vl.mean(), vp - vp.mean(), mode="full", method="fft")
    s = int(np.argmax(c)) - (vp.size - 1)
    return float(tl[0] + s * h - tp[0] - 0.5 * h)


def _trial_window(plan: Plan, k: int, measured_anchor: bool) -> tuple[float, float]:
    """The plan times over which trial ``k`` is aligned."""
    tr = plan.trials[k]
    if measured_anchor and tr.t_rest_s > tr.t_move_s:
        return tr.t_move_s, tr.t_rest_s  # the move into the trial: slow, small tracking error
    return tr.t_move_s, tr.t_end_s


def _local_offset(plan: Plan, t: FloatArray, q: FloatArray, lo: float, hi: float, guess: float,
                  demean: bool, search_s: float = LOCAL_SEARCH_S) -> tuple[float, float, float, bool]:
    """Offset, its σ and the RMS residual of the plan's window [lo, hi] against the log (``q``
    at ``t``): a grid search of ±:data:`LOCAL_SEARCH_S` around ``guess``, then Gauss–Newton on
    the log's own samples.  Returns covered = False when the log lacks most of the window."""
    tw = np.arange(lo, hi, 0.02)
    if tw.size < 3:
        tw = np.linspace(lo, hi, 5)
    q_plan, _, _ = plan.reference(tw)
    step = COARSE_STEP_S if search_s <= LOCAL_SEARCH_S else 2 * COARSE_STEP_S
    shifts = guess + np.arange(-search_s, search_s + 1e-12, step)
    x = tw[None, :] + shifts[:, None]
    inside = (x >= t[0]) & (x <= t[-1])
    cover = inside.mean(axis=1)
    if cover.max() < 0.9:
        return guess, np.inf, np.inf, False
    r = _interp(x, t, q) - q_plan[None]
    if demean:
        w = inside[..., None]
        r = r - np.sum(np.where(w, r, 0.0), axis=1, keepdims=True) / np.maximum(w.sum(axis=1, keepdims=True), 1)
    cost = np.where(cover >= 0.9, np.sum(np.where(inside[..., None], r**2, 0.0), axis=(1, 2))
                    / np.maximum(inside.sum(axis=1), 1), np.inf)
    tau = float(shifts[int(np.argmin(cost))])
    sel = (t >= lo + tau - 0.1) & (t <= hi + tau + 0.1)
    ts, qs = t[sel], q[sel]
    inwin = (ts - tau >= lo) & (ts - tau <= hi)
    sigma = np.inf
    for _ in range(30):
        tt, qq = ts[inwin], qs[inwin]
        if tt.size < 3:
            return tau, np.inf, np.inf, False
        qp, qdp, _ = plan.reference(tt - tau)
        res = qq - qp
        jac = qdp  # d(residual)/dτ = +qd_plan(t - τ)
        if demean:
            res = res - res.mean(axis=0)
            jac = jac - jac.mean(axis=0)
        jj = float(np.sum(jac * jac))
        if jj <= 0:
            break
        step = -float(np.sum(jac * res)) / jj
        tau += step
        dof = max(res.size - 1 - (res.shape[1] if demean else 0), 1)
        sigma = float(np.sqrt(float(np.sum(res**2)) / dof / jj))
        if abs(step) < 1e-12:
            break
    qp, _, _ = plan.reference(ts[inwin] - tau)
    res = qs[inwin] - qp
    if demean:
        res = res - res.mean(axis=0)
    return tau, sigma, float(np.sqrt(np.mean(res**2))), True


def align(plan: Plan, log: JointLog) -> Alignment:
    """The clock offset of every trial of ``plan`` in ``log`` (see the module docstring)."""
    anchor = "reference" if log.q_ref is not None and log.t_ref is not None else "measured motion"
    t, q = (log.t_ref, log.q_ref) if anchor == "reference" else (log.t, log.q)
    assert t is not None and q is not None
    coarse = coarse_offset(plan, t, q)
    N = len(plan.trials)
    off, sig, rms = np.full(N, coarse), np.full(N, np.inf), np.full(N, np.inf)
    covered = np.zeros(N, dtype=bool)
    demean = anchor != "reference"
    limit = MEASURED_RMS_RAD if demean else REFERENCE_RMS_RAD
    guess = coarse
    for k in range(N):  # each trial from where the one before it was found (goals sent apart drift)
        lo, hi = _trial_window(plan, k, demean)
        tau, s, r, ok = _local_offset(plan, t, q, lo, hi, guess, demean)
        if ok and r <= limit:
            off[k], sig[k], rms[k], covered[k] = tau, s, r, True
            guess = tau
        elif ok:  # the log has this stretch, but it does not match here: kept for the check below
            off[k], sig[k], rms[k] = tau, s, r
    for missed in np.flatnonzero(~covered)[::-1]:  # the ones missed, last first: from the next trial found,
        k = int(missed)  # else a wider search
        lo, hi = _trial_window(plan, k, demean)
        later = np.flatnonzero(covered[k:])
        guesses = [(float(off[k + later[0]]), LOCAL_SEARCH_S)] if later.size else []
        for g, width in [*guesses, (coarse, WIDE_SEARCH_S)]:
            tau, s, r, ok = _local_offset(plan, t, q, lo, hi, g, demean, width)
            tg = plan.trials[k].t_g_s + tau  # found only if it follows the plan, between its neighbours
            before = [plan.trials[i].t_g_s + off[i] for i in range(k) if covered[i]]
            after = [plan.trials[i].t_g_s + off[i] for i in range(k + 1, N) if covered[i]]
            if ok and r <= limit and (not before or tg > before[-1]) and (not after or tg < after[0]):
                off[k], sig[k], rms[k], covered[k] = tau, s, r, True
                break
    return Alignment(anchor, coarse, off, sig, rms, covered)


def _lattice_step(values: FloatArray) -> float:
    """The quantization step of encoder readings ``values`` (k,), or 0 when they are not on a
    lattice (continuous values, or too few distinct ones to tell)."""
    u = np.unique(values)
    if u.size < 3:
        return 0.0
    d = np.diff(u)
    step = float(d.min())
    if step <= 0:
        return 0.0
    ratio = d / step
    if np.max(np.abs(ratio - np.round(ratio))) < 1e-3 and u.size < 0.5 * values.size:
        return step
    return 0.0


def encoder_noise(plan: Plan, log: JointLog, al: Alignment) -> tuple[FloatArray, FloatArray, int]:
    """Per joint (n,): the noise σ of the measured positions at rest (from their second
    differences, pooled over the second halves of every rest and dwell), the quantization step,
    and how many second differences gave them."""
    n = plan.dof
    sums, count = np.zeros(n), 0
    for k, tr in enumerate(plan.trials):
        if not al.covered[k]:
            continue
        for a, b in ((tr.t_rest_s, tr.t_motion_s), (tr.t_e_s, tr.t_end_s)):
            lo, hi = 0.5 * (a + b) + al.offset_s[k], b + al.offset_s[k]
            sel = (log.t >= lo) & (log.t < hi)
            if sel.sum() >= 5:  # second differences: blind to the slow creep of an arm settling
                d2 = np.diff(log.q[sel], 2, axis=0)
                sums += np.sum(d2**2, axis=0)
                count += d2.shape[0]
    if count < 10:  # no rest in the log: the second differences of the whole log
        d2 = np.diff(log.q, 2, axis=0)
        sums, count = np.sum(d2**2, axis=0), d2.shape[0]
    sigma = np.sqrt(sums / count / 6.0)  # white noise: var(q[i+1] - 2 q[i] + q[i-1]) = 6 σ²
    steps = np.array([_lattice_step(log.q[:, j]) for j in range(n)])
    return sigma, steps, count


def stamp_jitter(t: FloatArray) -> float:
    """The timing noise σ (s) of stamps ``t`` (k,) meant to be periodic: the spread of each
    interval about the nearest whole number of the median interval (dropped messages do not
    count), over √2 (an interval differences two stamps)."""
    dt = np.diff(t)
    med = float(np.median(dt))
    if not med > 0:
        return 0.0
    r = dt - np.maximum(np.round(dt / med), 1.0) * med
    r = r[np.abs(r) < 0.5 * med]
    return float(np.std(r) / np.sqrt(2.0)) if r.size > 2 else 0.0


def _bracket(t: FloatArray, tg: float) -> int:
    """Index i with t[i] <= tg < t[i + 1] (or -1 when the log does not bracket tg)."""
    i = int(np.searchsorted(t, tg, side="right")) - 1
    return i if 0 <= i < t.size - 1 else -1


def measure(robot: Robot, plan: Plan, log: JointLog, al: Alignment | None = None) -> tuple[pd.DataFrame, list[str]]:
    """The measured trials table (``mode = measured``, one row per trial the log holds) and the
    notes that say which trials are missing and why.  See the module docstring."""
    al = al or align(plan, log)
    sigma_q, steps, rest_samples = encoder_noise(plan, log, al)
    sigma_j = np.sqrt(sigma_q**2 + steps**2 / 12.0)
    dt_med = float(np.median(np.diff(log.t)))
    jitter = stamp_jitter(log.t)
    rows, missing = [], []
    p_goal = robot.forward_kinematics(plan.task.q_goal).position
    J = robot.jacobian(plan.task.q_goal)[:3]
    u = plan.task.direction
    for k, tr in enumerate(plan.trials):
        if not al.covered[k]:
            missing.append(f"trial {k}: not in the log")
            continue
        tau = float(al.offset_s[k])
        tg = tr.t_g_s + tau
        i = _bracket(log.t, tg)
        if i < 0:
            missing.append(f"trial {k}: the log does not reach t_G")
            continue
        gap = float(log.t[i + 1] - log.t[i])
        if gap > MAX_GAP_FACTOR * dt_med:
            missing.append(f"trial {k}: a gap of {gap * 1e3:.3g} ms in the log at G (usual {dt_med * 1e3:.3g} ms)")
            continue
        lo, hi = max(i - 1, 0), min(i + 3, log.t.size)
        ts = log.t[lo:hi]
        qp, _, _ = plan.reference(ts - tau)
        e = log.q[lo:hi] - qp  # measured minus reference
        a = i - lo
        s = (tg - ts[a]) / gap
        e_g = (1 - s) * e[a] + s * e[a + 1]
        q_meas = plan.task.q_goal + e_g
        d = robot.forward_kinematics(q_meas).position - p_goal
        curv = np.zeros(plan.dof)
        for c in range(1, ts.size - 1):
            d1 = (e[c] - e[c - 1]) / (ts[c] - ts[c - 1])
            d2 = (e[c + 1] - e[c]) / (ts[c + 1] - ts[c])
            curv = np.maximum(curv, np.abs(2 * (d2 - d1) / (ts[c + 1] - ts[c - 1])))
        interp = curv * (tg - ts[a]) * (log.t[i + 1] - tg) / 2.0
        _, qd_g, _ = plan.reference(np.array([tr.t_g_s]))
        clock = al.sigma_s[k] if np.isfinite(al.sigma_s[k]) else 0.0
        timing = 3.0 * np.abs(qd_g[0]) * np.hypot(clock, jitter)
        w = (1 - s) ** 2 + s**2
        sigma_d = np.sqrt((J**2) @ (sigma_j**2 * w))
        bound = 3.0 * sigma_d + np.abs(J) @ (interp + timing)
        # the trial's motion: peak tracking error, and whether the arm stopped at E
        motion = (log.t >= tr.t_motion_s + tau) & (log.t <= tr.t_e_s + tau)
        peak = float(np.max(np.abs(log.q[motion] - plan.reference(log.t[motion] - tau)[0]))) if motion.any() \
            else np.nan
        dwell = (log.t >= 0.5 * (tr.t_e_s + tr.t_end_s) + tau) & (log.t <= tr.t_end_s + tau)
        q_end = plan.reference(np.array([tr.t_end_s]))[0][0]
        if dwell.sum() >= 2:
            x = log.q[dwell]
            tol = max(1e-2, 3 * float(np.max(np.abs(e_g))))
            # at rest: creeping at under 2 % of the fastest joint's cruise speed (beyond the noise)
            span = float(log.t[dwell][-1] - log.t[dwell][0])
            still = np.ptp(x, axis=0) - 10 * sigma_j - steps <= 0.02 * float(np.max(np.abs(qd_g))) * max(span, 1e-9)
            stopped = bool(np.max(np.abs(x.mean(axis=0) - q_end)) <= tol and still.all())
        else:
            stopped = False
        near = int(np.sum(np.abs(log.t - tg) <= 2.0 / plan.rate_hz))
        row = {
            "trial": k, "robot": robot.name, "mode": "measured", "controller": plan.controller.kind,
            "mass_error": np.nan, "distance_m": tr.distance_m, "width_m": tr.width_m, "t_mt_s": tr.t_mt_s,
            "rho_per_s": 1.0 / tr.t_mt_s, "speed_m_per_s": tr.distance_m / tr.t_mt_s,
            "dx_m": d[0], "dy_m": d[1], "dz_m": d[2], "d_along_m": float(along(d, u)),
            "direction_x": u[0], "direction_y": u[1], "direction_z": u[2],
            "plan_trial": k, "condition": tr.condition, "repeat": tr.repeat,
            "t_g_plan_s": tr.t_g_s, "t_g_log_s": log.origin_s + tg, "time_offset_s": log.origin_s + tau,
            "time_offset_sigma_s": al.sigma_s[k],
            "alignment": al.anchor, "alignment_rms_rad": al.rms_rad[k],
            "sigma_dx_m": sigma_d[0], "sigma_dy_m": sigma_d[1], "sigma_dz_m": sigma_d[2],
            "bound_dx_m": bound[0], "bound_dy_m": bound[1], "bound_dz_m": bound[2],
            "samples_near_g": near, "dt_at_g_s": gap, "peak_tracking_error_rad": peak, "stopped_at_e": stopped,
        }
        for j in range(plan.dof):
            row[f"e{j + 1}_rad"] = -e_g[j]  # reference minus measured, as the closed-loop table
        for mode, pred in plan.predicted.items():
            tag = "qs" if mode == "quasi-static" else "cl"
            for c, axis in enumerate("xyz"):
                row[f"predicted_{tag}_d{axis}_m"] = pred[k, c]
        rows.append(row)
    notes = []
    if not rows:
        raise LogFileError(log.source, "holds none of the plan's trials (" + "; ".join(missing[:3]) + ")")
    table = pd.DataFrame(rows)
    table.attrs.update(encoder_sigma_rad=sigma_q.tolist(), quantization_rad=steps.tolist(),
                       rest_samples=rest_samples)
    if missing:
        notes.append(f"{len(missing)} of {len(plan.trials)} trials not measured: " + "; ".join(missing[:8])
                     + ("..." if len(missing) > 8 else ""))
    return table, notes


def check_alignment(plan: Plan, log: JointLog, al: Alignment) -> None:
    """Refuse a log that does not follow the plan: residuals beyond what a controller's
    interpolation (reference) or tracking (measured motion) explains, or trials out of order."""
    limit = REFERENCE_RMS_RAD if al.anchor == "reference" else MEASURED_RMS_RAD
    ok = np.flatnonzero(al.covered)
    bad = np.flatnonzero((al.rms_rad > limit) & np.isfinite(al.rms_rad))  # the log has them, unlike the plan
    if ok.size == 0 and bad.size == 0:
        raise LogFileError(log.source, f"covers none of the plan's {len(plan.trials)} trials: a log of another "
                                       "plan, or of another run (check --plan)")
    if bad.size:
        k = int(bad[0])
        what = "recorded reference" if al.anchor == "reference" else "measured motion"
        raise LogFileError(log.source, f"does not follow the plan: at trial {k} the {what} differs from the plan by "
                                       f"{al.rms_rad[k]:.3g} rad RMS after the best clock shift (at most {limit:g}); "
                                       "a log of another plan or robot, or trials run out of order")
    tg = np.array([plan.trials[k].t_g_s for k in ok]) + al.offset_s[ok]
    back = np.flatnonzero(np.diff(tg) <= 0)
    if back.size:
        a, b = int(ok[back[0]]), int(ok[back[0] + 1])
        raise LogFileError(log.source, f"trials out of order: trial {b} ran at log time {tg[back[0] + 1]:.3f} s, "
                                       f"before trial {a} at {tg[back[0]]:.3f} s; run the plan's trials in order")
