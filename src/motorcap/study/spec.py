"""A study: robot, model errors, controller, task, speeds and human data, from TOML or defaults.

Schema (every key optional unless marked; unknown keys are errors naming the key)::

    [study]
    name = "puma560-paper"
    robot = "puma560"                 # built-in name, or a .urdf / .toml path relative to this file
    end_effector = "tool0"            # a frame of the robot
    target = "qg"                     # a named configuration, or a list of radians (default: the
                                      # robot's qg, else a well-conditioned target chosen and reported)
    direction = "x"                   # x, y, z, -x..., or [ux, uy, uz] (default: x at qg, else chosen)
    distances_in = [2, 4, 8, 16]      # or distances_m (default: those of 2, 4, 8, 16 in that fit)
    mass_errors = [-0.01, -0.006, -0.002]
    controller = "pd-feedforward"     # or "computed-torque"
    kp = [...]                        # per joint (default: docs/method.md §3 rule)
    kv = [...]
    tmt_s = [0.18, 1.00, 0.01]        # start, stop, step of the T_mt sweep
    [human]
    dataset = "fitts1954-1oz"         # or csv = "path/to/human.csv" (relative to this file)
    [closed_loop]
    enabled = true
    servo_rate_hz = 1000.0             # default: 1 kHz, more when the gains need it (said in the report)
    substeps = 1                       # default: what the joints' own damping needs
    quantization_rad = 0.0
    noise_rad = 0.0
    seed = 0
    [compare]
    controllers = ["pd-feedforward", "computed-torque"]
    robots = ["panda", "iiwa"]        # ranked beside this robot (Fig. 3), each on its own chosen task
    [measured]                        # the experiment on the real arm (motorcap experiment ...)
    plan = "plan/"                    # the folder `motorcap experiment plan` wrote: the study takes its
                                      # task, controller and servo rate
    log = "run.mcap"                  # the robot's rosbag2 (or joint-log CSV), ingested against the plan;
    trials = "measured.csv"           # or the measured trials `motorcap experiment ingest` wrote
    topic = ["/joint_states"]         # which topics to read, when the bag has several
    friction = "coulomb"              # the identification's friction model: coulomb, viscous, constant, none
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from motorcap.arrays import relative_errors
from motorcap.exceptions import InvalidParameterError, StudyFileError
from motorcap.robots._schema import Fields, read_toml
from motorcap.units import INCH

PAPER_TMT = (0.18, 1.00, 0.01)
QUICK_TMT = (0.2, 1.0, 0.1)


MAX_COMPARED_ROBOTS = 50  # robots ranked beside the study's own (Fig. 3)

@dataclass(frozen=True)
class Study:
    """Everything a study run needs; SI units (distances in m)."""

    name: str = "puma560-paper"
    robot: str = "puma560"
    end_effector: str | None = None
    target: str | tuple[float, ...] | None = None  # None: the robot's qg, else chosen (motorcap.task.choose_task)
    direction: str | tuple[float, ...] | None = None  # None: x at qg, else chosen
    distances_m: tuple[float, ...] | None = None  # None: those of 2, 4, 8, 16 in that fit
    mass_errors: tuple[float, ...] = (-0.01, -0.006, -0.002)
    controller: str = "pd-feedforward"
    kp: tuple[float, ...] | None = None
    kv: tuple[float, ...] | None = None
    tmt_s: tuple[float, float, float] = PAPER_TMT
    human_dataset: str | None = "fitts1954-1oz"
    human_csv: str | None = None
    closed_loop: bool = True
    servo_rate_hz: float | None = None  # None: 1 kHz, more when the gains need it
    substeps: int | None = None  # None: what the plant's stiffness needs
    quantization_rad: float = 0.0
    noise_rad: float = 0.0
    seed: int = 0
    compare_controllers: tuple[str, ...] = ("pd-feedforward", "computed-torque")
    compare_robots: tuple[str, ...] = ()  # other robots ranked beside this one (Fig. 3), each on its own task
    measured_plan: str | None = None  # the experiment's plan folder: its task, controller and servo rate
    measured_log: str | None = None  # the robot's log, ingested against the plan
    measured_trials: str | None = None  # or the measured trials table
    measured_topics: tuple[str, ...] = ()
    measured_friction: str = "coulomb"

    def quick(self) -> Study:
        """A reduced grid for smoke tests: T_mt every 0.1 s."""
        return dataclasses.replace(self, name=f"{self.name} (quick)", tmt_s=QUICK_TMT)


def paper_study(quick: bool = False) -> Study:
    """The paper's study on the embedded PUMA 560 (docs/method.md §9)."""
    study = Study(target="qg", direction="x", distances_m=tuple(d * INCH for d in (2.0, 4.0, 8.0, 16.0)),
                  servo_rate_hz=1000.0, substeps=1)
    return study.quick() if quick else study


