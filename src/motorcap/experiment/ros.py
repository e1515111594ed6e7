"""ROS 2 files without ROS: rosbag2 (MCAP or sqlite3) written and read with ``rosbags``.

* :func:`write_plan_bag` writes the plan as one ``trajectory_msgs/msg/JointTrajectory`` per
  trial on ``/motorcap/plan`` into an MCAP file; :func:`goal_json` shapes the same trajectory
  as a ``control_msgs/action/FollowJointTrajectory`` goal.
* :func:`read_joint_topics` reads what ros2_control records: ``sensor_msgs/msg/JointState``
  (measured positions) and ``control_msgs/msg/JointTrajectoryControllerState`` (the
  joint_trajectory_controller's reference and feedback; Humble names them ``desired`` and
  ``actual``, Jazzy ``reference`` and ``feedback``: both are read).  Topics are found by type.

Message definitions come from the bag when it embeds them (MCAP always does; sqlite3 bags
from Iron on), else from the Humble and Jazzy definitions below.
"""

from __future__ import annotations

import contextlib
import shutil
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from motorcap.exceptions import LogFileError, ResourceLimitError, brief

FloatArray = NDArray[np.float64]

JOINT_STATE = "sensor_msgs/msg/JointState"
CONTROLLER_STATE = "control_msgs/msg/JointTrajectoryControllerState"
TRAJECTORY = "trajectory_msgs/msg/JointTrajectory"
PLAN_TOPIC = "/motorcap/plan"
MAX_MESSAGES = 20_000_000  # of one topic: 5.5 h at 1 kHz

CONTROLLER_STATE_HUMBLE = """\
std_msgs/Header header
string[] joint_names
trajectory_msgs/JointTrajectoryPoint desired
trajectory_msgs/JointTrajectoryPoint actual
trajectory_msgs/JointTrajectoryPoint error
"""

CONTROLLER_STATE_JAZZY = """\
std_msgs/Header header
string[] joint_names
trajectory_msgs/JointTrajectoryPoint reference
trajectory_msgs/JointTrajectoryPoint feedback
trajectory_msgs/JointTrajectoryPoint error
trajectory_msgs/JointTrajectoryPoint output
string[] multi_dof_joint_names
trajectory_msgs/MultiDOFJointTrajectoryPoint multi_dof_reference
trajectory_msgs/MultiDOFJointTrajectoryPoint multi_dof_feedback
trajectory_msgs/MultiDOFJointTrajectoryPoint multi_dof_error
trajectory_msgs/MultiDOFJointTrajectoryPoint multi_dof_output
"""


def typestore(distro: str = "jazzy") -> Any:
    """A rosbags typestore of ``distro`` (``humble`` or ``jazzy``) with control_msgs' controller state."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE if distro == "humble" else Stores.ROS2_JAZZY)
    text = CONTROLLER_STATE_HUMBLE if distro == "humble" else CONTROLLER_STATE_JAZZY
    store.register(get_types_from_msg(text, CONTROLLER_STATE))
    return store


def _time(store: Any, seconds: float, kind: str = "builtin_interfaces/msg/Time") -> Any:
    ns = round(seconds * 1e9)
    return store.types[kind](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def trajectory_message(store: Any, joint_names: tuple[str, ...], stamp_s: float, t_from_start: FloatArray,
                       q: FloatArray, qd: FloatArray, qdd: FloatArray) -> Any:
    """A ``JointTrajectory`` stamped ``stamp_s`` whose points are at ``t_from_start`` (k,) s
    with positions, velocities, accelerations (k, n)."""
    T = store.types
    header = T["std_msgs/msg/Header"](stamp=_time(store, stamp_s), frame_id="")
    empty = np.zeros(0)
    points = [T["trajectory_msgs/msg/JointTrajectoryPoint"](
        positions=q[i].copy(), velocities=qd[i].copy(), accelerations=qdd[i].copy(), effort=empty,
        time_from_start=_time(store, float(t_from_start[i]), "builtin_interfaces/msg/Duration"))
        for i in range(len(t_from_start))]
    return T[TRAJECTORY](header=header, joint_names=list(joint_names), points=points)


Points = tuple[float, FloatArray, FloatArray, FloatArray, FloatArray]


def write_plan_bag(path: Path, joint_names: tuple[str, ...], trajectories: list[Points]) -> None:
    """Write ``path`` (an ``.mcap`` file): one ``JointTrajectory`` per entry of ``trajectories``
    (``stamp_s, t_from_start (k,), q, qd, qdd (k, n)``) on :data:`PLAN_TOPIC`, logged at its
    stamp.  Deterministic: the same trajectories give the same bytes."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    store = typestore("humble")
    with tempfile.TemporaryDirectory(dir=path.parent, prefix=f".{path.name}.") as tmp:
        bag = Path(tmp) / "bag"
        with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
            conn = writer.add_connection(PLAN_TOPIC, TRAJECTORY, typestore=store)
            for stamp, t, q, qd, qdd in trajectories:
                msg = trajectory_message(store, joint_names, stamp, t, q, qd, qdd)
                writer.write(conn, round(stamp * 1e9), store.serialize_cdr(msg, TRAJECTORY))
        (mcap,) = bag.glob("*.mcap")
        shutil.move(str(mcap), str(path))


