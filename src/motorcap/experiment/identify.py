"""The model error that explains a measured experiment.

The measured error at G of trial ``i`` is the servo's own error ``o_i`` (the closed loop with
the actual robot equal to the model), plus the part the model error causes, plus what no
rigid-body model holds (friction, stiction):

    d_i ≈ o_i + Σ_p θ_p s_{p,i} + c

For a uniform mass error the model-error part is linear in δ (``ΔG = δ g``, ``Δh = δ h``),
with sensitivity ``s_i = ∂d_i/∂δ``: the closed-loop trial at ``+ε`` minus the one at ``-ε``,
over ``2ε``, at the plan's servo rate, gains and reference, so the servo's lag is in it.  With
``per_link`` each link's own mass-and-inertia scale is a parameter instead (their sum is δ).
The constant ``c`` (3,), per Cartesian axis, takes friction and stiction, which do not change
with speed once the joints move; gravity's share of δ does not change with speed either, so
with ``c`` the mass error is identified from how the error grows with speed alone (without
``c`` it is identified from all of it, assuming the model holds the friction).

Ordinary least squares over the three axes of every trial, standard errors from the residuals,
95 % intervals from Student's t.  ``explained`` is ``1 - RSS / Σ |d_i|²``: the share of the
measured error (its sum of squares) that the servo's own error and the fit account for.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray
from scipy import stats

from motorcap.capability.fit import ols
from motorcap.exceptions import TableError
from motorcap.experiment.plan import Plan
from motorcap.robots.model import Robot
from motorcap.trials.closed_loop import errors_at_goal
from motorcap.trials.servo import ServoSettings

FloatArray = NDArray[np.float64]
EPSILON = 0.01


@dataclass(frozen=True)
class Identification:
    """The fit: ``parameters`` (p,) names (``mass_error``, or ``mass_error_<link>`` per link;
    ``constant_{x,y,z}_m``), ``estimate``, ``se`` and ``ci95`` (half-width of the 95 %
    interval), each (p,); ``dof`` residual degrees of freedom; ``trials`` used; the RMS of the
    measured errors, of the servo's own part and of the residual (m); ``explained``;
    ``residuals`` per trial (``plan_trial``, ``residual_d{x,y,z}_m``, ``servo_own_d{x,y,z}_m``)."""

    parameters: tuple[str, ...]
    estimate: FloatArray
    se: FloatArray
    ci95: FloatArray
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
        if "constant_x_m" in self.parameters:
            c = [self.value(f"constant_{a}_m")[0] * 1e6 for a in "xyz"]
            parts.append(f"with a constant error of [{', '.join(f'{x:.3g}' for x in c)}] µm (friction or stiction "
                         "the model lacks)")
        return (f"{'; '.join(parts)}; the fit explains {100 * self.explained:.3g} % of the measured error "
                f"({self.trials} trials; RMS {1e6 * self.rms_residual_m:.3g} µm left of "
                f"{1e6 * self.rms_measured_m:.3g})")

    def to_json(self) -> dict[str, Any]:
        return {"parameters": {p: {"estimate": float(e), "se": float(s), "ci95": float(c)}
                               for p, e, s, c in zip(self.parameters, self.estimate, self.se, self.ci95, strict=True)},
                "dof": self.dof, "trials": self.trials, "rms_measured_m": self.rms_measured_m,
                "rms_servo_own_m": self.rms_servo_own_m, "rms_residual_m": self.rms_residual_m,
                "explained": self.explained, "sentence": self.sentence()}


def identify(robot: Robot, plan: Plan, measured: pd.DataFrame, *, per_link: bool = False, constant: bool = True,
             epsilon: float = EPSILON, source: str = "measured trials") -> Identification:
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
    settings = ServoSettings(rate_hz=plan.servo_rate_hz, substeps=plan.substeps)
    D = errors_at_goal(robot, actuals, plan.controller, plan.task, speeds, settings)  # (1 + 2p, Nc, 3)
    own = D[0][rows]  # (R, 3)
    sens = [(D[1 + 2 * k] - D[2 + 2 * k])[rows] / (2 * epsilon) for k in range(len(names))]  # each (R, 3)
    cols = [s.reshape(-1) for s in sens]
    params = list(names)
    if constant:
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
    beta, se, resid, _ = ols(X, y)
    tcrit = float(stats.t.ppf(0.975, dof))
    res = resid.reshape(-1, 3)
    total = float(np.sum(d**2))
    table = pd.DataFrame({"plan_trial": ids})
    for a, axis in enumerate("xyz"):
        table[f"servo_own_d{axis}_m"] = own[:, a]
        table[f"residual_d{axis}_m"] = res[:, a]
    return Identification(tuple(params), beta, se, tcrit * se, dof, len(ids), float(np.sqrt(np.mean(d**2))),
                          float(np.sqrt(np.mean(own**2))), float(np.sqrt(np.mean(res**2))),
                          1.0 - float(np.sum(res**2)) / total if total > 0 else float("nan"), table)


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
