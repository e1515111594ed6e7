"""Robot models: independent PUMA figures, physical properties, model errors, immutability."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import motorcap
from motorcap.dynamics.kinematics import joint_frames
from tests.conftest import ARM6, pin_puma, puma_table, random_states

RAD = np.pi / 180


def test_puma_reference_figures(puma):
    """docs/method.md §14: end-effector at qz and qn, gravity at qn (4 significant digits given)."""
    fk = puma.forward_kinematics
    np.testing.assert_allclose(fk(puma.configuration("qz")).position, [0.4521, -0.1500, 1.1036], atol=6e-5)
    np.testing.assert_allclose(fk(puma.configuration("qn")).position, [0.5963, -0.1500, 0.6575], atol=6e-5)
    np.testing.assert_allclose(puma.gravity_torques(puma.configuration("qn")), [0, 31.64, 6.04, 0, 0.028, 0],
                               atol=6e-3)
    np.testing.assert_allclose(fk(puma.configuration("qg")).position, [0.570, -0.150, 1.170], atol=6e-4)


def test_puma_base_height_is_the_cited_pedestal(puma):
    """d1 = 26.45 in = 0.67183 m (Corke's Puma560.py); at qz the arm stands up, so FK is the
    closed form [a2 + a3, -d3, d1 + d4] to round-off."""
    d = [j["d_m"] for j in puma_table()["joints"]]
    a = [j["a_m"] for j in puma_table()["joints"]]
    assert d[0] == pytest.approx(26.45 * 0.0254, abs=1e-12)
    np.testing.assert_allclose(puma.forward_kinematics(puma.configuration("qz")).position,
                               [a[1] + a[2], -d[2], d[0] + d[3]], atol=1e-12)
    np.testing.assert_allclose(puma.forward_kinematics(puma.configuration("qz")).position,
                               [0.4521, -0.15005, 1.10363], atol=1e-12)


def test_puma_drive_data_joint_side(puma):
    rows = puma_table()["joints"]
    G = np.array([r["gear_ratio"] for r in rows])
    np.testing.assert_allclose(puma.armature, G**2 * 200e-6 * np.r_[1, 1, 1, 33 / 200, 33 / 200, 33 / 200])
    qd = np.array([1.0, -1.0, 0.5, -0.5, 0.0, 2.0])
    B = np.array([r["viscous_motor_nms"] for r in rows])
    Tc = np.array([r["coulomb_motor_nm"] for r in rows])
    coul = np.abs(G) * np.where(qd > 0, Tc[:, 0], np.where(qd < 0, Tc[:, 1], 0.0))
    np.testing.assert_allclose(puma.friction_torques(qd), G**2 * B * qd + coul, rtol=1e-14)
    assert puma.friction_torques(qd)[4] == 0.0  # at rest: no Coulomb, not a random sign


def test_switches_add_their_terms(arm6):
    q, qd, qdd = random_states(arm6, 50, seed=3)
    full = arm6.inverse_dynamics(q, qd, qdd)
    no_fric = arm6.inverse_dynamics(q, qd, qdd, friction=False)
    np.testing.assert_allclose(full - no_fric, arm6.friction_torques(qd), atol=1e-12)
    no_arm = arm6.inverse_dynamics(q, qd, qdd, friction=False, motor_inertia=False)
    np.testing.assert_allclose(no_fric - no_arm, arm6.armature * qdd, atol=1e-12)
    no_g = arm6.inverse_dynamics(q, qd, qdd, friction=False, gravity=False)
    np.testing.assert_allclose(no_fric - no_g, arm6.gravity_torques(q), atol=1e-12)
    # tau = M qdd + h + g + F
    M = arm6.mass_matrix(q)
    rebuilt = (np.einsum("bij,bj->bi", M, qdd) + arm6.velocity_product_torques(q, qd) + arm6.gravity_torques(q)
               + arm6.friction_torques(qd))
    np.testing.assert_allclose(full, rebuilt, rtol=1e-11, atol=1e-11)


def test_forward_dynamics_inverts_inverse_dynamics_with_friction(puma):
    q, qd, qdd = random_states(puma, 200, seed=4)
    tau = puma.inverse_dynamics(q, qd, qdd)
    np.testing.assert_allclose(puma.forward_dynamics(q, qd, tau), qdd, rtol=1e-9, atol=1e-9)


def test_forward_dynamics_options_against_the_mass_matrix(arm6):
    """Without gravity or motor inertia: qdd = M⁻¹ (τ - h) with the composite-body M."""
    q, qd, qdd = random_states(arm6, 50, seed=6)
    tau = 10.0 * qdd
    M = arm6.mass_matrix(q, motor_inertia=False)
    want = np.linalg.solve(M, (tau - arm6.velocity_product_torques(q, qd))[..., None])[..., 0]
    got = arm6.forward_dynamics(q, qd, tau, gravity=False, motor_inertia=False, friction=False)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)


def test_forward_dynamics_refuses_a_massless_chain_end(puma):
    tip = puma.links[-1]
    bare = puma.replace(links=(*puma.links[:-1], dataclasses.replace(tip, mass=0.0, inertia=np.zeros((3, 3)))))
    with pytest.raises(motorcap.InvalidParameterError, match="not positive definite"):
        bare.forward_dynamics(np.zeros(6), np.zeros(6), np.zeros(6), motor_inertia=False)


@pytest.mark.parametrize("name", ["puma", "arm6"])
def test_mass_matrix_symmetric_positive_definite(name, request):
    robot = request.getfixturevalue(name)
    q, _, _ = random_states(robot, 1000, seed=5)
    M = robot.mass_matrix(q)
    np.testing.assert_array_equal(M, np.swapaxes(M, -1, -2))
    assert np.linalg.eigvalsh(M).min() > 0


def _rotvec(R):
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(R).as_rotvec()


@pytest.mark.parametrize("name", ["puma", "arm6", "puma_link3"])
def test_jacobian_equals_finite_differences(name, request):
    """The generated Jacobian kernel against central differences of the frames kernel's pose;
    an end-effector part way along the chain (``link3``) moves with no joint after it."""
    robot = (motorcap.load_robot("puma560", end_effector="link3") if name == "puma_link3"
             else request.getfixturevalue(name))
    q, _, _ = random_states(robot, 20, seed=6)
    J = robot.jacobian(q)
    h = 1e-6
    for k in range(robot.dof):
        dq = np.zeros(robot.dof)
        dq[k] = h
        plus, minus = robot.forward_kinematics(q + dq), robot.forward_kinematics(q - dq)
        lin = (plus.position - minus.position) / (2 * h)
        ang = _rotvec(plus.rotation @ np.swapaxes(minus.rotation, -1, -2)) / (2 * h)
        np.testing.assert_allclose(J[:, :3, k], lin, atol=1e-8)
        np.testing.assert_allclose(J[:, 3:, k], ang, atol=1e-8)
    if name == "puma_link3":
        assert np.all(J[:, :, 3:] == 0.0) and np.all(np.abs(J[:, :, :3]).max(axis=(0, 1)) > 0.1)


def test_velocity_products_are_quadratic_and_vanish_at_rest(puma):
    q, qd, _ = random_states(puma, 100, seed=7)
    h = puma.velocity_product_torques(q, qd)
    np.testing.assert_allclose(puma.velocity_product_torques(q, 3.0 * qd), 9.0 * h, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(puma.velocity_product_torques(q, 0 * qd), 0.0)


@pytest.mark.parametrize("delta", [-0.01, -0.006, -0.002, 0.05])
def test_mass_error_oracle(puma, delta):
    """docs/method.md §10: ΔG = δ g and Δh = δ h to round-off; motor inertia and friction unchanged."""
    actual = puma.with_mass_error(delta)
    q, qd, _ = random_states(puma, 500, seed=8)
    g, h = puma.gravity_torques(q), puma.velocity_product_torques(q, qd)
    scale_g, scale_h = np.abs(g).max(), np.abs(h).max()
    assert np.abs(actual.gravity_torques(q) - g - delta * g).max() <= 1e-14 * scale_g
    assert np.abs(actual.velocity_product_torques(q, qd) - h - delta * h).max() <= 1e-14 * scale_h
    np.testing.assert_array_equal(actual.armature, puma.armature)
    np.testing.assert_array_equal(actual.friction_torques(qd), puma.friction_torques(qd))
    np.testing.assert_array_equal(actual.masses, puma.masses * (1 + delta))
    for a, m in zip(actual.links, puma.links, strict=True):
        np.testing.assert_array_equal(a.com, m.com)
        np.testing.assert_array_equal(a.inertia, m.inertia * (1 + delta))


def test_other_model_errors(puma, arm6):
    _, qd, _ = random_states(puma, 10, seed=9)
    scaled = motorcap.with_link_mass_scale(puma, [0, 0.1, 0, 0, 0, 0])
    assert scaled.links[1].mass == pytest.approx(17.4 * 1.1) and scaled.links[2].mass == 4.8
    fr = motorcap.with_friction_error(puma, viscous=0.1, coulomb=-0.2)
    np.testing.assert_allclose(fr.friction_torques(qd) - puma.friction_torques(qd),
                               0.1 * puma.chain.viscous * qd
                               - 0.2 * (puma.friction_torques(qd) - puma.chain.viscous * qd), atol=1e-12)
    moved = motorcap.with_joint_placement_error(arm6, translation=[[0.001, 0, 0]] + [[0, 0, 0]] * 5)
    d = moved.forward_kinematics(arm6.configuration("home")).position - arm6.forward_kinematics(
        arm6.configuration("home")).position
    # the first joint's placement moved 1 mm along the pedestal frame's x (rotated 0.2 rad about z)
    np.testing.assert_allclose(d, [0.001 * np.cos(0.2), 0.001 * np.sin(0.2), 0.0], atol=1e-15)
    with pytest.raises(motorcap.InvalidParameterError, match="-1"):
        puma.with_mass_error(-1.0)
    with pytest.raises(motorcap.InvalidParameterError, match="finite"):
        puma.with_mass_error(float("nan"))


def test_dh_error_matches_pinocchio_built_from_perturbed_table(puma):
    pin = pytest.importorskip("pinocchio")
    da = np.array([0, 0.002, -0.001, 0, 0, 0])
    dalpha = np.array([0.001, 0, 0, -0.002, 0, 0])
    actual = motorcap.with_dh_error(puma, a=da, alpha=dalpha)
    import tests.conftest as c

    rows = [dict(r) for r in puma_table()["joints"]]
    for r, x, y in zip(rows, da, dalpha, strict=True):
        r["a_m"] += x
        r["alpha_deg"] += np.degrees(y)
    orig = c.puma_table
    c.puma_table = lambda: {"joints": rows}
    try:
        model, fid = pin_puma()
    finally:
        c.puma_table = orig
    q, qd, qdd = random_states(puma, 50, seed=10)
    data = model.createData()
    for qi, vi, ai, tau, p in zip(q, qd, qdd, actual.inverse_dynamics(q, qd, qdd, friction=False),
                                  actual.forward_kinematics(q).position, strict=True):
        np.testing.assert_allclose(tau, pin.rnea(model, data, qi, vi, ai), rtol=1e-10, atol=1e-10)
        pin.framesForwardKinematics(model, data, qi)
        np.testing.assert_allclose(p, data.oMf[fid].translation, atol=1e-12)
    assert np.abs(actual.forward_kinematics(q).position - puma.forward_kinematics(q).position).max() > 1e-4


def test_modified_dh_matches_product_of_transforms(tmp_path):
    from motorcap.geometry import rot_x, rot_z, trans

    text = """
[robot]
name = "craig3"
convention = "modified"
[[joints]]
alpha_deg = 0
a_m = 0
d_m = 0.3
mass_kg = 1.0
[[joints]]
alpha_deg = -90
a_m = 0.1
d_m = 0.05
theta_deg = 10
mass_kg = 2.0
com_m = [0.1, 0, 0]
inertia_kgm2 = [0.01, 0.02, 0.02, 0, 0, 0]
[[joints]]
type = "prismatic"
alpha_deg = 90
a_m = 0.4
theta_deg = 30
d_m = 0.2
mass_kg = 0.5
[end_effector]
tool_xyz_m = [0, 0, 0.1]
"""
    path = tmp_path / "craig3.toml"
    path.write_text(text)
    robot = motorcap.load_robot(path)
    rng = np.random.default_rng(0)
    for q in rng.uniform(-1, 1, (10, 3)):
        T = (rot_x(0) @ trans(x=0) @ rot_z(q[0]) @ trans(z=0.3)
             @ rot_x(-np.pi / 2) @ trans(x=0.1) @ rot_z(q[1] + np.radians(10)) @ trans(z=0.05)
             @ rot_x(np.pi / 2) @ trans(x=0.4) @ rot_z(np.radians(30)) @ trans(z=0.2 + q[2]) @ trans(z=0.1))
        pose = robot.forward_kinematics(q)
        np.testing.assert_allclose(pose.position, T[:3, 3], atol=1e-14)
        np.testing.assert_allclose(pose.rotation, T[:3, :3], atol=1e-14)
    assert robot.joints[2].kind == "prismatic"


def test_end_effector_selection_and_tool(puma):
    link3 = puma.with_end_effector("link3")
    q = puma.configuration("qn")
    frames = joint_frames(puma, q)
    assert link3.jacobian(q)[:, 3:].any() == False  # noqa: E712 - joints after link 3 do not move it
    p3 = link3.forward_kinematics(q).position
    assert np.linalg.norm(p3 - frames.position[2]) > 0  # link frame 3 is offset from joint frame 3
    tool = np.eye(4)
    tool[2, 3] = 0.1
    withtool = puma.with_end_effector("link6", tool)
    pose, pose_t = puma.forward_kinematics(q), withtool.forward_kinematics(q)
    np.testing.assert_allclose(pose_t.position, pose.position + pose.rotation[:, 2] * 0.1, atol=1e-15)
    with pytest.raises(motorcap.UnknownNameError, match="link6"):
        puma.with_end_effector("flange")


def test_models_are_immutable(puma):
    with pytest.raises(dataclasses.FrozenInstanceError):
        puma.name = "x"  # type: ignore[misc]
    with pytest.raises(ValueError):
        puma.links[1].com[0] = 1.0
    with pytest.raises(ValueError):
        puma.configuration("qn")[0] = 1.0
    with pytest.raises(TypeError):
        puma.configurations["new"] = np.zeros(6)  # type: ignore[index]
    actual = puma.with_mass_error(-0.01)
    assert actual is not puma and puma.links[1].mass == 17.4


def test_batch_shapes(puma):
    rng = np.random.default_rng(1)
    q = rng.uniform(-1, 1, (2, 3, 6))
    assert puma.inverse_dynamics(q, q, q).shape == (2, 3, 6)
    assert puma.mass_matrix(q).shape == (2, 3, 6, 6)
    assert puma.jacobian(q).shape == (2, 3, 6, 6)
    assert puma.forward_kinematics(q).position.shape == (2, 3, 3)
    one = puma.inverse_dynamics(q[0, 0], q[0, 0], q[0, 0])
    assert one.shape == (6,)
    np.testing.assert_array_equal(one, puma.inverse_dynamics(q, q, q)[0, 0])
    # broadcasting: one q, many velocities
    assert puma.inverse_dynamics(q[0, 0], q[0], np.zeros(6)).shape == (3, 6)
    with pytest.raises(motorcap.InvalidParameterError, match="6 joints"):
        puma.gravity_torques(np.zeros(5))
    with pytest.raises(motorcap.InvalidParameterError, match="finite"):
        puma.gravity_torques(np.full(6, np.nan))


def test_inverse_kinematics_round_trip_and_unreachable(puma, arm6):
    for robot in (puma, arm6):
        q_true, _, _ = random_states(robot, 5, seed=11)
        q_true = 0.5 * q_true  # stay away from limits
        pose = robot.forward_kinematics(q_true)
        res = motorcap.solve_ik(robot, pose.position, pose.rotation, q0=q_true + 0.05)
        assert res.converged.all(), res.position_error_m
        back = robot.forward_kinematics(res.q)
        np.testing.assert_allclose(back.position, pose.position, atol=1e-10)
        np.testing.assert_allclose(back.rotation, pose.rotation, atol=1e-9)
        assert np.all(res.q >= robot.lower_limits) and np.all(res.q <= robot.upper_limits)
    with pytest.raises(motorcap.UnreachableTargetError, match="unreachable"):
        puma.inverse_kinematics([3.0, 0.0, 1.0])
    # position-only IK, batched
    target = puma.forward_kinematics(puma.configuration("qg")).position + np.array([[-0.05, 0, 0], [-0.1, 0, 0]])
    q = puma.inverse_kinematics(target, q0=puma.configuration("qg"))
    np.testing.assert_allclose(puma.forward_kinematics(q).position, target, atol=1e-10)


def test_urdf_fixed_joints_are_merged(arm6):
    # j4's body = slide + sensor (fixed) ; j6's body = l6 + tool0 (fixed)
    assert arm6.links[3].mass == pytest.approx(0.8 + 0.3)
    assert arm6.links[5].mass == pytest.approx(0.4 + 0.25)
    assert arm6.end_effector.name == "tool0"
    # sidecar overrides URDF <dynamics>: j1 gets motor-side values, joint side G² B and |G| Tc
    assert arm6.joints[0].viscous == pytest.approx(100**2 * 2e-5)
    assert arm6.joints[0].coulomb_pos == pytest.approx(1.2)
    assert arm6.joints[0].coulomb_neg == pytest.approx(-1.0)
    assert arm6.joints[3].armature == pytest.approx(0.05)
    assert arm6.joints[0].torque_limit == 120 and arm6.joints[0].velocity_limit == 2.5


def test_urdf_without_sidecar_uses_urdf_dynamics(tmp_path):
    src = ARM6.read_text()
    path = tmp_path / "arm6.urdf"
    path.write_text(src)
    robot = motorcap.load_robot(path)
    assert robot.joints[0].viscous == 0.5 and robot.joints[0].coulomb_pos == 1.2
    assert robot.joints[0].armature == 0.0
    assert any("sidecar" in n for n in robot.notes)


def test_rotation_vector_against_scipy():
    """The IK's orientation residual: rotation vectors of matrices agree with scipy's Rotation
    (an independent implementation) to 1e-14, near 0 and near π too."""
    from scipy.spatial.transform import Rotation

    from motorcap.dynamics.kinematics import rotation_vector

    rng = np.random.default_rng(7)
    rv = rng.normal(size=(5000, 3))
    rv *= (rng.uniform(0, np.pi, 5000) / np.linalg.norm(rv, axis=1))[:, None]
    rv[:10] *= 1e-9
    rv[10:20] *= ((np.pi - 1e-7) / np.linalg.norm(rv[10:20], axis=1))[:, None]
    R = Rotation.from_rotvec(rv).as_matrix()
    mine = rotation_vector(R)
    np.testing.assert_allclose(Rotation.from_rotvec(mine).as_matrix(), R, atol=1e-14)
    np.testing.assert_allclose(mine[20:], Rotation.from_matrix(R[20:]).as_rotvec(), atol=1e-13)
    assert rotation_vector(np.eye(3)).tolist() == [0.0, 0.0, 0.0]


def test_small_motion_against_scipy():
    """The joint-placement perturbation's rotation (Rodrigues' formula, series near 0) is scipy's
    Rotation.from_rotvec to 1e-15, from 1e-12 rad through the series' edge (1e-4 rad) to π."""
    from scipy.spatial.transform import Rotation

    from motorcap.geometry import small_motion

    rng = np.random.default_rng(11)
    for angle in [0.0, 1e-12, 1e-6, 9.99e-5, 1e-4, 1.01e-4, 1e-3, 0.3, 2.0, np.pi]:
        axis = rng.normal(size=3)
        rv = angle * axis / np.linalg.norm(axis)
        dp = rng.normal(size=3)
        T = small_motion(dp, rv)
        np.testing.assert_allclose(T[:3, :3], Rotation.from_rotvec(rv).as_matrix(), rtol=0, atol=1e-15)
        np.testing.assert_array_equal(T[:3, 3], dp)
        np.testing.assert_array_equal(T[3], [0, 0, 0, 1])


