"""What held-out published URDF arms showed, each fixed and held here: the chooser and the task
agree on a redundant arm, rounded angles in a planar arm, a wrist named like a gripper, a target
the arm cannot hold against gravity, vendor extension prefixes, planar (mobile-base) joints."""

from __future__ import annotations

import numpy as np
import pytest

import motorcap
from motorcap.cli import main
from motorcap.task import choose_task, holds_at_rest

ROOT = motorcap.robots._package_data_root("example-robot-data")
needs_erd = pytest.mark.skipif(ROOT is None, reason="example-robot-data is not installed")


@needs_erd
@pytest.mark.parametrize("path", ["hextilt_description/urdf/hextilt_flying_arm_5.urdf",
                                  "borinot_description/urdf/borinot_flying_arm_2.urdf"])
def test_the_task_motorcap_chooses_is_one_it_builds(path, tmp_path, capsys):
    """hextilt: a redundant arm whose chooser (IK from G) and task (stepping out from the previous
    start) disagreed; borinot: rounded rpy (1.5708) tilt its plane by 7e-6 rad, off every axis."""
    assert ROOT is not None
    assert main(["trials", str(ROOT / path), "--out", str(tmp_path / "t.csv")]) == 0, capsys.readouterr().err


@needs_erd
def test_a_tilted_plane_gets_the_in_plane_direction():
    assert ROOT is not None
    robot = motorcap.load_robot(ROOT / "borinot_description/urdf/borinot_flying_arm_2.urdf")
    task = choose_task(robot).task
    n = motorcap.task.plane_normal(robot)
    assert n is not None and abs(float(task.direction @ n)) < 1e-12  # exactly in the arm's plane
    assert max(abs(task.direction)) > 1 - 1e-8  # and within 1e-4 rad of the axis it was named by


@needs_erd
def test_a_wrist_named_like_a_gripper_is_part_of_the_arm():
    assert ROOT is not None
    robot = motorcap.load_robot(ROOT / "alex_description/urdf/alex_nub_hands.urdf")
    assert "LeftGripperYaw" in robot.joint_names


@needs_erd
def test_the_chosen_target_holds_against_gravity():
    assert ROOT is not None
    robot = motorcap.load_robot(ROOT / "pr2_description/urdf/pr2.urdf")
    task = choose_task(robot).task
    assert bool(holds_at_rest(robot, task.q_goal))
    assert np.all(np.abs(robot.gravity_torques(task.q_goal)) <= robot.torque_limits)


def test_undeclared_vendor_prefixes_and_planar_bases_load(tmp_path):
    text = """<?xml version="1.0"?>
<robot name="vendor">
  <link name="world"/>
  <joint name="base_planar" type="planar"><parent link="world"/><child link="base"/></joint>
  <link name="base" drake:visual_only="true"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="10" velocity="2"/><drake:rotor_inertia value="0.1"/></joint>
  <link name="l1"><inertial><origin xyz="0.1 0 0"/><mass value="1"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.3 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="10" velocity="2"/></joint>
  <link name="l2"><inertial><origin xyz="0.1 0 0"/><mass value="0.5"/>
    <inertia ixx="0.005" iyy="0.005" izz="0.005" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="tip" type="fixed"><parent link="l2"/><child link="tool0"/><origin xyz="0.25 0 0"/></joint>
  <link name="tool0"/>
</robot>"""
    path = tmp_path / "vendor.urdf"
    path.write_text(text)
    robot = motorcap.load_robot(path)
    assert robot.joint_names == ("j1", "j2") and robot.end_effector.name == "tool0"
    assert any("planar joint 'base_planar' (a mobile base) is held fixed" in n for n in robot.notes)
    np.testing.assert_allclose(robot.forward_kinematics(np.zeros(2)).position, [0.55, 0, 0], atol=1e-15)
