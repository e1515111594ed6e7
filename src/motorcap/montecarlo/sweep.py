"""Monte-Carlo sweeps of model errors: the distribution of pI_p and of feasibility.

Each sample draws per-link mass errors, per-joint friction errors and (for DH robots) DH errors
from normal distributions, from its own random stream (``SeedSequence(seed, spawn_key=(sample,))``),
so a seed gives the same samples however the work is chunked or spread over workers.  Mass and
friction errors enter Eq. 3 linearly, so without DH errors a whole chunk is one matrix product
(:func:`_linear_samples`); DH errors change the kinematics and take a robot per sample.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from motorcap.constraint.conditioning import regular_condition
from motorcap.constraint.error import pseudo_index
from motorcap.control.controller import controller_with_gains
from motorcap.distributed.chunks import ChunkStore
from motorcap.dynamics.rigid_body import coulomb_torques
from motorcap.exceptions import (
    InvalidParameterError,
    ResourceLimitError,
)
from motorcap.geometry import along
from motorcap.labelled import Labelled
from motorcap.robots import loaded_robot
from motorcap.robots.errors import with_dh_error, with_friction_error, with_link_mass_scale
from motorcap.robots.model import Link, Robot
from motorcap.statistics import normal_quantile
from motorcap.task import reaching_task

MAX_SAMPLES = 10_000_000


@dataclass(frozen=True)
class SweepSpec:
    """A Monte-Carlo sweep of model errors given as normal distributions (standard
    deviations; 0 = exact): per-link relative mass-and-inertia error ``mass_sd``,
    relative friction error ``friction_sd``, DH length and angle errors ``dh_sd_m``,
    ``dh_sd_rad``; at the reaching task of ``target`` with ``distances_m``, and human
    conditions (``conditions``: (D m, W m, MT s) rows) for the feasibility probability."""

    robot: str
    target: tuple[float, ...]
    distances_m: tuple[float, ...]
    conditions: tuple[tuple[float, float, float], ...]
    samples: int
    seed: int = 0
    end_effector: str | None = None
    mass_sd: float = 0.01
    friction_sd: float = 0.0
    dh_sd_m: float = 0.0
    dh_sd_rad: float = 0.0
    controller: str = "pd-feedforward"
    direction: tuple[float, float, float] = (1.0, 0.0, 0.0)
    chunk_size: int = 2000  # samples are one product each (no DH errors): chunks can be large
    kp: tuple[float, ...] | None = None  # per-joint gains (default: the ωn = 30 rad/s rule at the target)
    kv: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        for name in ("mass_sd", "friction_sd", "dh_sd_m", "dh_sd_rad"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise InvalidParameterError(name, v, "a standard deviation must be finite and >= 0")
        if self.samples < 1:
            raise InvalidParameterError("samples", self.samples, "must be >= 1")
        if self.samples > MAX_SAMPLES:
            raise ResourceLimitError("the sweep", f"{self.samples:,} samples", f"{MAX_SAMPLES:,}",
                                     "lower --samples")
        if self.seed < 0 or self.seed >= 2**63:
            raise InvalidParameterError("seed", self.seed, "must be a whole number in [0, 2**63)")
        if not (self.mass_sd or self.friction_sd or self.dh_sd_m or self.dh_sd_rad):
            raise InvalidParameterError("model error SDs", 0, "all are 0: every sample would be the model "
                                        "itself (pI_p infinite); give --mass-sd, --friction-sd or a DH SD")
        if self.chunk_size < 1:
            raise InvalidParameterError("chunk size", self.chunk_size, "must be >= 1")

    @property
    def chunks(self) -> int:
        return math.ceil(self.samples / self.chunk_size)


def compute_sweep_chunk(spec: SweepSpec, chunk: int) -> dict[str, np.ndarray]:
    """pI_p and intercept along ``u`` per sample and distance, and per-condition feasibility.

    Mass and friction errors enter Eq. 3 linearly (the torques are linear in each link's
    inertial parameters and each joint's friction), so without DH errors every sample of the
    chunk is one matrix product over per-link and per-joint contributions computed once
    (:func:`_linear_samples`); DH errors change the kinematics and take a robot per sample.
    """
    model = loaded_robot(spec.robot, spec.end_effector)
    count = min(spec.chunk_size, spec.samples - chunk * spec.chunk_size)
    task = reaching_task(model, np.asarray(spec.target), np.asarray(spec.distances_m), np.asarray(spec.direction))
    ctrl = controller_with_gains(model, task.q_goal, spec.controller, spec.kp, spec.kv)  # type: ignore[arg-type]
    if (spec.dh_sd_m or spec.dh_sd_rad) and model.dh is None:
        raise InvalidParameterError("DH error SD", (spec.dh_sd_m, spec.dh_sd_rad),
                                    f"{model.name} is not a DH-table robot; DH errors need a DH .toml robot")
    draws = [_draw(spec, model, chunk * spec.chunk_size + s) for s in range(count)]
    if spec.dh_sd_m or spec.dh_sd_rad:
        a, c = _robot_per_sample(model, task, ctrl, draws)
    else:
        a, c = _linear_samples(model, task, ctrl, draws)
    with np.errstate(divide="ignore"):
        pip = np.where(c != 0, 1 / np.abs(np.where(c != 0, c, 1.0)), np.inf)
    cond = np.asarray(spec.conditions, dtype=np.float64).reshape(-1, 3)
    feasible = np.zeros((count, cond.shape[0]), dtype=bool)
    for j, (D, W, MT) in enumerate(cond):
        m = np.flatnonzero(np.isclose(task.distances_m, D))
        if m.size:
            feasible[:, j] = np.abs(a[:, m[0]] + c[:, m[0]] / MT**2) <= W
    return {"pIp_along_per_m_s2": pip, "intercept_along_m": a, "quadratic_along_m_s2": c, "feasible": feasible}


def _draw(spec: SweepSpec, model: Robot, sample: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
    """Sample ``sample``'s model errors from its own stream (the same numbers however chunked):
    per-link mass scale, viscous and Coulomb friction factors per joint, DH errors (4, n) or None."""
    rng = np.random.default_rng(np.random.SeedSequence(spec.seed, spawn_key=(sample,)))
    mass = np.maximum(rng.normal(0.0, spec.mass_sd, len(model.links)), -0.99)
    fv, fc = rng.normal(0.0, spec.friction_sd, (2, len(model.joints)))
    dh = None
    if spec.dh_sd_m or spec.dh_sd_rad:
        dh = rng.normal(0.0, 1.0, (4, model.dof)) * np.array([[spec.dh_sd_m], [spec.dh_sd_m], [spec.dh_sd_rad],
                                                             [spec.dh_sd_rad]])
    return mass, np.maximum(fv, -0.99), np.maximum(fc, -0.99), dh


def _robot_per_sample(model: Robot, task: Any, ctrl: Any, draws: list[Any]) -> tuple[np.ndarray, np.ndarray]:
    """Intercepts and quadratic coefficients along u, (S, k), with an actual robot per sample."""
    k, n = task.distances_m.size, model.dof
    a, c = np.empty((len(draws), k)), np.empty((len(draws), k))
    for s, (mass, fv, fc, dh) in enumerate(draws):
        actual = with_friction_error(with_link_mass_scale(model, mass), fv, fc)
        if dh is not None:
            actual = with_dh_error(actual, d=dh[0], a=dh[1], alpha=dh[2], theta=dh[3])
        pi = pseudo_index(model, actual, ctrl, np.broadcast_to(task.q_goal, (k, n)), task.theta_diff)
        a[s], c[s] = along(pi.intercept, task.direction), along(pi.quadratic, task.direction)
    return a, c


def _linear_samples(model: Robot, task: Any, ctrl: Any, draws: list[Any]) -> tuple[np.ndarray, np.ndarray]:
    """Intercepts and quadratic coefficients along u, (S, k), of Eq. 3 for mass and friction
    errors as one product: ``Δτ = Σ_i δ_i τ_i`` over each link's own torques (gravity, velocity
    products) and each joint's own Coulomb friction, mapped by ``−uᵀ J K``."""
    q, theta = task.q_goal, task.theta_diff
    k = theta.shape[0]
    regular_condition(model, q)  # the check pseudo_index makes (the kinematics are the model's)
    row = -(task.direction @ model.jacobian(q)[:3] @ ctrl.compliance(model, q))  # (n,): Δτ -> d along u
    g_links, h_links = [], []
    for i in range(len(model.links)):
        alone = model.replace(links=tuple(lk if j == i else Link(lk.name, 0.0, np.zeros(3), np.zeros((3, 3)))
                                          for j, lk in enumerate(model.links)))
        g_links.append(alone.gravity_torques(q) @ row)
        h_links.append(alone.velocity_product_torques(np.broadcast_to(q, theta.shape), theta) @ row)
    coul = []
    for j in range(len(model.joints)):
        one = model.replace(joints=tuple(jt if m == j else dataclasses.replace(jt, coulomb_pos=0.0, coulomb_neg=0.0)
                                         for m, jt in enumerate(model.joints)))
        coul.append(coulomb_torques(one, theta) @ row)  # (k,)
    mass = np.array([d[0] for d in draws]).reshape(len(draws), -1)
    fc = np.array([d[2] for d in draws]).reshape(len(draws), -1)
    a = (mass @ np.array(g_links))[:, None] + fc @ np.array(coul).reshape(-1, k)
    c = mass @ np.array(h_links).reshape(-1, k)
    return a, c


