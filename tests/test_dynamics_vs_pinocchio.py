"""Dynamics and kinematics against Pinocchio at 1000 random states, <= 1e-10 relative."""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import ARM6, DATA, pin_puma, pin_urdf, random_states

pin = pytest.importorskip("pinocchio")
N_STATES = 1000
RTOL = 1e-10


def rel_err(a: np.ndarray, b: np.ndarray) -> float:
    """Largest error relative to the largest magnitude of the reference, per state."""
    a, b = np.asarray(a), np.asarray(b)
    axes = tuple(range(1, a.ndim))
    scale = np.maximum(np.abs(b).max(axis=axes), 1e-300)
    return float((np.abs(a - b).max(axis=axes) / scale).max())


def pin_reference(model, fid, q, qd, qdd):
    data = model.createData()
    out = {k: [] for k in ("tau", "M", "g", "h", "J", "p", "R", "qdd")}
    for qi, vi, ai in zip(q, qd, qdd, strict=True):
        out["tau"].append(pin.rnea(model, data, qi, vi, ai).copy())
        M = pin.crba(model, data, qi)
        out["M"].append(np.triu(M) + np.triu(M, 1).T)
        out["g"].append(pin.computeGeneralizedGravity(model, data, qi).copy())
        out["h"].append(pin.nonLinearEffects(model, data, qi, vi).copy() - out["g"][-1])
        out["qdd"].append(pin.aba(model, data, qi, vi, out["tau"][-1] * 0.5 + 3.0).copy())
        pin.computeJointJacobians(model, data, qi)
        pin.updateFramePlacements(model, data)
        out["J"].append(pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED).copy())
        out["p"].append(data.oMf[fid].translation.copy())
        out["R"].append(data.oMf[fid].rotation.copy())
    return {k: np.array(v) for k, v in out.items()}


@pytest.fixture(scope="module", params=["puma560", "arm6"])
def case(request, puma, arm6):
    if request.param == "puma560":
        robot, (model, fid) = puma, pin_puma()
    else:
        robot, (model, fid) = arm6, pin_urdf(ARM6, arm6)
    q, qd, qdd = random_states(robot, N_STATES, seed=1)
    return robot, q, qd, qdd, pin_reference(model, fid, q, qd, qdd)


def test_inverse_dynamics(case):
    robot, q, qd, qdd, ref = case
    tau = robot.inverse_dynamics(q, qd, qdd, friction=False)
    assert tau.shape == (N_STATES, robot.dof)
    assert rel_err(tau, ref["tau"]) <= RTOL


def test_mass_matrix(case):
    robot, q, _, _, ref = case
    assert rel_err(robot.mass_matrix(q), ref["M"]) <= RTOL


def test_gravity_and_velocity_products(case):
    robot, q, qd, _, ref = case
    assert rel_err(robot.gravity_torques(q), ref["g"]) <= RTOL
    assert rel_err(robot.velocity_product_torques(q, qd), ref["h"]) <= RTOL


def test_forward_dynamics(case):
    robot, q, qd, _, ref = case
    tau_in = 0.5 * ref["tau"] + 3.0  # what pin.aba was given
    assert rel_err(robot.forward_dynamics(q, qd, tau_in, friction=False), ref["qdd"]) <= 1e-9


def test_kinematics(case):
    robot, q, _, _, ref = case
    pose = robot.forward_kinematics(q)
    assert rel_err(pose.position, ref["p"]) <= RTOL
    assert np.abs(pose.rotation - ref["R"]).max() <= RTOL
    assert rel_err(robot.jacobian(q), ref["J"]) <= RTOL


def test_side_branch_is_locked_like_pinocchio_reduced_model(tmp_path):
    """A finger on a side branch (moving joint off the chain to tool0) is locked at 0:
    the dynamics equal Pinocchio's reduced model with that joint locked."""
    import motorcap

    text = ARM6.read_text().replace("</robot>", """
  <link name="finger"><inertial><origin xyz="0.01 0.02 0.01"/><mass value="0.3"/>
    <inertia ixx="0.0002" iyy="0.0003" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="finger_joint" type="prismatic"><parent link="l6"/><child link="finger"/>
    <origin xyz="0.03 0 0.02" rpy="0 0.4 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.2"/></joint>
</robot>""")
    path = tmp_path / "arm6_finger.urdf"
    path.write_text(text)
    robot = motorcap.load_robot(path, end_effector="tool0")
    assert robot.dof == 6 and any("finger_joint" in note for note in robot.notes)
    full = pin.buildModelFromUrdf(str(path))
    reduced = pin.buildReducedModel(full, [full.getJointId("finger_joint")], pin.neutral(full))
    reduced.gravity.linear = np.array(robot.gravity)
    data = reduced.createData()
    q, qd, qdd = random_states(robot, 50, seed=2)
    tau = robot.inverse_dynamics(q, qd, qdd, friction=False, motor_inertia=False)
    for i in range(50):
        ref = pin.rnea(reduced, data, q[i], qd[i], qdd[i])
        assert np.abs(tau[i] - ref).max() <= RTOL * np.abs(ref).max()


