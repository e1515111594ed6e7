"""A robot's recorded joint log, read from a rosbag2 or from a joint-log CSV.

:class:`JointLog` holds the measured joint positions on the log's own clock, and the
controller's reference where the log has it (ros2_control's controller state, or the
``q_des_*`` columns of a CSV), both in the plan's joint order.  Samples are sorted by time;
messages with the same stamp as the one before are dropped (counted in ``notes``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from motorcap._io import input_problem
from motorcap.exceptions import LogFileError, TableError
from motorcap.experiment import ros
from motorcap.tables import read_csv

FloatArray = NDArray[np.float64]
MAX_CSV_BYTES = 2 * 1024**3


@dataclass(frozen=True)
class JointLog:
    """Measured positions ``q`` (k, n) at ``t`` (k,) s, and the controller's reference
    ``q_ref`` (k2, n) at ``t_ref`` (k2,) s when recorded (else None); rad (m for prismatic
    joints), in the order of ``joint_names``.  Times count from ``origin_s`` on the log's own
    clock (a bag's stamps are nanoseconds since 1970: kept exact by counting from the first).
    ``measured_from`` and ``reference_from`` name the topics (or columns) read; ``notes`` say
    what was dropped."""

    source: str
    joint_names: tuple[str, ...]
    t: FloatArray
    q: FloatArray
    t_ref: FloatArray | None
    q_ref: FloatArray | None
    measured_from: str
    reference_from: str | None
    notes: tuple[str, ...] = ()
    origin_s: float = 0.0


def read_log(path: str | Path, joint_names: tuple[str, ...], topics: list[str] | None = None) -> JointLog:
    """Read the log at ``path``: a rosbag2 (``.mcap``, ``.db3`` or a bag folder with its
    ``metadata.yaml``) or a joint-log CSV (``t_s, q_des_1..n, q_meas_1..n``).  ``topics`` picks
    among several JointState or controller-state topics."""
    path = Path(path)
    source = str(path)
    if not path.exists():
        raise LogFileError(source, "not found")
    if path.is_dir() or path.suffix in (".mcap", ".db3"):
        return _from_bag(path, joint_names, topics or [])
    if path.suffix == ".csv":
        if topics:
            raise LogFileError(source, "--topic applies to rosbag2 logs; a CSV log has no topics")
        return _from_csv(path, joint_names)
    raise LogFileError(source, "not a log motorcap reads: give a rosbag2 (.mcap, .db3, or a bag folder with "
                               "metadata.yaml) or a joint-log .csv")


def _from_bag(path: Path, joint_names: tuple[str, ...], chosen: list[str]) -> JointLog:
    source = str(path)
    if path.is_dir() and not (path / "metadata.yaml").is_file():
        raise LogFileError(source, "is a folder without metadata.yaml; give the bag folder `ros2 bag record` wrote, "
                                   "or its .mcap / .db3 file")
    if not path.is_dir():
        problem = input_problem(path, max_bytes=MAX_CSV_BYTES * 8)
        if problem:
            raise LogFileError(source, problem)
    found = ros.joint_topics(path)
    for topic in chosen:
        if topic not in found:
            listing = ", ".join(f"{t} ({m.split('/')[-1]})" for t, m in sorted(found.items())) or "none"
            raise LogFileError(source, f"--topic {topic}: no JointState or JointTrajectoryControllerState topic of "
                                       f"that name; the bag has: {listing}")
    pool = {t: m for t, m in found.items() if not chosen or t in chosen}
    states = sorted(t for t, m in pool.items() if m == ros.JOINT_STATE)
    controllers = sorted(t for t, m in pool.items() if m == ros.CONTROLLER_STATE)
    if not states and not controllers:
        raise LogFileError(source, "has no sensor_msgs/msg/JointState or control_msgs/msg/"
                                   "JointTrajectoryControllerState topic; record /joint_states and the controller's "
                                   "controller_state topic")
    for kind, names in (("JointState", states), ("JointTrajectoryControllerState", controllers)):
        if len(names) > 1:
            raise LogFileError(source, f"has several {kind} topics ({', '.join(names)}); pick one with --topic")
    read = ros.read_joint_topics(path, joint_names, states + controllers)
    notes: list[str] = []
    if states:  # a controller state without usable positions: the joint states alone
        empty = [s for s in read if s.msgtype == ros.CONTROLLER_STATE and s.t_ns.size == 0]
        for s in empty:
            notes.append(f"{s.topic}: no message with the reference of all the plan's joints; not used")
        read = [s for s in read if s not in empty]
        controllers = [c for c in controllers if c not in {s.topic for s in empty}]
    by = {s.topic: s for s in read}
    for s in read:
        if s.missing_joints:
            raise LogFileError(source, f"topic {s.topic} has no joint {', '.join(s.missing_joints)} of the plan "
                                       f"(a log of another robot, or name the right topic with --topic)")
        if s.t_ns.size == 0:
            raise LogFileError(source, f"topic {s.topic} has no message with all the plan's joints "
                                       f"({', '.join(joint_names)})")
    ctrl = by[controllers[0]] if controllers else None
    meas = by[states[0]] if states else ctrl
    assert meas is not None
    origin = min(int(s.t_ns.min()) for s in read)

    def seconds(t_ns: NDArray[np.int64]) -> FloatArray:
        return np.asarray((t_ns - origin) * 1e-9, dtype=np.float64)

    t, q, note = clean(seconds(meas.t_ns), meas.positions, source, meas.topic)
    notes += note
    t_ref = q_ref = None
    if ctrl is not None and ctrl.reference is not None:
        t_ref, q_ref, note = clean(seconds(ctrl.t_ns), ctrl.reference, source, f"{ctrl.topic} (reference)")
        notes += note
    measured_from = meas.topic if meas is not ctrl else f"{meas.topic} (feedback)"
    return JointLog(source, joint_names, t, q, t_ref, q_ref, measured_from,
                    f"{ctrl.topic} (reference)" if ctrl is not None else None, tuple(notes), origin * 1e-9)


def _from_csv(path: Path, joint_names: tuple[str, ...]) -> JointLog:
    source = str(path)
    table = read_csv(path)
    n = len(joint_names)
    need = ["t_s", *[f"q_meas_{i + 1}" for i in range(n)]]
    missing = [c for c in need if c not in table.columns]
    if missing:
        raise TableError(source, f"missing column(s) {', '.join(missing[:4])}; a joint log has t_s, "
                                 f"q_des_1..q_des_{n} (optional) and q_meas_1..q_meas_{n} (rad) in the plan's joint "
                                 f"order ({', '.join(joint_names)})")
    def block(prefix: str) -> FloatArray:
        try:
            return table[[f"{prefix}{i + 1}" for i in range(n)]].to_numpy(dtype=np.float64)
        except (ValueError, TypeError):
            raise TableError(source, f"columns {prefix}1..{n} must be numbers") from None
    try:
        t_raw = table["t_s"].to_numpy(dtype=np.float64)
    except (ValueError, TypeError):
        raise TableError(source, "column t_s must be numbers") from None
    t, q, notes = clean(t_raw, block("q_meas_"), source, "q_meas")
    t_ref = q_ref = None
    if all(f"q_des_{i + 1}" in table.columns for i in range(n)):
        t_ref, q_ref, more = clean(t_raw, block("q_des_"), source, "q_des")
        notes += more
    return JointLog(source, joint_names, t, q, t_ref, q_ref, "q_meas columns",
                    "q_des columns" if q_ref is not None else None, tuple(notes))


def clean(t: FloatArray, q: FloatArray, source: str, what: str) -> tuple[FloatArray, FloatArray, list[str]]:
    """Samples sorted by time, with repeated stamps dropped; NaN or infinite values refused."""
    if t.size < 2:
        raise LogFileError(source, f"{what}: {t.size} sample(s); a log needs the whole motion")
    bad = np.flatnonzero(~np.isfinite(t) | ~np.all(np.isfinite(q), axis=1))
    if bad.size:
        i = int(bad[0])
        at = f"t = {t[i]:.6f} s" if np.isfinite(t[i]) else f"sample {i}"
        raise LogFileError(source, f"{what}: a non-finite value (NaN or inf) at {at} ({bad.size} sample(s) in "
                                   "all); remove them from the log")
    order = np.argsort(t, kind="stable")
    t, q = t[order], q[order]
    keep = np.r_[True, np.diff(t) > 0]
    notes = []
    if not keep.all():
        notes.append(f"{what}: {int((~keep).sum())} message(s) with a repeated stamp dropped")
    if np.any(np.diff(order) < 0):
        notes.append(f"{what}: messages out of time order were sorted")
    t, q = t[keep], q[keep]
    if t.size < 2:
        raise LogFileError(source, f"{what}: all samples share one stamp")
    return t, q, notes
