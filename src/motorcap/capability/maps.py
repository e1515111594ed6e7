"""Capability maps: pI_p, the intercept and the feasibility margin over a grid of configurations.

At each configuration (a joint grid, or Cartesian targets solved by inverse kinematics;
unreachable points are kept and marked) the controller of the base configuration (fixed gains)
meets the actual robot; the reference joint velocity moves the end-effector a distance D
(``distance_m``) along ``u`` in ``T_mt = 1/ρ`` (``qd0 = D J⁺ u``).  Then ``d = a' + c ρ²`` along
``u``: ``pIp = 1/|c|`` in 1/(m·s²), ``a'`` in m, as in the trials (docs/method.md §12).  The
feasibility margin against a task (D, W, MT) is ``W - |a' + c/MT²|`` (m).

A map is computed in chunks of points (:mod:`motorcap.distributed.chunks`), each a pure function
of the picklable :class:`MapSpec` and its index; :func:`assemble_map` joins them into
:class:`~motorcap.labelled.Labelled` arrays.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from motorcap.constraint.conditioning import SINGULAR_CONDITION, position_jacobian, pseudo_inverse
from motorcap.constraint.error import pseudo_index
from motorcap.control.controller import controller_with_gains
from motorcap.distributed.chunks import ChunkStore
from motorcap.dynamics.kinematics import solve_ik
from motorcap.exceptions import (
    InvalidParameterError,
    ResourceLimitError,
)
from motorcap.geometry import along, unit_direction
from motorcap.labelled import Labelled
from motorcap.robots import loaded_robot
from motorcap.robots.model import Robot
from motorcap.units import INCH

MAP_VARIABLES = ("reachable", "singular", "condition_number", "pIp_x_per_m_s2", "pIp_y_per_m_s2", "pIp_z_per_m_s2",
                 "pIp_along_per_m_s2", "intercept_x_m", "intercept_y_m", "intercept_z_m", "intercept_along_m",
                 "c_along_m_s2", "margin_m")


MAP_DISTANCE_M = 2 * INCH  # the straight move of a map point when no --task gives its distance


MAX_MAP_POINTS = 20_000_000  # about 4 GiB of map variables


# --- specs ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class GridAxis:
    """One axis of a grid: a joint name (rad) or ``x``, ``y``, ``z`` (m), ``count`` points."""

    name: str
    start: float
    stop: float
    count: int

    def values(self) -> np.ndarray:
        return np.linspace(self.start, self.stop, self.count)


@dataclass(frozen=True)
class MapSpec:
    """A capability map: robot (name or absolute path), grid, errors, task, chunking."""

    robot: str
    axes: tuple[GridAxis, ...]
    base_q: tuple[float, ...]
    cartesian: bool = False
    end_effector: str | None = None
    mass_error: float = -0.01
    controller: str = "pd-feedforward"
    direction: tuple[float, float, float] = (1.0, 0.0, 0.0)
    task: tuple[float, float, float] | None = None  # distance m, width m, movement time s
    chunk_size: int = 10_000
    kp: tuple[float, ...] | None = None  # per-joint gains (default: the ωn = 30 rad/s rule at base_q)
    kv: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if not self.axes:
            raise InvalidParameterError("grid", self.axes, "needs at least one axis")
        for ax in self.axes:
            if ax.count < 1:
                raise InvalidParameterError(f"grid axis {ax.name}", ax.count, "needs at least one point")
            if not (math.isfinite(ax.start) and math.isfinite(ax.stop)):
                raise InvalidParameterError(f"grid axis {ax.name}", (ax.start, ax.stop), "must be finite")
        if self.chunk_size < 1:
            raise InvalidParameterError("chunk size", self.chunk_size, "must be >= 1")
        if self.points > MAX_MAP_POINTS:
            raise ResourceLimitError("the map grid", f"{self.points:,} points (about {self.points * 200 / 2**30:.3g} "
                                     "GiB of results)", f"{MAX_MAP_POINTS:,} points", "use fewer points per axis")
        if self.task is not None and not all(math.isfinite(v) and v > 0 for v in self.task):
            raise InvalidParameterError("task", self.task, "distance, width and movement time must be > 0")

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(ax.count for ax in self.axes)

    @property
    def points(self) -> int:
        return math.prod(self.shape)

    @property
    def chunks(self) -> int:
        return math.ceil(self.points / self.chunk_size)


def map_points(spec: MapSpec, robot: Robot, index: np.ndarray) -> np.ndarray:
    """Grid coordinates (len(index), len(axes)) of the flat point indices."""
    grids = np.unravel_index(index, spec.shape)
    return np.stack([ax.values()[g] for ax, g in zip(spec.axes, grids, strict=True)], axis=-1)


def compute_map_chunk(spec: MapSpec, chunk: int) -> dict[str, np.ndarray]:
    """The map's variables (:data:`MAP_VARIABLES`) and ``q`` for one chunk of points."""
    model = loaded_robot(spec.robot, spec.end_effector)
    index = np.arange(chunk * spec.chunk_size, min((chunk + 1) * spec.chunk_size, spec.points))
    coords = map_points(spec, model, index)
    base = np.asarray(spec.base_q, dtype=np.float64)
    if spec.cartesian:
        pose = model.forward_kinematics(base)
        target = np.broadcast_to(pose.position, (index.size, 3)).copy()
        for j, ax in enumerate(spec.axes):
            target[:, "xyz".index(ax.name)] = coords[:, j]
        res = solve_ik(model, target, np.broadcast_to(pose.rotation, (index.size, 3, 3)) if model.dof >= 6 else None,
                       q0=base, tol_m=1e-9, tol_rad=1e-8)
        q, reachable = res.q, res.converged
    else:
        q = np.broadcast_to(base, (index.size, model.dof)).copy()
        for j, ax in enumerate(spec.axes):
            q[:, model.joint_names.index(ax.name)] = coords[:, j]
        reachable = np.all((q >= model.lower_limits) & (q <= model.upper_limits), axis=-1)
    actual = model.with_mass_error(spec.mass_error)
    ctrl = controller_with_gains(model, base, spec.controller, spec.kp, spec.kv)  # type: ignore[arg-type]
    u = unit_direction(np.asarray(spec.direction))
    J = position_jacobian(actual, q)  # the model's too: a mass error leaves the kinematics alone
    # joint velocity of a straight move of D along u in T_mt = 1/ρ: ρ D u, so ρ = 1/T_mt as in the trials
    J_plus, singular_values = pseudo_inverse(J)
    qd0 = map_distance(spec) * np.einsum("bji,i->bj", J_plus, u)
    pi = pseudo_index(model, actual, ctrl, q, qd0, allow_singular=True, jacobian=J, singular_values=singular_values)
    out = {"q": q, "reachable": reachable, "condition_number": pi.condition_number,
           "singular": ~(pi.condition_number <= SINGULAR_CONDITION)}
    for i, a in enumerate("xyz"):
        out[f"pIp_{a}_per_m_s2"] = pi.pIp[:, i]
        out[f"intercept_{a}_m"] = pi.intercept[:, i]
    c = along(pi.quadratic, u)
    a0 = along(pi.intercept, u)
    out["c_along_m_s2"] = c
    with np.errstate(divide="ignore"):
        out["pIp_along_per_m_s2"] = np.where(c != 0, 1 / np.abs(np.where(c != 0, c, 1.0)), np.inf)
    out["intercept_along_m"] = a0
    if spec.task is not None:
        _, W, MT = spec.task
        out["margin_m"] = W - np.abs(a0 + c / MT**2)
    else:
        out["margin_m"] = np.full(index.size, np.nan)
    for name in MAP_VARIABLES:
        if out[name].dtype.kind == "f":
            out[name] = np.where(reachable, out[name], np.nan)
    return out