def test_transform_check_judges_as_numpy_allclose():
    """A joint placement is accepted exactly when numpy.allclose says R Rᵀ = I (atol 1e-9), det R > 0
    and the last row is [0, 0, 0, 1]: perturbations from 1e-12 to 1e-3, reflections, NaN."""
    from motorcap.exceptions import InvalidParameterError
    from motorcap.robots.model import _check_transform

    def numpy_says(T):
        R = T[:3, :3]
        return bool(np.allclose(R @ R.T, np.eye(3), atol=1e-9) and np.linalg.det(R) > 0
                    and np.allclose(T[3], [0, 0, 0, 1]))

    rng = np.random.default_rng(5)
    verdicts = set()
    for k in range(4000):
        T = np.eye(4)
        scale = 10 ** rng.uniform(-12, -3)
        T[:3, :3] += rng.normal(size=(3, 3)) * scale * (k % 2)
        T[3] += rng.normal(size=4) * scale * ((k // 2) % 2)
        if k % 97 == 0:
            T[rng.integers(4), rng.integers(4)] = np.nan
        if k % 89 == 0:
            T[:3, :3] = np.diag([1.0, 1.0, -1.0])
        try:
            _check_transform(T, "placement")
            accepted = True
        except InvalidParameterError:
            accepted = False
        assert accepted == numpy_says(T), T
        verdicts.add(accepted)
    assert verdicts == {True, False}


def test_a_robot_pickles_to_the_same_robot(puma):
    """Pickled by its fields and rebuilt (what a drawing process or a Dask worker receives): the
    same configurations, frames and dynamics, still read-only."""
    import pickle

    for robot in (puma, motorcap.load_robot(ARM6).with_mass_error(0.02)):
        back = pickle.loads(pickle.dumps(robot))
        assert back.joint_names == robot.joint_names and dict(back.frames).keys() == dict(robot.frames).keys()
        for name, q in robot.configurations.items():
            np.testing.assert_array_equal(back.configuration(name), q)
            assert not back.configuration(name).flags.writeable
        q = np.linspace(-0.5, 0.5, robot.dof)
        np.testing.assert_array_equal(back.inverse_dynamics(q, q, q), robot.inverse_dynamics(q, q, q))
        with pytest.raises(TypeError):
            back.configurations["qz"] = q


def test_example_robot_data_is_found_where_its_metadata_says():
    """The cmeel wheel's robot folder is found without importlib.metadata (0.06 s to import), at
    the place the distribution's own record locates it."""
    from importlib import metadata

    from motorcap.robots import _package_data_root

    expected = metadata.distribution("example-robot-data").locate_file("cmeel.prefix/share/example-robot-data/robots")
    assert _package_data_root("example-robot-data") == Path(str(expected))


def test_spread_points_cover_the_cube_evenly():
    from motorcap.arrays import spread_points

    p = spread_points(32, 9)
    assert p.shape == (32, 9) and np.all((p >= 0) & (p < 1))
    np.testing.assert_array_equal(p, spread_points(32, 9))
    for j in range(9):  # every coordinate puts 4 to 12 of its 32 values in each quarter of its range
        counts = np.histogram(p[:, j], bins=4, range=(0, 1))[0]
        assert np.all((counts >= 4) & (counts <= 12)), (j, counts)
    assert np.linalg.matrix_rank(p - p.mean(axis=0)) == 9
