"""Capability maps over the workspace and Monte-Carlo uncertainty sweeps, in chunks.

Work is split into chunks that are pure functions of a picklable spec and a chunk
index, so a chunk computes the same bits in-process, on a local Dask cluster or on a
remote one.  Each finished chunk is saved atomically (``.npz``) next to a manifest of
the spec; a run that is interrupted and started again with the same spec computes only
the missing chunks.  Random numbers come from ``SeedSequence(seed, spawn_key=(chunk,))``,
so a seed gives the same samples however the work is split among workers.

**Maps.** At each configuration (a joint grid, or Cartesian targets solved by inverse
kinematics; unreachable points are kept and marked) the controller of the base
configuration (fixed gains) meets the actual robot; the reference joint velocity is the
one that moves the end-effector at 1 m/s along ``u`` (``qd0 = J⁺ u``).  Then
``d = a' + c v²`` with v the Cartesian speed (m/s): ``pIp = 1/|c|`` in m/s², ``a'`` in m.
The feasibility margin against a task (D, W, MT) is ``W - |a' + c (D/MT)²|`` (m).
"""

from __future__ import annotations

import contextlib
import dataclasses
import errno
import hashlib
import json
import math
import os
import shutil
import zipfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from motorcap._io import atomic_write_bytes, atomic_write_text, check_output_folder, mark_folder
from motorcap.capability.constraint import (
    SINGULAR_CONDITION,
    along,
    position_jacobian,
    pseudo_index,
    regular_condition,
    unit_direction,
)
from motorcap.control import controller_with_gains
from motorcap.dynamics.rigid_body import coulomb_torques
from motorcap.exceptions import (
    InvalidParameterError,
    MotorcapError,
    OutputExistsError,
    OutputPathError,
    ResourceLimitError,
)
from motorcap.robots import load_robot
from motorcap.robots.model import Link, Robot
from motorcap.units import INCH

MAP_VARIABLES = ("reachable", "singular", "condition_number", "pIp_x_per_m_s2", "pIp_y_per_m_s2", "pIp_z_per_m_s2",
                 "pIp_along_per_m_s2", "intercept_x_m", "intercept_y_m", "intercept_z_m", "intercept_along_m",
                 "c_along_m_s2", "margin_m")
MAP_DISTANCE_M = 2 * INCH  # the straight move of a map point when no --task gives its distance


MAX_MAP_POINTS = 20_000_000  # about 4 GiB of map variables
MAX_SAMPLES = 10_000_000


class ChunkStoreError(MotorcapError):
    """A chunk could not be written (disk full...); completed chunks are kept."""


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