# --- assembling results -------------------------------------------------------------------------
def assemble_map(spec: MapSpec, store: ChunkStore) -> Labelled:
    """The map over the grid axes: :data:`MAP_VARIABLES` (each the grid's shape) and ``q_rad``
    (grid, n), with the spec and the definitions as attributes."""
    parts = [store.load(i) for i in range(spec.chunks)]
    data = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    dims = tuple(ax.name for ax in spec.axes)
    variables = {name: (dims, data[name].reshape(spec.shape)) for name in MAP_VARIABLES}
    variables["q_rad"] = ((*dims, "joint"), data["q"].reshape(*spec.shape, -1))
    attrs = {"title": "motorcap capability map", "spec": json.dumps(dataclasses.asdict(spec), default=list),
             "distance_m": map_distance(spec),
             "pIp_definition": "d = a' + c rho^2 along u for a straight move of distance_m along u in "
                               "T_mt = 1/rho (s); pIp = 1/|c| in 1/(m s^2), as in the trials",
             "margin_definition": "W - |a' + c (D/MT)^2| (m); > 0 feasible (paper's convention)"}
    units = {ax.name: {"units": "m" if spec.cartesian else "rad"} for ax in spec.axes}
    return Labelled({ax.name: ax.values() for ax in spec.axes}, variables, attrs, units)


