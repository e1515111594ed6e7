"""The closed-loop plant against an independent reference (tests/reference_servo.py: Pinocchio's
plant, scipy's DOP853 at rtol 1e-10 between ticks, the servo law written from its description).

With the PUMA's friction, the default settings are within 0.1 % in d_x and d_z of the reference
on unsaturated trials (including the friction-sensitive δ = -0.2 %, D = 2 in, T_mt = 0.2 s) and
within 0.5 % on a saturated one; without friction within 1e-6."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from motorcap.control.controller import default_controller
from motorcap.task import reaching_task
from motorcap.trials.closed_loop import closed_loop_trials
from motorcap.trials.quasi_static import speeds_grid
from motorcap.units import INCH

pytest.importorskip("pinocchio")
from tests.reference_servo import run_trial

pytestmark = pytest.mark.slow

CASES = [  # (δ, D in, T_mt s, bound)
    (-0.002, 2.0, 0.2, 1e-3),
    (-0.01, 2.0, 0.3, 1e-3),
    (-0.002, 16.0, 0.3, 5e-3),  # torque-saturated
]


def _errors(robot, delta, D_in, T, friction=True):
    task = reaching_task(robot, robot.configuration("qg"), [D_in * INCH])
    ctrl = default_controller(robot, task.q_goal)
    row = closed_loop_trials(robot, task, [delta], speeds_grid(task, [T]), controller=ctrl).iloc[0]
    q = run_trial(delta, task.q_pre[0], task.theta_diff[0], T, ctrl.kp, ctrl.kv, robot.torque_limits,
                  friction=friction)
    d_ref = robot.with_mass_error(delta).forward_kinematics(q).position - robot.forward_kinematics(task.q_goal).position
    return row, row[["dx_m", "dy_m", "dz_m"]].to_numpy(dtype=float), d_ref


@pytest.mark.parametrize(("delta", "D_in", "T", "bound"), CASES)
def test_default_closed_loop_with_friction_matches_dop853(puma, delta, D_in, T, bound):
    row, d, d_ref = _errors(puma, delta, D_in, T)
    assert bool(row["saturated"]) == (bound > 1e-3)
    rel = np.abs(d - d_ref)[[0, 2]] / np.abs(d_ref)[[0, 2]]
    assert rel.max() < bound, rel


def test_without_friction_matches_dop853_to_1e_6(puma):
    frictionless = puma.replace(joints=tuple(dataclasses.replace(j, viscous=0.0, coulomb_pos=0.0, coulomb_neg=0.0)
                                             for j in puma.joints))
    _, d, d_ref = _errors(frictionless, -0.01, 4.0, 0.3, friction=False)
    assert np.abs(d - d_ref).max() / np.abs(d_ref).max() < 1e-6
