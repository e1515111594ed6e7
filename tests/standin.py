"""A stand-in for a real arm and its ROS 2 recording, sharing none of motorcap's code.

* The arm: a 3-DOF arm (shoulder yaw, shoulder pitch, elbow pitch) described once in
  :data:`ARM` and written both as MJCF (for MuJoCo, the plant) and as URDF + sidecar (what a
  user hands motorcap).  The *actual* arm's link masses and inertias are the catalogue's times
  ``1 + mass_error``; it has Coulomb friction (MuJoCo's ``frictionloss``) that the catalogue
  does not list, besides the listed viscous damping and armature.
* The servo: PD plus model feedforward at its own rate, the feedforward from MuJoCo's inverse
  dynamics of the *catalogue* model (``mj_inverse``: rigid body, armature, damping), the
  reference interpolated from the plan's samples by quintic Hermite splines (as ros2_control's
  joint_trajectory_controller does), encoders quantized and noisy, velocity by backward
  difference, torques clipped, zero-order hold; MuJoCo integrates between ticks.
* The recording: ``/joint_states`` (``sensor_msgs/msg/JointState``, an extra gripper joint,
  joints in another order) and the controller's state (``control_msgs/msg/
  JointTrajectoryControllerState``, Jazzy or Humble fields), stamped on a clock offset from the
  plan's, with dropped and duplicated messages, written by ``rosbags`` as MCAP or sqlite3.
* The truth: the end-effector site of the MuJoCo arm at each trial's ``t_G``.

It reads the plan folder with ``json`` and ``numpy`` only.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ARM = {
    "name": "standin3",
    "base_z": 0.30,
    "joints": [  # name, axis, position in the parent body (m), range (deg), torque limit, velocity limit
        ("shoulder_yaw", (0, 0, 1), (0.0, 0.0, 0.30), (-170, 170), 80.0, 3.0),
        ("shoulder_pitch", (0, 1, 0), (0.0, 0.0, 0.10), (-120, 120), 80.0, 3.0),
        ("elbow", (0, 1, 0), (0.40, 0.0, 0.0), (-160, 160), 40.0, 3.0),
    ],
    "links": [  # mass kg, com (m), principal inertia (kg m²)
        (4.0, (0.0, 0.0, 0.05), (0.020, 0.020, 0.015)),
        (3.0, (0.20, 0.0, 0.0), (0.005, 0.045, 0.045)),
        (1.5, (0.17, 0.0, 0.0), (0.002, 0.018, 0.018)),
    ],
    "armature": (0.05, 0.05, 0.02),
    "damping": (0.5, 0.5, 0.2),
    "tool": (0.35, 0.0, 0.0),
}


def write_urdf(folder: Path, arm: dict = ARM) -> Path:  # type: ignore[type-arg]
    """The catalogue arm as ``NAME.urdf`` with its sidecar (armature); returns the URDF path."""
    lines = [f'<robot name="{arm["name"]}">', '  <link name="base_link"/>']
    parent = "base_link"
    for i, ((name, axis, pos, rng, tau, vel), (m, com, inertia)) in enumerate(zip(arm["joints"], arm["links"],
                                                                                 strict=True)):
        child = f"link{i + 1}"
        lo, hi = (float(x) for x in np.radians(rng))
        lines += [
            f'  <joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>',
            f'    <origin xyz="{pos[0]!r} {pos[1]!r} {pos[2]!r}" rpy="0 0 0"/>',
            f'    <axis xyz="{axis[0]} {axis[1]} {axis[2]}"/>',
            f'    <limit lower="{lo!r}" upper="{hi!r}" effort="{tau!r}" velocity="{vel!r}"/>',
            f'    <dynamics damping="{arm["damping"][i]!r}" friction="0"/></joint>',
            f'  <link name="{child}"><inertial><origin xyz="{com[0]!r} {com[1]!r} {com[2]!r}" rpy="0 0 0"/>',
            f'    <mass value="{m!r}"/><inertia ixx="{inertia[0]!r}" iyy="{inertia[1]!r}" izz="{inertia[2]!r}" '
            'ixy="0" ixz="0" iyz="0"/></inertial></link>',
        ]
        parent = child
    t = arm["tool"]
    lines += [f'  <joint name="tool_joint" type="fixed"><parent link="{parent}"/><child link="tool0"/>',
              f'    <origin xyz="{t[0]!r} {t[1]!r} {t[2]!r}" rpy="0 0 0"/></joint>', '  <link name="tool0"/>',
              "</robot>"]
    path = folder / f"{arm['name']}.urdf"
    path.write_text("\n".join(lines) + "\n")
    side = [f'[joints.{name}]\narmature_kgm2 = {a!r}\n' for (name, *_), a in zip(arm["joints"], arm["armature"],
                                                                                   strict=True)]
    path.with_suffix(".motorcap.toml").write_text("\n".join(side))
    return path


def mjcf(arm: dict = ARM, *, mass_scale: float = 1.0, frictionloss: tuple[float, ...] = (0.0, 0.0, 0.0),  # type: ignore[type-arg]
         timestep: float = 2.5e-4) -> str:
    """The arm as MJCF: masses and inertias times ``mass_scale``, joint ``frictionloss`` (N·m),
    motor actuators (gear 1, force range the torque limit), a site ``tool0`` at the tool."""
    body_open, body_close = [], []
    for i, ((name, axis, pos, rng, _, _), (m, com, inertia)) in enumerate(zip(arm["joints"], arm["links"],
                                                                             strict=True)):
        I = [mass_scale * x for x in inertia]
        body_open.append(
            f'<body name="link{i + 1}" pos="{pos[0]!r} {pos[1]!r} {pos[2]!r}">'
            f'<joint name="{name}" type="hinge" axis="{axis[0]} {axis[1]} {axis[2]}" range="{rng[0]} {rng[1]}" '
            f'armature="{arm["armature"][i]!r}" damping="{arm["damping"][i]!r}" '
            f'frictionloss="{frictionloss[i]!r}"/>'
            f'<inertial pos="{com[0]!r} {com[1]!r} {com[2]!r}" mass="{mass_scale * m!r}" '
            f'diaginertia="{I[0]!r} {I[1]!r} {I[2]!r}"/>')
        body_close.append("</body>")
    t = arm["tool"]
    site = f'<site name="tool0" pos="{t[0]!r} {t[1]!r} {t[2]!r}"/>'
    motors = "".join(f'<motor joint="{name}" gear="1" ctrllimited="true" ctrlrange="{-tau!r} {tau!r}"/>'
                     for name, _, _, _, tau, _ in arm["joints"])
    return (f'<mujoco model="{arm["name"]}"><compiler angle="degree"/>'
            f'<option timestep="{timestep!r}" integrator="implicitfast" gravity="0 0 -9.81"/>'
            f'<worldbody>{"".join(body_open)}{site}{"".join(body_close)}</worldbody>'
            f'<actuator>{motors}</actuator></mujoco>')


def _hermite5(t: np.ndarray, ts: np.ndarray, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> tuple[np.ndarray, ...]:
    """Quintic Hermite interpolation of samples (positions, velocities, accelerations at ``ts``)."""
    i = np.clip(np.searchsorted(ts, t, side="right") - 1, 0, len(ts) - 2)
    h = (ts[i + 1] - ts[i])[:, None]
    x = ((t - ts[i])[:, None]) / h
    p0, p1, v0, v1, a0, a1 = q[i], q[i + 1], qd[i] * h, qd[i + 1] * h, qdd[i] * h**2, qdd[i + 1] * h**2
    c3 = 10 * (p1 - p0) - 6 * v0 - 4 * v1 - 1.5 * a0 + 0.5 * a1
    c4 = -15 * (p1 - p0) + 8 * v0 + 7 * v1 + 1.5 * a0 - a1
    c5 = 6 * (p1 - p0) - 3 * v0 - 3 * v1 - 0.5 * a0 + 0.5 * a1
    pos = p0 + v0 * x + 0.5 * a0 * x**2 + c3 * x**3 + c4 * x**4 + c5 * x**5
    vel = (v0 + a0 * x + 3 * c3 * x**2 + 4 * c4 * x**3 + 5 * c5 * x**4) / h
    acc = (a0 + 6 * c3 * x + 12 * c4 * x**2 + 20 * c5 * x**3) / h**2
    return pos, vel, acc


@dataclass
class Run:
    """What the stand-in did: servo ticks ``t`` (plan clock, s), measured and reference
    positions at each tick (k, 3), and per trial the true error at G (N, 3) m."""

    t: np.ndarray
    measured: np.ndarray
    reference: np.ndarray
    true_d: np.ndarray
    trial_ids: list[int] = field(default_factory=list)


def run_plan(plan_dir: Path, *, mass_error: float, frictionloss: tuple[float, ...], servo_rate: float,
             noise_rad: float = 0.0, quantization_rad: float = 0.0, seed: int = 0, timestep: float = 2.5e-4,
             until_s: float | None = None, arm: dict = ARM) -> Run:  # type: ignore[type-arg]
    """Run the plan in ``plan_dir`` on the MuJoCo arm (see the module docstring)."""
    import mujoco

    plan = json.loads((plan_dir / "plan.json").read_text())
    names = plan["joint_names"]
    assert names == [j[0] for j in arm["joints"]], names
    data = np.genfromtxt(plan_dir / "trajectories.csv", delimiter=",", names=True)
    ts = data["t_s"]
    q_s = np.stack([data[f"q_{n}_rad"] for n in names], axis=-1)
    qd_s = np.stack([data[f"qd_{n}_rad_s"] for n in names], axis=-1)
    qdd_s = np.stack([data[f"qdd_{n}_rad_s2"] for n in names], axis=-1)
    kp = np.array(plan["controller"]["kp"])
    kv = np.array(plan["controller"]["kv"])
    actual = mujoco.MjModel.from_xml_string(mjcf(arm, mass_scale=1 + mass_error, frictionloss=frictionloss,
                                                 timestep=timestep))
    nominal = mujoco.MjModel.from_xml_string(mjcf(arm, timestep=timestep))
    da, dn = mujoco.MjData(actual), mujoco.MjData(nominal)
    site = mujoco.mj_name2id(actual, mujoco.mjtObj.mjOBJ_SITE, "tool0")
    period = 1.0 / servo_rate
    substeps = round(period / timestep)
    assert abs(substeps * timestep - period) < 1e-12, "the servo period must be a whole number of physics steps"
    end = float(ts[-1]) if until_s is None else until_s
    ticks = np.arange(int(np.floor(end / period)) + 1) * period
    ref, ref_v, ref_a = _hermite5(ticks, ts, q_s, qd_s, qdd_s)
    rng = np.random.default_rng(seed)
    # start at rest where the servo holds the arm at the first reference (a few seconds of settling)
    da.qpos[:] = ref[0]
    mujoco.mj_forward(actual, da)
    measured = np.zeros((ticks.size, 3))
    tau_lim = np.array([j[4] for j in arm["joints"]])

    def encoder() -> np.ndarray:
        q = da.qpos.copy() + (rng.normal(0.0, noise_rad, 3) if noise_rad > 0 else 0.0)
        return np.round(q / quantization_rad) * quantization_rad if quantization_rad > 0 else q

    def feedforward(q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        dn.qpos[:], dn.qvel[:], dn.qacc[:] = q, v, a
        mujoco.mj_inverse(nominal, dn)
        return dn.qfrc_inverse.copy()

    # settle 3 s at the first reference, the clock held at -3 s
    prev = encoder()
    hold = feedforward(ref[0], np.zeros(3), np.zeros(3))
    for _ in range(int(3.0 * servo_rate)):
        q_m = encoder()
        v_m = (q_m - prev) / period
        prev = q_m
        da.ctrl[:] = np.clip(hold + kp * (ref[0] - q_m) - kv * v_m, -tau_lim, tau_lim)
        for _ in range(substeps):
            mujoco.mj_step(actual, da)
    site_t, site_p = [0.0], [da.qpos.copy()]
    t_sim = 0.0
    for k in range(ticks.size):
        q_m = encoder()
        v_m = (q_m - prev) / period
        prev = q_m
        measured[k] = q_m
        tau = feedforward(ref[k], ref_v[k], ref_a[k]) + kp * (ref[k] - q_m) + kv * (ref_v[k] - v_m)
        da.ctrl[:] = np.clip(tau, -tau_lim, tau_lim)
        for _ in range(substeps):
            mujoco.mj_step(actual, da)
            t_sim += timestep
            site_t.append(t_sim)
            site_p.append(da.qpos.copy())  # (after mj_step, site_xpos is still that of the step's start)
    st, qs = np.array(site_t), np.array(site_p)

    def site_at(q: np.ndarray) -> np.ndarray:
        dn.qpos[:] = q
        mujoco.mj_kinematics(nominal, dn)
        return dn.site_xpos[site].copy()

    # the truth at each trial's t_G: the site at the joint positions interpolated between physics steps
    p_goal = site_at(np.asarray(plan["task"]["q_goal"]))
    true_d, ids = [], []
    for tr in plan["trials"]:
        if tr["t_g_s"] + 0.01 > st[-1]:
            continue
        true_d.append(site_at(np.array([np.interp(tr["t_g_s"], st, qs[:, j]) for j in range(3)])) - p_goal)
        ids.append(int(tr["id"]))
    return Run(ticks, measured, ref, np.array(true_d), ids)


def write_bag(path: Path, run: Run, *, storage: str = "mcap", distro: str = "jazzy", clock_offset_ns: int,
              joint_state_every: int = 1, controller_every: int = 10, drop: float = 0.01, duplicate: float = 0.005,
              seed: int = 1, controller: bool = True, extra_joint: bool = True, jitter_s: float = 0.0,
              names: tuple[str, ...] = tuple(j[0] for j in ARM["joints"])) -> Path:
    """Record the run as ros2 bag would: ``/joint_states`` every ``joint_state_every`` ticks and
    the controller's state every ``controller_every`` ticks, stamped ``t + clock_offset`` (the
    joint states' stamps off by a normal ``jitter_s``, as a driver's stamps are)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY if distro == "jazzy" else Stores.ROS2_HUMBLE)
    if controller:
        fields = ("reference", "feedback", "error", "output") if distro == "jazzy" else ("desired", "actual", "error")
        text = "std_msgs/Header header\nstring[] joint_names\n" + "".join(
            f"trajectory_msgs/JointTrajectoryPoint {f}\n" for f in fields)
        store.register(get_types_from_msg(text, "control_msgs/msg/JointTrajectoryControllerState"))
    T = store.types
    rng = np.random.default_rng(seed)
    order = [2, 0, 1]  # another order than the plan's
    js_names = [names[i] for i in order] + (["gripper_finger_joint"] if extra_joint else [])

    def stamp(t: float, jitter: float = 0.0) -> object:
        ns = clock_offset_ns + round((t + jitter) * 1e9)
        return T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)

    def point(q: np.ndarray) -> object:
        return T["trajectory_msgs/msg/JointTrajectoryPoint"](
            positions=np.asarray(q, dtype=np.float64), velocities=np.zeros(0), accelerations=np.zeros(0),
            effort=np.zeros(0), time_from_start=T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0))

    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=9, storage_plugin=plugin) as w:
        cj = w.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=store)
        cc = (w.add_connection("/arm_controller/controller_state", "control_msgs/msg/JointTrajectoryControllerState",
                               typestore=store) if controller else None)
        for k, t in enumerate(run.t):
            log_ns = clock_offset_ns + round(t * 1e9) + 150_000  # received 0.15 ms after the stamp
            if k % joint_state_every == 0 and rng.random() >= drop:
                pos = np.r_[run.measured[k][order], [0.01] if extra_joint else []]
                msg = T["sensor_msgs/msg/JointState"](
                    header=T["std_msgs/msg/Header"](stamp=stamp(t, rng.normal(0.0, jitter_s) if jitter_s else 0.0),
                                                    frame_id=""), name=js_names, position=pos,
                    velocity=np.zeros(0), effort=np.zeros(0))
                raw = store.serialize_cdr(msg, "sensor_msgs/msg/JointState")
                w.write(cj, log_ns, raw)
                if rng.random() < duplicate:
                    w.write(cj, log_ns + 1000, raw)
            if cc is not None and k % controller_every == 0:
                pts = {"reference": run.reference[k], "feedback": run.measured[k],
                       "error": run.reference[k] - run.measured[k], "output": np.zeros(3),
                       "desired": run.reference[k], "actual": run.measured[k]}
                msg = T["control_msgs/msg/JointTrajectoryControllerState"](
                    header=T["std_msgs/msg/Header"](stamp=stamp(t), frame_id=""), joint_names=list(names),
                    **{f: point(pts[f]) for f in fields})
                w.write(cc, log_ns, store.serialize_cdr(msg, "control_msgs/msg/JointTrajectoryControllerState"))
    return path