def map_summary(spec: MapSpec, grid: Labelled) -> dict[str, Any]:
    """Counts and the range of pI_p of an assembled map (what ``motorcap map`` reports)."""
    pip = grid["pIp_along_per_m_s2"]
    out: dict[str, Any] = {"points": spec.points, "chunks": spec.chunks,
                           "reachable_points": int(grid["reachable"].astype(bool).sum()),
                           "singular_points": int(grid["singular"].sum()),
                           "pIp_along_per_m_s2": {"min": float(np.nanmin(pip)), "median": float(np.nanmedian(pip)),
                                                  "max": float(np.nanmax(pip))},
                           "distance_m": float(grid.attrs["distance_m"])}
    if spec.task is not None:
        out["feasible_points"] = int(np.nansum(grid["margin_m"] > 0))
    return out


def map_distance(spec: MapSpec) -> float:
    """The distance (m) of a map point's move: the task's, else :data:`MAP_DISTANCE_M`."""
    return float(spec.task[0]) if spec.task is not None else MAP_DISTANCE_M


def map_table(grid: Labelled) -> Any:
    """One row per grid point: coordinates and every map variable (a ``pandas.DataFrame``)."""
    import pandas as pd  # 0.2 s to import: only when a table is asked for (``--csv``)

    axes = list(grid.coords)
    mesh = np.meshgrid(*(grid.coords[a] for a in axes), indexing="ij")
    columns = {a: m.ravel() for a, m in zip(axes, mesh, strict=True)}
    columns |= {name: grid[name].ravel() for name in MAP_VARIABLES}
    return pd.DataFrame(columns)


def parse_axes(text: str, cartesian: bool, robot: Robot) -> tuple[GridAxis, ...]:
    """``j2=-0.5:1.5:41,j3=-3:-1:41`` (joint, rad) or ``x=0.3:0.7:21,z=0.8:1.4:21`` (m)."""
    axes: list[GridAxis] = []
    for part in text.split(","):
        name, _, rng = part.partition("=")
        bits = rng.split(":")
        if len(bits) != 3:
            raise InvalidParameterError("grid", part, "expected NAME=START:STOP:COUNT, e.g. j2=-0.5:1.5:41")
        try:
            start, stop, count = float(bits[0]), float(bits[1]), float(bits[2])
        except ValueError:
            raise InvalidParameterError("grid", part, "START, STOP and COUNT must be numbers") from None
        if not (math.isfinite(count) and math.isfinite(start) and math.isfinite(stop)):
            raise InvalidParameterError("grid", part, "START, STOP and COUNT must be finite")
        if count != int(count) or count < 1:
            raise InvalidParameterError("grid", part, "COUNT must be a whole number >= 1 (zero points is empty)")
        valid: Sequence[str] = ("x", "y", "z") if cartesian else robot.joint_names
        if name not in valid:
            raise InvalidParameterError("grid axis", name, f"must be one of {', '.join(valid)}")
        if any(a.name == name for a in axes):
            raise InvalidParameterError("grid axis", name, "is given twice; give each axis once")
        if not cartesian:
            j = robot.joint_names.index(name)
            lo, hi = float(robot.lower_limits[j]), float(robot.upper_limits[j])
            if max(start, stop) < lo or min(start, stop) > hi:
                raise InvalidParameterError(f"grid axis {name}", [start, stop], f"every point is outside the joint's "
                                            f"limits [{lo:.6g}, {hi:.6g}] rad; give a range inside them")
        axes.append(GridAxis(name, start, stop, int(count)))
    return tuple(axes)