def goal_json(joint_names: tuple[str, ...], t_from_start: FloatArray, q: FloatArray, qd: FloatArray,
              qdd: FloatArray) -> dict[str, Any]:
    """A ``control_msgs/action/FollowJointTrajectory`` goal (as ``ros2 action send_goal`` takes
    it in YAML/JSON) for the points at ``t_from_start`` (k,) s with (k, n) positions,
    velocities and accelerations."""
    def duration(s: float) -> dict[str, int]:
        ns = round(s * 1e9)
        return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}

    points = [{"positions": q[i].tolist(), "velocities": qd[i].tolist(), "accelerations": qdd[i].tolist(),
               "effort": [], "time_from_start": duration(float(t_from_start[i]))} for i in range(len(t_from_start))]
    return {"trajectory": {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
                           "joint_names": list(joint_names), "points": points},
            "multi_dof_trajectory": {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
                                     "joint_names": [], "points": []},
            "path_tolerance": [], "component_path_tolerance": [], "goal_tolerance": [],
            "component_goal_tolerance": [], "goal_time_tolerance": {"sec": 0, "nanosec": 0}}


@dataclass(frozen=True)
class TopicSamples:
    """What one topic held for the requested joints: ``t_ns`` (k,) int ns (header stamps, or
    the log time where a stamp is zero), ``positions`` (k, n) in the requested joint order, and for
    a controller state ``reference`` (k, n); ``skipped`` messages lacked a requested joint."""

    topic: str
    msgtype: str
    t_ns: NDArray[np.int64]
    positions: FloatArray
    reference: FloatArray | None
    skipped: int
    missing_joints: tuple[str, ...]


@contextlib.contextmanager
def _open(path: Path) -> Iterator[Any]:
    from rosbags.rosbag2 import Reader

    source = str(path)
    try:
        reader = Reader(path)
        reader.open()
    except FileNotFoundError as exc:
        raise LogFileError(source, f"not a rosbag2: {exc}") from None
    except Exception as exc:  # rosbags' ReaderError, YAML and storage errors: a bag it cannot open
        raise LogFileError(source, f"cannot be read as a rosbag2 (MCAP file, .db3, or a folder with "
                                   f"metadata.yaml): {brief(exc)}") from None
    try:
        yield reader
    finally:
        with contextlib.suppress(Exception):
            reader.close()


def _bag_typestore(connections: list[Any]) -> tuple[Any, Any]:
    """The typestore from the bag's own definitions (None where it has none) and the fallback."""
    from rosbags.interfaces import MessageDefinitionFormat
    from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

    typs: dict[str, Any] = {}
    for c in connections:
        if c.msgtype not in (JOINT_STATE, CONTROLLER_STATE):
            continue
        with contextlib.suppress(Exception):
            if c.msgdef.format == MessageDefinitionFormat.MSG and c.msgdef.data:
                typs.update(get_types_from_msg(c.msgdef.data, c.msgtype))
            elif c.msgdef.format == MessageDefinitionFormat.IDL and c.msgdef.data:
                typs.update(get_types_from_idl(c.msgdef.data))
    own = None
    if typs:
        own = get_typestore(Stores.EMPTY)
        try:
            own.register(typs)
        except Exception:
            own = None
    return own, (typestore("jazzy"), typestore("humble"))


def joint_topics(path: Path) -> dict[str, str]:
    """The bag's topics of type JointState or JointTrajectoryControllerState: ``{topic: type}``."""
    with _open(path) as reader:
        return {c.topic: c.msgtype for c in reader.connections if c.msgtype in (JOINT_STATE, CONTROLLER_STATE)}


