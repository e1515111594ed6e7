"""A plan's folder: what the arm runs and what ingestion and identification read back.

* ``trajectories.csv``: the sampled reference, ``trial, t_s, q_<joint>_rad, qd_<joint>_rad_s,
  qdd_<joint>_rad_s2`` (``trial`` is -1 on the moves between trials);
* ``plan.json``: the robot, joints, end-effector, direction, rates, controller, task, every
  trial's times (move-in, rest, motion, S, G, E, end of dwell) and predicted errors at G, and
  the reference's segments (the plan rebuilt exactly from it);
* ``plan.mcap``: a rosbag2 (MCAP) with one ``trajectory_msgs/msg/JointTrajectory`` per trial
  on ``/motorcap/plan``;
* ``goals/trial_NNN.json``: each trial as a ``control_msgs/action/FollowJointTrajectory`` goal.

A trial's trajectory starts after the previous trial's dwell (at the arm's position then):
its move-in, rest, trapezoid and dwell, with ``time_from_start`` counted from that instant.
The folder is written atomically (staged beside it, then renamed); the same plan gives the
same bytes.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from motorcap._io import atomic_write_text, input_problem, staged_folder
from motorcap.exceptions import TableError
from motorcap.experiment import ros
from motorcap.experiment.plan import Plan, plan_from_json, plan_to_json

FloatArray = np.ndarray


def trial_points(plan: Plan, k: int) -> tuple[float, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Trial ``k``'s trajectory: its start on the plan clock (s), and the samples after it up to
    its dwell's end: ``time_from_start`` (m,) s, positions, velocities, accelerations (m, n)."""
    tr = plan.trials[k]
    t = plan.sample_times()
    sel = t[(t > tr.t_move_s + 1e-12) & (t <= tr.t_end_s + 1e-12)]
    q, qd, qdd = plan.reference(sel)
    return tr.t_move_s, sel - tr.t_move_s, q, qd, qdd


def write_plan(plan: Plan, out: str | Path, *, force: bool = False) -> Path:
    """Write the plan folder ``out`` (see the module docstring); ``force`` replaces one that an
    earlier ``motorcap experiment plan`` wrote."""
    out = Path(out)
    with staged_folder(out, force) as tmp:
        atomic_write_text(tmp / "trajectories.csv", plan.samples().to_csv(index=False, float_format="%.17g"))
        atomic_write_text(tmp / "plan.json", json.dumps(plan_to_json(plan), indent=1) + "\n")
        (tmp / "goals").mkdir()
        trajectories = []
        for k in range(len(plan.trials)):
            stamp, t, q, qd, qdd = trial_points(plan, k)
            trajectories.append((stamp, t, q, qd, qdd))
            atomic_write_text(tmp / "goals" / f"trial_{k:03d}.json",
                              json.dumps(ros.goal_json(plan.joint_names, t, q, qd, qdd)) + "\n")
        ros.write_plan_bag(tmp / "plan.mcap", plan.joint_names, trajectories)
    return out


def read_plan(folder: str | Path) -> Plan:
    """The plan in ``folder`` (its ``plan.json``), or in the ``plan.json`` file given."""
    path = Path(folder)
    path = path / "plan.json" if path.is_dir() else path
    problem = input_problem(path)
    if problem:
        raise TableError(str(path), f"{problem}; --plan names the folder `motorcap experiment plan` wrote")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise TableError(str(path), f"not valid JSON ({exc}); write the plan anew") from None
    return plan_from_json(data, str(path))