def summarize_sweep(spec: SweepSpec, store: ChunkStore) -> tuple[Labelled, dict[str, Any]]:
    """The samples (over ``sample`` and ``distance_m`` or ``condition``) and a summary with 95 %
    intervals: percentiles of pI_p and the intercept per distance, Wilson intervals of each
    feasibility probability."""

    parts = [store.load(i) for i in range(spec.chunks)]
    data = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    variables = {name: (("sample", "distance_m"), data[name])
                 for name in ("pIp_along_per_m_s2", "intercept_along_m", "quadratic_along_m_s2")}
    variables["feasible"] = (("sample", "condition"), data["feasible"])
    ds = Labelled({"sample": np.arange(spec.samples), "distance_m": np.array(spec.distances_m, dtype=np.float64),
                   "condition": np.arange(len(spec.conditions))}, variables,
                  {"spec": json.dumps(dataclasses.asdict(spec), default=list)})
    summary: dict[str, Any] = {"samples": spec.samples, "seed": spec.seed, "distances_m": list(spec.distances_m),
                               "per_distance": []}
    for j, D in enumerate(spec.distances_m):
        row: dict[str, Any] = {"distance_m": D}
        for name in ("pIp_along_per_m_s2", "intercept_along_m"):
            x = data[name][:, j]
            with np.errstate(invalid="ignore"):  # infinite pI_p (no velocity-product error) has no spread
                lo, med, hi = np.percentile(x, [2.5, 50, 97.5])
                sd = float(np.std(x, ddof=1)) if x.size > 1 else 0.0
            sem = sd / np.sqrt(x.size) if x.size > 1 else float("nan")
            mean = float(np.mean(x))
            row[name] = {"mean": mean, "sd": sd, "p2_5": float(lo), "median": float(med), "p97_5": float(hi),
                         "mean_ci95": [mean - 1.96 * sem, mean + 1.96 * sem]}
        summary["per_distance"].append(row)
    z = float(normal_quantile(0.975))

    def wilson(k: int, n: int) -> list[float]:
        p = k / n
        centre = (p + z * z / (2 * n)) / (1 + z * z / n)
        half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
        return [centre - half, centre + half]

    f = data["feasible"]
    summary["feasibility"] = [{"distance_m": c[0], "width_m": c[1], "mt_s": c[2],
                               "probability": float(f[:, j].mean()), "ci95": wilson(int(f[:, j].sum()), f.shape[0])}
                              for j, c in enumerate(spec.conditions)]
    if f.shape[1]:
        allf = f.all(axis=1)
        summary["all_conditions_feasible"] = {"probability": float(allf.mean()),
                                              "ci95": wilson(int(allf.sum()), allf.size)}
    return ds, summary