def read_joint_topics(path: Path, joint_names: tuple[str, ...], topics: list[str]) -> list[TopicSamples]:
    """The samples of ``topics`` (JointState or controller-state topics of the bag at ``path``)
    for ``joint_names``, in the order of the names.  Refuses a topic of more than
    :data:`MAX_MESSAGES` messages before reading it, and a bag that ends mid-message."""
    source = str(path)
    out = []
    with _open(path) as reader:
        conns: dict[str, list[Any]] = {c.topic: [] for c in reader.connections}
        for c in reader.connections:
            conns[c.topic].append(c)
        own, fallbacks = _bag_typestore(reader.connections)
        for topic in topics:
            cs = conns[topic]
            count = sum(c.msgcount for c in cs)
            if count > MAX_MESSAGES:
                raise ResourceLimitError(f"topic {topic} of {source}", f"{count:,} messages",
                                         f"{MAX_MESSAGES:,}", "cut the bag to the experiment (ros2 bag convert) "
                                                              "or record at a lower rate")
            msgtype = cs[0].msgtype
            try:
                out.append(_read_topic(reader, cs, topic, msgtype, joint_names, own, fallbacks, source))
            except (LogFileError, ResourceLimitError):
                raise
            except Exception as exc:  # a truncated or corrupt storage file
                raise LogFileError(source, f"topic {topic} cannot be read to its end ({brief(exc)}): the bag "
                                           "is truncated or corrupt; `ros2 bag reindex` may recover it") from None
    return out


def _deserializer(store_list: list[Any], msgtype: str, source: str, topic: str) -> Any:
    """A function raw bytes → message, trying each typestore in turn on the first message."""
    chosen: list[Any] = []

    def deserialize(raw: bytes) -> Any:
        if chosen:
            return chosen[0].deserialize_cdr(raw, msgtype)
        last: Exception | None = None
        for store in store_list:
            if store is None:
                continue
            try:
                msg = store.deserialize_cdr(raw, msgtype)
            except Exception as exc:
                last = exc
                continue
            chosen.append(store)
            return msg
        raise LogFileError(source, f"topic {topic}: messages are not {msgtype} as Humble or Jazzy define it "
                                   f"({brief(last) if last else 'no definition'})")
    return deserialize


def _stamp(msg: Any, log_ns: int) -> int:
    st = msg.header.stamp
    ns = int(st.sec) * 1_000_000_000 + int(st.nanosec)
    return ns if ns else int(log_ns)


def _read_topic(reader: Any, connections: list[Any], topic: str, msgtype: str, joint_names: tuple[str, ...],
                own: Any, fallbacks: tuple[Any, Any], source: str) -> TopicSamples:
    deserialize = _deserializer([own, *fallbacks], msgtype, source, topic)
    n = len(joint_names)
    index_cache: dict[tuple[str, ...], NDArray[np.intp] | None] = {}
    t: list[int] = []
    pos: list[FloatArray] = []
    ref: list[FloatArray] = []
    skipped = 0
    seen: set[str] = set()
    for _, log_ns, raw in reader.messages(connections=connections):
        msg = deserialize(raw)
        names = tuple(msg.name if msgtype == JOINT_STATE else msg.joint_names)
        if names not in index_cache:  # a new set of names: where are the requested joints in it
            seen.update(names)
            where = {name: i for i, name in enumerate(names)}
            index_cache[names] = (np.array([where[name] for name in joint_names], dtype=np.intp)
                                  if set(joint_names) <= set(where) else None)
        idx = index_cache[names]
        if idx is None:
            skipped += 1
            continue
        if msgtype == JOINT_STATE:
            p = np.asarray(msg.position, dtype=np.float64)
            r = None
        else:
            fb: Any = getattr(msg, "feedback", None) or getattr(msg, "actual", None)
            rf: Any = getattr(msg, "reference", None) or getattr(msg, "desired", None)
            p = np.asarray(fb.positions, dtype=np.float64)
            r = np.asarray(rf.positions, dtype=np.float64)
            if r.size <= int(idx.max()):
                skipped += 1
                continue
            r = r[idx]
        if p.size <= int(idx.max()):
            skipped += 1
            continue
        t.append(_stamp(msg, log_ns))
        pos.append(p[idx])
        if r is not None:
            ref.append(r)
    missing = tuple(name for name in joint_names if name not in seen)
    return TopicSamples(topic, msgtype, np.asarray(t, dtype=np.int64),
                        np.asarray(pos, dtype=np.float64).reshape(-1, n),
                        np.asarray(ref, dtype=np.float64).reshape(-1, n) if msgtype == CONTROLLER_STATE else None,
                        skipped, missing)