def load_study(path: str | Path) -> Study:
    """A :class:`Study` from a TOML file; errors name the offending key.

    One key after the other, in the order of the schema in the module docstring (a long list,
    read as one: each key's rule sits beside its name).
    """
    path = Path(path)
    data = read_toml(path, StudyFileError)
    top = Fields(path, "", data, StudyFileError)
    st = Fields(path, "study", top.raw("study", {}), StudyFileError)
    kw: dict[str, Any] = {}
    kw["name"] = st.string("name", path.stem)
    robot = st.string("robot", "puma560")
    if robot.endswith((".urdf", ".xml", ".toml")) and not Path(robot).is_absolute():
        robot = str(path.parent / robot)
    kw["robot"] = robot
    if st.has("end_effector"):
        kw["end_effector"] = st.string("end_effector")
    else:
        st.raw("end_effector")
    for key in ("target", "direction"):
        value = st.raw(key)
        if value is None:
            continue
        if isinstance(value, str):
            kw[key] = value
        elif isinstance(value, list):
            kw[key] = tuple(st.vector(key, -1))
        else:
            st.fail(st.key(key), "must be a name or a list of numbers")
    which = st.one_of("distances_in", "distances_m")
    if which is not None:
        values = st.vector(which, -1)
        if any(v <= 0 for v in values):
            st.fail(st.key(which), f"distances must be > 0, got {values}")
        kw["distances_m"] = tuple(v * (INCH if which == "distances_in" else 1.0) for v in values)
    if st.has("mass_errors"):
        values = st.vector("mass_errors", -1)
        try:
            relative_errors("mass_errors", values, len(values))
        except InvalidParameterError as exc:
            st.fail(st.key("mass_errors"), f"{exc.reason}, got {values}")
        kw["mass_errors"] = tuple(values)
    else:
        st.raw("mass_errors")
    kw["controller"] = st.string("controller", "pd-feedforward")
    if kw["controller"] not in ("pd-feedforward", "computed-torque"):
        st.fail(st.key("controller"), f"must be pd-feedforward or computed-torque, got {kw['controller']!r}")
    for key in ("kp", "kv"):
        if st.has(key):
            values = st.vector(key, -1)
            if any(v < 0 or (key == "kp" and v == 0) for v in values):
                st.fail(st.key(key), f"gains must be {'> 0' if key == 'kp' else '>= 0'}, got {values}")
            kw[key] = tuple(values)
        else:
            st.raw(key)
    if st.has("tmt_s"):
        start, stop, step = st.vector("tmt_s", 3)
        if not (0 < start <= stop and step > 0):
            st.fail(st.key("tmt_s"), f"must be [start, stop, step] with 0 < start <= stop and step > 0, got "
                                     f"{[start, stop, step]}")
        kw["tmt_s"] = (start, stop, step)
    else:
        st.raw("tmt_s")
    st.done()

    hu = Fields(path, "human", top.raw("human", {}), StudyFileError)
    which = hu.one_of("dataset", "csv")
    if which == "csv":
        csv = hu.string("csv")
        kw["human_csv"] = csv if Path(csv).is_absolute() else str(path.parent / csv)
        kw["human_dataset"] = None
    elif which == "dataset":
        kw["human_dataset"] = hu.string("dataset")
    hu.done()

    cl = Fields(path, "closed_loop", top.raw("closed_loop", {}), StudyFileError)
    enabled = cl.raw("enabled", True)
    if not isinstance(enabled, bool):
        cl.fail(cl.key("enabled"), "must be true or false")
    kw["closed_loop"] = enabled
    if cl.has("servo_rate_hz"):
        kw["servo_rate_hz"] = cl.number("servo_rate_hz", positive=True)
    else:
        cl.raw("servo_rate_hz")
    if cl.has("substeps"):
        substeps = cl.number("substeps", positive=True)
        if substeps != int(substeps):
            cl.fail(cl.key("substeps"), "must be a whole number")
        kw["substeps"] = int(substeps)
    else:
        cl.raw("substeps")
    kw["quantization_rad"] = cl.number("quantization_rad", 0.0, minimum=0.0)
    kw["noise_rad"] = cl.number("noise_rad", 0.0, minimum=0.0)
    seed = cl.number("seed", 0, minimum=0)
    if seed != int(seed) or not math.isfinite(seed):
        cl.fail(cl.key("seed"), "must be a whole number")
    kw["seed"] = int(seed)
    cl.done()

    cp = Fields(path, "compare", top.raw("compare", {}), StudyFileError)
    controllers = cp.raw("controllers", ["pd-feedforward", "computed-torque"])
    if not (isinstance(controllers, list) and controllers
            and all(c in ("pd-feedforward", "computed-torque") for c in controllers)
            and len(set(controllers)) == len(controllers)):
        cp.fail(cp.key("controllers"), "must be a non-empty list of pd-feedforward, computed-torque, each once")
    kw["compare_controllers"] = tuple(controllers)
    robots = cp.raw("robots", [])
    if not (isinstance(robots, list) and all(isinstance(r, str) and r for r in robots)):
        cp.fail(cp.key("robots"), "must be a list of robot names or files")
    if len(robots) > MAX_COMPARED_ROBOTS:
        cp.fail(cp.key("robots"), f"holds {len(robots):,} robots; rank at most {MAX_COMPARED_ROBOTS} in one study "
                                  "(each is loaded and given its own task)")
    kw["compare_robots"] = tuple(str(path.parent / r) if r.endswith((".urdf", ".xml", ".toml"))
                                 and not Path(r).is_absolute() else r for r in robots)
    cp.done()

    me = Fields(path, "measured", top.raw("measured", {}), StudyFileError)
    for key in ("plan", "log", "trials"):
        if me.has(key):
            value = me.string(key)
            kw[f"measured_{key}"] = value if Path(value).is_absolute() else str(path.parent / value)
        else:
            me.raw(key)
    if "measured_log" in kw and "measured_trials" in kw:
        me.fail(me.key("log"), "give log or trials, not both")
    if "measured_log" in kw and "measured_plan" not in kw:
        me.fail(me.key("log"), "a log is read against its plan: give plan too")
    topics = me.raw("topic", [])
    topics = [topics] if isinstance(topics, str) else topics
    if not (isinstance(topics, list) and all(isinstance(t, str) and t for t in topics)):
        me.fail(me.key("topic"), "must be a topic name or a list of them")
    kw["measured_topics"] = tuple(topics)
    friction = me.string("friction", "coulomb")
    if friction not in ("coulomb", "viscous", "constant", "none"):
        me.fail(me.key("friction"), f"must be coulomb, viscous, constant or none, got {friction!r}")
    kw["measured_friction"] = friction
    me.done()
    top.done()
    return Study(**kw)
