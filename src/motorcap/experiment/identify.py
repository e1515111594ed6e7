"""The model error that explains a measured experiment.

The measured error at G of trial ``i`` is the servo's own error ``o_i`` (the closed loop with
the actual robot equal to the model), plus the part the model error causes:

    d_i ≈ o_i + Σ_p θ_p s_{p,i}

For a uniform mass error the model-error part is linear in δ (``ΔG = δ g``, ``Δh = δ h``),
with sensitivity ``s_i = ∂d_i/∂δ``: the closed-loop trial at ``+ε`` minus the one at ``-ε``,
over ``2ε``, at the plan's servo rate, gains and reference (the velocity from the encoder's
backward difference), so the servo's lag is in it.  With ``per_link`` each link's own
mass-and-inertia scale is a parameter instead (their sum is δ).

Real arms have friction no model holds exactly.  ``friction`` says how it enters:

* ``coulomb`` (default): one Coulomb coefficient per moving joint beyond the model's (N·m),
  its sensitivity from the closed loop too, so the transient after each joint starts moving is
  in it (a friction error is *not* quite constant across trials of different speeds);
* ``viscous``: a viscous coefficient per moving joint too (N·m·s/rad), for an arm whose damping
  the model does not hold (a viscous error grows with speed, as the servo's lag does);
* ``constant``: a constant error per Cartesian axis, the cruder reading that friction shows as
  an error that does not change with speed (as gravity's share of δ does not: with it, δ comes
  from how the error grows with speed alone);
* ``none``: the model's friction is taken as right.

Weighted least squares over the three axes of every trial.  Each equation's σ is the
measurement's (ingest's) and the servo's own error, taken as known to within its own size (it
depends on details of the arm's servo that the plan does not hold: how it interpolates the
samples, how it filters velocity); the scale comes from the residuals when they are larger.
The 95 % interval combines Student's t with a systematic part: how far the estimates move when
the servo's own error is off by half of it.  ``explained`` is ``1 - RSS / Σ |d_i|²``: the share
of the measured error (its sum of squares) that the servo's own error and the fit account for.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from motorcap.capability.fit import ols
from motorcap.exceptions import InvalidParameterError, TableError
from motorcap.experiment.plan import Plan
from motorcap.robots.model import Robot
from motorcap.statistics import t_quantile
from motorcap.trials.closed_loop import errors_at_goal
from motorcap.trials.servo import ServoSettings

FloatArray = NDArray[np.float64]
EPSILON = 0.01
FrictionModel = Literal["coulomb", "viscous", "constant", "none"]
FRICTION_MODELS: tuple[FrictionModel, ...] = ("coulomb", "viscous", "constant", "none")


@dataclass(frozen=True)
class Identification:
    """The fit: ``parameters`` (p,) names (``mass_error``, or ``mass_error_<link>`` per link;
    ``constant_{x,y,z}_m``, or ``coulomb_<joint>_nm``), ``estimate``, ``se`` (statistical),
    ``systematic`` (how far the estimate moves when the servo's own error is off by half of it)
    and ``ci95`` (the 95 % half-width, the two combined), each (p,); ``dof`` residual degrees of
    freedom; ``trials`` used; the RMS of the measured errors, of the servo's own part and of the
    residual (m); ``explained``;
    ``residuals`` per trial (``plan_trial``, ``residual_d{x,y,z}_m``, ``servo_own_d{x,y,z}_m``)."""

    parameters: tuple[str, ...]
    estimate: FloatArray
    se: FloatArray
    ci95: FloatArray
    systematic: FloatArray
    dof: int
    trials: int
    rms_measured_m: float
    rms_servo_own_m: float
    rms_residual_m: float
    explained: float
    residuals: pd.DataFrame

    def value(self, name: str) -> tuple[float, float]:
        """A parameter's estimate and 95 % half-width."""
        k = self.parameters.index(name)
        return float(self.estimate[k]), float(self.ci95[k])

    def sentence(self) -> str:
        """What the fit says, in words."""
        parts = []
        if "mass_error" in self.parameters:
            v, h = self.value("mass_error")
            parts.append(f"the arm behaves as if its model's masses were off by {100 * v:+.3g} % ± {100 * h:.2g} % "
                         "(95 %)")
        else:
            links = [(p[len("mass_error_"):], *self.value(p)) for p in self.parameters if p.startswith("mass_error_")]
            parts.append("its links' masses as if off by " + ", ".join(f"{n} {100 * v:+.3g} % ± {100 * h:.2g} %"
                                                                         for n, v, h in links))
        units = {"nm": "N·m", "n": "N", "nms": "N·m·s/rad", "ns": "N·s/m"}
        for kind, words in (("coulomb", "Coulomb friction"), ("viscous", "viscous friction")):
            found = [p for p in self.parameters if p.startswith(f"{kind}_")]
            if found:
                parts.append(f"with {words} beyond the model's of " + ", ".join(
                    f"{self.value(p)[0]:.3g} ± {self.value(p)[1]:.2g} {units[p.rsplit('_', 1)[1]]} on "
                    f"{p[len(kind) + 1:].rsplit('_', 1)[0]}" for p in found))
        if "constant_x_m" in self.parameters:
            c = [self.value(f"constant_{a}_m")[0] * 1e6 for a in "xyz"]
            parts.append(f"with a constant error of [{', '.join(f'{x:.3g}' for x in c)}] µm (friction or stiction "
                         "the model lacks)")
        return (f"{'; '.join(parts)}; the fit explains {100 * self.explained:.3g} % of the measured error "
                f"({self.trials} trials; RMS {1e6 * self.rms_residual_m:.3g} µm left of "
                f"{1e6 * self.rms_measured_m:.3g})")

    def to_json(self) -> dict[str, Any]:
        return {"parameters": {p: {"estimate": float(e), "se": float(s), "systematic": float(y), "ci95": float(c)}
                               for p, e, s, y, c in zip(self.parameters, self.estimate, self.se, self.systematic,
                                                        self.ci95, strict=True)},
                "dof": self.dof, "trials": self.trials, "rms_measured_m": self.rms_measured_m,
                "rms_servo_own_m": self.rms_servo_own_m, "rms_residual_m": self.rms_residual_m,
                "explained": self.explained, "sentence": self.sentence()}


def identify(robot: Robot, plan: Plan, measured: pd.DataFrame, *, per_link: bool = False,
             friction: FrictionModel = "coulomb", epsilon: float = EPSILON,
             source: str = "measured trials") -> Identification:
    """Fit the model error to ``measured`` (the table :func:`motorcap.experiment.ingest.measure`
    writes: ``plan_trial``, ``dx_m, dy_m, dz_m``) for the arm of ``plan`` (see the module
    docstring)."""
    for c in ("plan_trial", "dx_m", "dy_m", "dz_m"):
        if c not in measured.columns:
            raise TableError(source, f"missing column {c}; give the table `motorcap experiment ingest` wrote")
    ids = pd.to_numeric(measured["plan_trial"], errors="coerce").to_numpy()
    if np.any(~np.isfinite(ids)) or np.any(ids < 0) or np.any(ids >= len(plan.trials)) or np.any(ids % 1):
        raise TableError(source, f"column plan_trial must hold trial numbers of the plan (0 to {len(plan.trials) - 1})")
    ids = ids.astype(int)
    d = measured[["dx_m", "dy_m", "dz_m"]].to_numpy(dtype=float)
    if not np.all(np.isfinite(d)):
        raise TableError(source, "the errors dx_m, dy_m, dz_m must be finite numbers")
    conditions = sorted({plan.trials[i].condition for i in ids})
    first = {plan.trials[i].condition: i for i in reversed(range(len(plan.trials)))}
    speeds = plan.speeds().iloc[[first[c] for c in conditions]].reset_index(drop=True)
    col = {c: k for k, c in enumerate(conditions)}
    rows = np.array([col[plan.trials[i].condition] for i in ids])
    names, actuals = _actual_robots(robot, per_link, epsilon)
    n_mass = len(names)
    if friction not in FRICTION_MODELS:
        raise InvalidParameterError("friction model", friction, f"must be one of {', '.join(FRICTION_MODELS)}")
    if friction in ("coulomb", "viscous"):
        more, friction_robots, steps = _friction_robots(robot, plan, viscous=friction == "viscous")
        names += more
        actuals += friction_robots
    # one RK4 step: what motorcap chose for the plan, or it chose the Rosenbrock method (a stiff plant)
    settings = ServoSettings(rate_hz=plan.servo_rate_hz, substeps=plan.substeps if plan.substeps > 1 else None,
                             encoder_velocity=True)
    D = errors_at_goal(robot, actuals, plan.controller, plan.task, speeds, settings)  # (1 + 2p, Nc, 3)
    own = D[0][rows]  # (R, 3)
    sens = [(D[1 + 2 * k] - D[2 + 2 * k])[rows] / (2 * epsilon) for k in range(n_mass)]  # each (R, 3)
    if friction in ("coulomb", "viscous"):  # one-sided: the response is linear in a friction torque of fixed sign
        base = 1 + 2 * n_mass
        sens += [(D[base + k] - D[0])[rows] / steps[k] for k in range(len(names) - n_mass)]
    cols = [s.reshape(-1) for s in sens]
    params = list(names)
    if friction == "constant":
        for a, axis in enumerate("xyz"):
            cols.append(np.tile(np.eye(3)[a], len(ids)))
            params.append(f"constant_{axis}_m")
    X = np.stack(cols, axis=-1)
    y = (d - own).reshape(-1)
    dof = X.shape[0] - X.shape[1]
    if dof < 1:
        raise TableError(source, f"{len(ids)} trials give {X.shape[0]} equations for {X.shape[1]} parameters; "
                                 "measure more trials (or fit fewer parameters)")
    if np.linalg.matrix_rank(X / np.maximum(np.abs(X).max(axis=0), 1e-300)) < X.shape[1]:
        raise TableError(source, "the trials cannot tell the parameters apart (their sensitivities are "
                                 "collinear); measure more speeds or distances, or drop --per-link")
    # each equation's uncertainty: the measurement's (ingest's σ) and the servo's own error,
    # known to within its own size (it depends on details of the arm's servo the plan does not
    # hold: its interpolation of the samples, its velocity filter)
    meas = measured[[f"sigma_d{a}_m" for a in "xyz"]].to_numpy(dtype=float) if all(
        f"sigma_d{a}_m" in measured.columns for a in "xyz") else np.zeros_like(d)
    sigma = np.sqrt(np.nan_to_num(meas) ** 2 + own**2).reshape(-1)
    sigma = np.maximum(sigma, max(1e-3 * float(np.median(sigma)), 1e-12))
    beta, se, _, _ = ols(X / sigma[:, None], y / sigma)
    resid = y - X @ beta
    chi2 = float(np.sum((resid / sigma) ** 2)) / dof
    se = se * np.sqrt(max(1.0, chi2) / chi2) if chi2 > 0 else se  # σ from the data, never below the stated
    tcrit = t_quantile(0.975, dof)
    # systematic: how far the estimates move when the servo's own error is half or 1.5 times the model's
    own_flat = own.reshape(-1)
    lo, *_ = ols(X / sigma[:, None], (y + 0.5 * own_flat) / sigma)
    hi, *_ = ols(X / sigma[:, None], (y - 0.5 * own_flat) / sigma)
    systematic = 0.5 * np.abs(hi - lo)
    ci95 = np.sqrt((tcrit * se) ** 2 + systematic**2)
    res = resid.reshape(-1, 3)
    total = float(np.sum(d**2))
    table = pd.DataFrame({"plan_trial": ids})
    for a, axis in enumerate("xyz"):
        table[f"servo_own_d{axis}_m"] = own[:, a]
        table[f"residual_d{axis}_m"] = res[:, a]
    return Identification(tuple(params), beta, se, ci95, systematic, dof, len(ids), float(np.sqrt(np.mean(d**2))),
                          float(np.sqrt(np.mean(own**2))), float(np.sqrt(np.mean(res**2))),
                          1.0 - float(np.sum(res**2)) / total if total > 0 else float("nan"), table)


def _friction_robots(robot: Robot, plan: Plan, viscous: bool) -> tuple[list[str], list[Robot], list[float]]:
    """For each joint that moves in the trials: the parameters' names (``coulomb_<joint>_nm``, or
    ``_n`` for a prismatic joint; with ``viscous`` also ``viscous_<joint>_nms`` / ``_ns``), the
    robot with that friction raised by a small step (the torque of 1e-4 rad or m of servo error;
    for viscous friction, that at the joint's fastest cruise speed), the steps."""
    moving = np.flatnonzero(np.any(plan.task.theta_diff != 0, axis=0))
    fastest = np.max(np.abs(plan.task.theta_diff), axis=0) / min(tr.t_mt_s for tr in plan.trials)
    names, robots, steps = [], [], []
    for j in moving:
        k = next(i for i, jt in enumerate(robot.joints) if jt.name == robot.joint_names[j])
        revolute = robot.actuated[j].kind == "revolute"
        step = float(plan.controller.kp[j]) * 1e-4
        kinds = [("coulomb", step)] + ([("viscous", step / max(float(fastest[j]), 1e-9))] if viscous else [])
        for kind, size in kinds:
            joints = list(robot.joints)
            jt = joints[k]
            joints[k] = (dataclasses.replace(jt, coulomb_pos=jt.coulomb_pos + size, coulomb_neg=jt.coulomb_neg - size)
                         if kind == "coulomb" else dataclasses.replace(jt, viscous=jt.viscous + size))
            unit = ("nm" if revolute else "n") + ("s" if kind == "viscous" else "")
            names.append(f"{kind}_{robot.joint_names[j]}_{unit}")
            robots.append(robot.replace(joints=tuple(joints)))
            steps.append(size)
    return names, robots, steps


def _actual_robots(robot: Robot, per_link: bool, epsilon: float) -> tuple[list[str], list[Robot]]:
    """The parameters' names and the robots the closed loop runs: the model itself first, then
    for each parameter the robot at ``+ε`` and at ``-ε``."""
    actuals = [robot.with_mass_error(0.0)]
    if not per_link:
        return ["mass_error"], [*actuals, robot.with_mass_error(epsilon), robot.with_mass_error(-epsilon)]
    names = []
    for k, link in enumerate(robot.links):
        if link.mass <= 0:
            continue
        e = np.zeros(len(robot.links))
        e[k] = epsilon
        names.append(f"mass_error_{link.name}")
        actuals += [robot.with_link_mass_scale(e), robot.with_link_mass_scale(-e)]
    return names, actuals