def spec_digest(spec: MapSpec | SweepSpec) -> str:
    text = json.dumps({"type": type(spec).__name__, **dataclasses.asdict(spec)}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# --- chunk computations (run in workers) -------------------------------------------------------
_ROBOTS: dict[tuple[str, str | None], Robot] = {}


def _robot(name: str, ee: str | None) -> Robot:
    key = (name, ee)
    if key not in _ROBOTS:
        _ROBOTS[key] = load_robot(name, end_effector=ee)
    return _ROBOTS[key]


def map_points(spec: MapSpec, robot: Robot, index: np.ndarray) -> np.ndarray:
    """Grid coordinates (len(index), len(axes)) of the flat point indices."""
    grids = np.unravel_index(index, spec.shape)
    return np.stack([ax.values()[g] for ax, g in zip(spec.axes, grids, strict=True)], axis=-1)


def compute_map_chunk(spec: MapSpec, chunk: int) -> dict[str, np.ndarray]:
    """The map's variables (:data:`MAP_VARIABLES`) and ``q`` for one chunk of points."""
    from motorcap.dynamics.kinematics import solve_ik

    model = _robot(spec.robot, spec.end_effector)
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
    qd0 = map_distance(spec) * np.einsum("bji,i->bj", np.linalg.pinv(J), u)
    pi = pseudo_index(model, actual, ctrl, q, qd0, allow_singular=True, jacobian=J)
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


def compute_sweep_chunk(spec: SweepSpec, chunk: int) -> dict[str, np.ndarray]:
    """pI_p and intercept along ``u`` per sample and distance, and per-condition feasibility.

    Mass and friction errors enter Eq. 3 linearly (the torques are linear in each link's
    inertial parameters and each joint's friction), so without DH errors every sample of the
    chunk is one matrix product over per-link and per-joint contributions computed once
    (:func:`_linear_samples`); DH errors change the kinematics and take a robot per sample.
    """
    from motorcap.task import reaching_task

    model = _robot(spec.robot, spec.end_effector)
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
    from motorcap.uncertainty import with_dh_error, with_friction_error, with_link_mass_scale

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


# --- chunk store and execution -----------------------------------------------------------------
class ChunkStore:
    """Finished chunks of one spec in ``folder/chunks``: ``chunk_00000.npz`` and ``spec.json``."""

    def __init__(self, folder: Path, spec: MapSpec | SweepSpec, force: bool = False) -> None:
        self.folder = folder / "chunks"
        self.digest = spec_digest(spec)
        manifest = self.folder / "spec.json"
        if os.path.islink(folder) or (folder.exists() and not folder.is_dir()):
            raise OutputPathError(folder, "exists and is not a folder (or is a symbolic link); give a new folder")
        if folder.exists() and not manifest.exists() and any(folder.iterdir()):
            if not force:
                raise OutputExistsError(folder)
            check_output_folder(folder, force=True)  # --force replaces only a folder motorcap wrote
            shutil.rmtree(folder)
        if manifest.exists():
            old = json.loads(manifest.read_text()).get("digest")
            if old != self.digest:
                if not force:
                    raise MotorcapError(f"{folder} holds chunks of a different run (spec {old}); choose another "
                                        "--out or pass --force to start over")
                shutil.rmtree(self.folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        mark_folder(folder)
        atomic_write_text(manifest, json.dumps({"digest": self.digest, "spec": dataclasses.asdict(spec)},
                                               indent=2, default=list))

    def path(self, i: int) -> Path:
        return self.folder / f"chunk_{i:05d}.npz"

    def done(self, i: int) -> bool:
        """Whether chunk ``i`` is saved whole (a truncated or corrupt file is recomputed)."""
        return self.path(i).is_file() and zipfile.is_zipfile(self.path(i))

    def save(self, i: int, arrays: dict[str, np.ndarray]) -> None:
        import io

        buf = io.BytesIO()
        np.savez(buf, **arrays)  # type: ignore[arg-type]
        try:
            atomic_write_bytes(self.path(i), buf.getvalue())
        except OSError as exc:
            why = "disk full" if exc.errno == errno.ENOSPC else (exc.strerror or str(exc))
            raise ChunkStoreError(f"could not write chunk {i} to {self.folder}: {why}; the completed chunks are "
                                  "kept there; free space and run the same command again to resume") from None

    def load(self, i: int) -> dict[str, np.ndarray]:
        try:
            with np.load(self.path(i)) as data:
                return {k: data[k] for k in data.files}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
            with contextlib.suppress(OSError):
                self.path(i).unlink()
            raise ChunkStoreError(f"chunk {i} in {self.folder} was unreadable ({type(exc).__name__}) and was "
                                  "removed; run the same command again to recompute it") from None


def connect(workers: int | None = None, scheduler: str | None = None, timeout_s: float = 5.0) -> Any:
    """A Dask client: a local cluster of ``workers`` processes, or the scheduler at ``scheduler``."""
    if workers is not None and scheduler is not None:
        raise InvalidParameterError("--workers/--scheduler", (workers, scheduler), "give one of them")
    try:
        from distributed import Client, LocalCluster
    except ImportError:  # pragma: no cover
        raise MotorcapError("Dask is not installed; pip install 'motorcap[dask]'") from None
    if scheduler is not None:
        from distributed.comm.addressing import get_address_host_port

        try:  # a malformed address never reaches Client (whose failed half would hang at exit)
            get_address_host_port(scheduler)
        except ValueError as exc:
            raise InvalidParameterError("--scheduler", scheduler, f"not a scheduler address ({exc}); give "
                                        "tcp://HOST:PORT") from None
        try:
            return Client(scheduler, timeout=f"{timeout_s}s", set_as_default=False)  # never dask's default
        except (OSError, TimeoutError, ValueError, TypeError) as exc:
            raise MotorcapError(f"cannot reach the Dask scheduler at {scheduler!r} within {timeout_s:g} s "
                                f"({type(exc).__name__}); check the address or use --workers N") from None
    if workers is None or workers < 1:
        raise InvalidParameterError("--workers", workers, "must be >= 1")
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
    return Client(cluster, set_as_default=False)


def run_chunks(fn: Callable[[Any, int], dict[str, np.ndarray]], spec: MapSpec | SweepSpec, store: ChunkStore, *,
               client: Any = None, progress: Callable[[int, int], Any] = lambda done, total: None,
               stop_after: int | None = None) -> list[int]:
    """Compute the chunks ``store`` lacks, saving each as it finishes; returns those computed.

    ``stop_after`` (tests) interrupts the run after that many chunks, like a kill.
    """
    total = spec.chunks
    missing = [i for i in range(total) if not store.done(i)]
    computed: list[int] = []
    progress(total - len(missing), total)
    if client is None:
        for i in missing:
            store.save(i, fn(spec, i))
            computed.append(i)
            progress(total - len(missing) + len(computed), total)
            if stop_after is not None and len(computed) >= stop_after:
                raise KeyboardInterrupt
        return computed
    from distributed import as_completed

    futures = {client.submit(fn, spec, i, pure=False, key=f"{fn.__name__}-{store.digest}-{i}"): i for i in missing}
    for fut, arrays in as_completed(futures, with_results=True):
        i = futures[fut]
        store.save(i, arrays)
        computed.append(i)
        progress(total - len(missing) + len(computed), total)
    return computed


# --- assembling results -------------------------------------------------------------------------
def assemble_map(spec: MapSpec, store: ChunkStore) -> Any:
    """The map as an ``xarray.Dataset`` over the grid axes."""
    import xarray as xr

    parts = [store.load(i) for i in range(spec.chunks)]
    data = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    dims = tuple(ax.name for ax in spec.axes)
    ds = xr.Dataset(coords={ax.name: ax.values() for ax in spec.axes})
    for name in MAP_VARIABLES:
        values = data[name].reshape(spec.shape)
        ds[name] = (dims, values.astype(np.int8) if values.dtype == bool else values)
    ds["q_rad"] = ((*dims, "joint"), data["q"].reshape(*spec.shape, -1))
    ds.attrs.update({"title": "motorcap capability map", "spec": json.dumps(dataclasses.asdict(spec), default=list),
                     "distance_m": map_distance(spec),
                     "pIp_definition": "d = a' + c rho^2 along u for a straight move of distance_m along u in "
                                       "T_mt = 1/rho (s); pIp = 1/|c| in 1/(m s^2), as in the trials",
                     "margin_definition": "W - |a' + c (D/MT)^2| (m); > 0 feasible (paper's convention)"})
    for ax in spec.axes:
        ds[ax.name].attrs["units"] = "m" if spec.cartesian else "rad"
    return ds


def map_distance(spec: MapSpec) -> float:
    """The distance (m) of a map point's move: the task's, else :data:`MAP_DISTANCE_M`."""
    return float(spec.task[0]) if spec.task is not None else MAP_DISTANCE_M


def map_table(ds: Any) -> pd.DataFrame:
    """One row per grid point: coordinates and every map variable."""
    return pd.DataFrame(ds[list(MAP_VARIABLES)].to_dataframe().reset_index())


def summarize_sweep(spec: SweepSpec, store: ChunkStore) -> tuple[Any, dict[str, Any]]:
    """The samples as an ``xarray.Dataset`` and a summary with 95 % intervals."""
    import xarray as xr
    from scipy import stats

    parts = [store.load(i) for i in range(spec.chunks)]
    data = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    ds = xr.Dataset(coords={"sample": np.arange(spec.samples), "distance_m": list(spec.distances_m),
                            "condition": np.arange(len(spec.conditions))})
    for name in ("pIp_along_per_m_s2", "intercept_along_m", "quadratic_along_m_s2"):
        ds[name] = (("sample", "distance_m"), data[name])
    ds["feasible"] = (("sample", "condition"), data["feasible"].astype(np.int8))
    ds.attrs["spec"] = json.dumps(dataclasses.asdict(spec), default=list)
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
    z = float(stats.norm.ppf(0.975))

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


def write_netcdf(ds: Any, path: Path) -> None:
    """Write a dataset as netCDF (scipy backend, no extra dependency), atomically."""
    tmp = path.with_name(f".{path.name}.part")
    try:
        ds.to_netcdf(tmp, engine="scipy")
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def parse_axes(text: str, cartesian: bool, robot: Robot) -> tuple[GridAxis, ...]:
    """``j2=-0.5:1.5:41,j3=-3:-1:41`` (joint, rad) or ``x=0.3:0.7:21,z=0.8:1.4:21`` (m)."""
    axes = []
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
        if not cartesian:
            j = robot.joint_names.index(name)
            lo, hi = float(robot.lower_limits[j]), float(robot.upper_limits[j])
            if max(start, stop) < lo or min(start, stop) > hi:
                raise InvalidParameterError(f"grid axis {name}", [start, stop], f"every point is outside the joint's "
                                            f"limits [{lo:.6g}, {hi:.6g}] rad; give a range inside them")
        axes.append(GridAxis(name, start, stop, int(count)))
    return tuple(axes)
