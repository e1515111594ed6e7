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


def test_a_stiff_light_joint_is_integrated_by_rosenbrock_and_matches_dop853(puma):
    """Joint 5 without its rotor (6.4e-4 kg·m²) and with 60 N·m·s of damping decays in 11 µs:
    RK4 would need 41 steps per 1 ms tick, so every tick is 32 Rosenbrock steps instead (64
    plant evaluations, not 164), within 2e-6 of scipy's adaptive DOP853 on Pinocchio's plant."""
    B = np.array([j.viscous for j in puma.joints])
    B[4] = 60.0
    arm = np.array(puma.chain.armature)
    arm[4] = 0.0
    stiff = puma.replace(joints=tuple(dataclasses.replace(j, viscous=float(b), motor_inertia=j.motor_inertia * (a > 0))
                                      for j, b, a in zip(puma.joints, B, arm, strict=True)))
    assert np.allclose(stiff.chain.armature, arm)
    task = reaching_task(stiff, stiff.configuration("qg"), [2.0 * INCH])
    ctrl = default_controller(stiff, task.q_goal)
    row = closed_loop_trials(stiff, task, [-0.01], speeds_grid(task, [0.3]), controller=ctrl).iloc[0]
    assert (row["substeps"], row["stiff_substeps"]) == (1, 32) and not row["saturated"]
    assert abs(task.theta_diff[0][4]) > 0.03  # the stiff joint moves
    q = run_trial(-0.01, task.q_pre[0], task.theta_diff[0], 0.3, ctrl.kp, ctrl.kv, stiff.torque_limits, viscous=B,
                  armature=arm)
    d_ref = stiff.with_mass_error(-0.01).forward_kinematics(q).position - stiff.forward_kinematics(task.q_goal).position
    d = row[["dx_m", "dy_m", "dz_m"]].to_numpy(dtype=float)
    rel = np.abs(d - d_ref)[[0, 2]] / np.abs(d_ref)[[0, 2]]
    assert rel.max() < 5e-6, rel