def test_continuous_joint_is_unlimited(tmp_path):
    import motorcap

    text = (DATA / "planar2.urdf").read_text().replace(
        '<joint name="elbow" type="revolute">', '<joint name="elbow" type="continuous">').replace(
        '<limit lower="-3.1" upper="3.1" effort="100" velocity="3"/>', '<limit effort="100" velocity="3"/>')
    path = tmp_path / "p.urdf"
    path.write_text(text)
    robot = motorcap.load_robot(path)
    assert robot.joints[1].lower == -np.inf and robot.joints[1].upper == np.inf
    assert robot.joints[1].torque_limit == 100


def test_dh_errors_leave_nothing_to_fold(puma):
    """Off-nominal twists and lengths fold nothing: the general generated code against
    Pinocchio's model of the same DH table, on 37 states (not a whole number of lanes)."""
    from motorcap.robots.dh import with_dh_error

    robot = with_dh_error(puma, a=np.full(6, 1e-3), alpha=np.full(6, 1e-3))
    model, fid = pin_puma(da_m=1e-3, dalpha_rad=1e-3)
    q, qd, qdd = random_states(robot, 37, seed=4)
    ref = pin_reference(model, fid, q, qd, qdd)
    assert rel_err(robot.inverse_dynamics(q, qd, qdd, friction=False), ref["tau"]) <= RTOL
    assert rel_err(robot.mass_matrix(q), ref["M"]) <= RTOL
    assert rel_err(robot.forward_dynamics(q, qd, 0.5 * ref["tau"] + 3.0, friction=False), ref["qdd"]) <= 1e-9
    assert rel_err(robot.forward_kinematics(q).position, ref["p"]) <= RTOL


@pytest.mark.parametrize("gravity, motor_inertia", [(False, True), (True, False), (False, False)])
def test_gravity_and_motor_inertia_switches(puma, gravity, motor_inertia):
    """``gravity=False`` and ``motor_inertia=False`` zero parameters of the same compiled code:
    against Pinocchio with zero gravity / zero armature."""
    model, fid = pin_puma()
    if not gravity:
        model.gravity.linear = np.zeros(3)
    if not motor_inertia:
        model.armature = np.zeros(6)
    q, qd, qdd = random_states(puma, 101, seed=5)
    ref = pin_reference(model, fid, q, qd, qdd)
    kw = {"gravity": gravity, "motor_inertia": motor_inertia, "friction": False}
    assert rel_err(puma.inverse_dynamics(q, qd, qdd, **kw), ref["tau"]) <= RTOL
    assert rel_err(puma.forward_dynamics(q, qd, 0.5 * ref["tau"] + 3.0, **kw), ref["qdd"]) <= 1e-9
    assert rel_err(puma.mass_matrix(q, motor_inertia=motor_inertia), ref["M"]) <= RTOL


def test_friction_in_newton_euler_is_the_law_over_pinocchio(puma):
    """τ with friction (computed inside the Newton-Euler kernel) = Pinocchio's rigid-body τ +
    viscous qd + Coulomb by the sign of qd, per joint (the law written out here); forward
    dynamics, which subtracts friction before ABA, inverts it."""
    q, qd, qdd = random_states(puma, 200, seed=6)
    qd[0, 2] = 0.0  # at rest: no Coulomb
    c = puma.chain
    coul = np.where(qd > 0, c.coulomb_pos, np.where(qd < 0, c.coulomb_neg, 0.0))
    model, fid = pin_puma()
    rigid = pin_reference(model, fid, q, qd, qdd)["tau"]
    tau = puma.inverse_dynamics(q, qd, qdd)
    assert rel_err(tau, rigid + c.viscous * qd + coul) <= RTOL
    assert coul[0, 2] == 0.0 and np.all(coul[1:] != 0.0)
    np.testing.assert_allclose(puma.friction_torques(qd), c.viscous * qd + coul, rtol=1e-15, atol=0)
    assert rel_err(puma.forward_dynamics(q, qd, tau), qdd) <= 1e-9
