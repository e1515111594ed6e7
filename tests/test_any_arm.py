"""Robots as they are published: grippers with mimic joints, branched torsos, stiff damping,
clutter on the base, no named target.  Dynamics of mimic chains against Pinocchio's mimic
support (<= 1e-10); the end-effector rule, the chosen task and the chosen servo."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import motorcap
from motorcap.cli import main
from motorcap.task import choose_task, reaching_task
from motorcap.trials.agreement import agreement
from motorcap.trials.closed_loop import closed_loop_trials
from motorcap.trials.quasi_static import speeds_grid
from motorcap.trials.servo import ServoChoice, ServoSettings, choose_servo, plant_stiffness
from motorcap.units import INCH
from tests.conftest import DATA, cli_error

pytestmark = [pytest.mark.e2e]

GRIPPER = DATA / "gripper_arm.urdf"
TORSO = DATA / "torso_arms.urdf"
STIFF = DATA / "stiff_arm.urdf"
RTOL = 1e-10


# --- URDF as robots are published ---------------------------------------------------------------
def test_default_end_effector_stops_before_the_gripper():
    robot = motorcap.load_robot(GRIPPER)
    assert robot.end_effector.name == "tool0"  # a tool frame on the flange, not a finger
    assert robot.joint_names == tuple(f"{n}_joint" for n in ("shoulder_pan", "shoulder_lift", "elbow", "wrist_1",
                                                             "wrist_2", "wrist_3"))
    assert robot.coupling is None
    assert any("finger_joint1, finger_joint2, knuckle_joint, fingertip_joint" in n for n in robot.notes)
    assert {"tool0", "flange", "left_finger", "fingertip_pad"} <= set(robot.ee_candidates)


def test_branched_torso_takes_the_deepest_arm_without_its_gripper():
    robot = motorcap.load_robot(TORSO)
    assert robot.end_effector.name == "arm_left_tool_link"
    assert robot.joint_names == ("torso_lift_joint", *(f"arm_left_{k}_joint" for k in range(1, 5)))
    assert robot.joints[0].kind == "prismatic"
    locked = next(n for n in robot.notes if "locked" in n)
    assert "wheel_left_joint" in locked and "arm_right_4_joint" in locked and "gripper_left_finger_joint" in locked


def test_words_of_camel_case_names_are_tool_words():
    from motorcap.robots.urdf import _words

    assert _words("jointGripper") == {"joint", "gripper"}
    assert _words("panda_hand_tcp") == {"panda", "hand", "tcp"}
    assert _words("j2s6s200_joint_finger_1") == {"j", "s", "joint", "finger"}


def test_invalid_inertia_on_the_base_warns_and_on_a_moving_body_is_an_error(tmp_path):
    robot = motorcap.load_robot(GRIPPER)
    warn = [n for n in robot.notes if "antenna" in n]
    assert len(warn) == 1 and "rides the fixed base" in warn[0] and "positive semi-definite" in warn[0]
    moved = GRIPPER.read_text().replace('<parent link="base_link"/><child link="antenna"/>',
                                        '<parent link="link3"/><child link="antenna"/>')
    path = tmp_path / "moved.urdf"
    path.write_text(moved)
    with pytest.raises(motorcap.RobotFileError, match=r"antenna.*moves with joint 'elbow_joint'"):
        motorcap.load_robot(path)


def test_degenerate_limits_are_unknown_with_a_warning():
    robot = motorcap.load_robot(GRIPPER, end_effector="camera")
    j = robot.joints[0]
    assert j.name == "camera_joint"
    assert (j.lower, j.upper, j.torque_limit, j.velocity_limit) == (-math.inf, math.inf, math.inf, math.inf)
    text = " ".join(robot.notes)
    for what in ("limits lower = upper = 0 read as unknown", "effort = 0 read as unknown",
                 "velocity = 0 read as unknown"):
        assert what in text


def test_a_dh_table_beside_a_urdf_is_not_its_sidecar(tmp_path):
    (tmp_path / "arm.urdf").write_text(GRIPPER.read_text())
    (tmp_path / "arm.toml").write_text("[robot]\nname = 'a DH table'\n[[joints]]\nd_m = 0.1\n")
    robot = motorcap.load_robot(tmp_path / "arm.urdf")
    assert robot.name == "gripper_arm" and any("no sidecar" in n for n in robot.notes)


# --- mimic joints ---------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def mimic_pair():
    """The chain to the under-actuated fingertip (its tip mimics the knuckle), in motorcap and in
    Pinocchio (mimic=True, joints off the chain locked at 0)."""
    pin = pytest.importorskip("pinocchio")
    robot = motorcap.load_robot(GRIPPER, end_effector="fingertip_pad")
    full = pin.buildModelFromUrdf(str(GRIPPER), mimic=True)
    keep = {j.name for j in robot.joints}
    lock = [i for i in range(1, full.njoints) if full.names[i] not in keep]
    model = pin.buildReducedModel(full, lock, pin.neutral(full))
    model.gravity.linear = np.array(robot.gravity)
    return robot, model, model.getFrameId("fingertip_pad")


def test_mimic_joint_follows_its_leader(mimic_pair):
    robot, model, _ = mimic_pair
    assert robot.dof == 7 and len(robot.joints) == 8 and model.nv == 7
    tip = robot.joints[-1]
    assert (tip.mimic_of, tip.mimic_multiplier, tip.mimic_offset) == ("knuckle_joint", -0.8, 0.1)
    G, offset = robot.coupling
    assert G.shape == (8, 7) and G[7, 6] == -0.8 and offset[7] == 0.1
    assert "fingertip_joint" not in robot.joint_names


def test_mimic_dynamics_against_pinocchio(mimic_pair):
    pin = pytest.importorskip("pinocchio")
    robot, model, fid = mimic_pair
    data = model.createData()
    rng = np.random.default_rng(3)
    q = rng.uniform(-1.0, 1.0, (200, robot.dof))
    qd = rng.uniform(-2, 2, q.shape)
    qdd = rng.uniform(-5, 5, q.shape)
    tau = robot.inverse_dynamics(q, qd, qdd)
    M = robot.mass_matrix(q)
    g = robot.gravity_torques(q)
    J = robot.jacobian(q)
    p = robot.forward_kinematics(q).position
    qdd_back = robot.forward_dynamics(q, qd, tau)
    for k in range(q.shape[0]):
        ref_tau = pin.rnea(model, data, q[k], qd[k], qdd[k])
        assert np.abs(tau[k] - ref_tau).max() <= RTOL * np.abs(ref_tau).max()
        ref_M = pin.crba(model, data, q[k])
        ref_M = np.triu(ref_M) + np.triu(ref_M, 1).T
        assert np.abs(M[k] - ref_M).max() <= RTOL * np.abs(ref_M).max()
        ref_g = pin.computeGeneralizedGravity(model, data, q[k])
        assert np.abs(g[k] - ref_g).max() <= RTOL * np.abs(ref_g).max()
        pin.computeJointJacobians(model, data, q[k])
        pin.updateFramePlacements(model, data)
        ref_J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        assert np.abs(J[k] - ref_J).max() <= RTOL * np.abs(ref_J).max()
        assert np.abs(p[k] - data.oMf[fid].translation).max() <= 1e-12
    np.testing.assert_allclose(qdd_back, qdd, rtol=1e-8, atol=1e-8)


def test_mimic_chain_has_no_closed_loop_and_says_why(mimic_pair):
    robot = mimic_pair[0]
    task = choose_task(robot, distances_m=[2 * INCH]).task  # kinematics and quasi-static work on the coupled chain
    with pytest.raises(motorcap.MotorcapError, match="mimic joints"):
        closed_loop_trials(robot, task, [-0.01], speeds_grid(task, [1.0]))


# --- a task for any arm -----------------------------------------------------------------------------
def test_chosen_task_is_reproducible_valid_and_named():
    robot = motorcap.load_robot(GRIPPER)
    a, b = choose_task(robot), choose_task(robot)
    np.testing.assert_array_equal(a.task.q_goal, b.task.q_goal)
    assert a.chosen == ("target", "direction")
    np.testing.assert_allclose(a.task.distances_m, np.array([2, 4, 8, 16]) * INCH)
    assert np.all(a.task.q_pre >= robot.lower_limits) and np.all(a.task.q_end <= robot.upper_limits)
    from motorcap.constraint.conditioning import position_condition_number

    assert position_condition_number(robot, a.task.q_goal) < 10
    assert a.notes[0].startswith("target G = [") and "°" in a.notes[0]
    up = robot.forward_kinematics(a.task.q_goal).position[2]
    assert up > 0  # above the base, not into the table


def test_distances_that_do_not_fit_are_dropped_and_named():
    robot = motorcap.load_robot(TORSO)
    choice = choose_task(robot, distances_m=None)
    assert "target" in choice.chosen
    short = choose_task(motorcap.load_robot(STIFF))
    fit = np.round(short.task.distances_m / INCH, 9)
    assert list(fit) == [2, 4, 8, 16][:fit.size]
    if fit.size < 4:
        assert "distances" in short.chosen and "do not fit" in short.notes[-1]


def test_given_parts_are_kept():
    puma = motorcap.load_robot("puma560")
    choice = choose_task(puma)
    assert choice.chosen == () and choice.notes == ()
    np.testing.assert_array_equal(choice.task.q_goal, puma.configuration("qg"))
    robot = motorcap.load_robot(GRIPPER)
    c = choose_task(robot, direction="z", distances_m=[2 * INCH])
    assert c.chosen == ("target",) and c.task.direction.tolist() == [0, 0, 1]


def test_end_effector_no_joint_moves_along_the_direction_names_the_fix():
    robot = motorcap.load_robot(STIFF, end_effector="link1")  # on joint 1's axis: nothing moves it
    with pytest.raises(motorcap.InvalidParameterError, match="tool_xyz_m"):
        reaching_task(robot, np.zeros(robot.dof), [0.01], "x")


# --- servo and plant ----------------------------------------------------------------------------------
def test_stiff_damping_picks_substeps_and_converges():
    robot = motorcap.load_robot(STIFF)
    lam = plant_stiffness(robot, np.zeros(robot.dof))
    M = robot.mass_matrix(np.zeros(robot.dof))
    assert lam == pytest.approx(max(np.linalg.eigvals(np.linalg.solve(M, 2.0 * np.eye(4))).real), rel=1e-12)
    task = choose_task(robot).task
    ctrl = motorcap.control.default_controller(robot, task.q_goal)
    choice = choose_servo(robot, ctrl, task.q_goal, ServoSettings())
    need = math.ceil(1.2 * lam / (2.785 * 1000.0))
    assert choice.settings.substeps == need > 1 and "RK4 substeps" in choice.notes[0]
    speeds = speeds_grid(task, [0.5, 1.0])
    table = closed_loop_trials(robot, task, [-0.01], speeds, controller=ctrl, settings=choice.settings)
    assert not table["diverged"].any() and np.isfinite(table["dx_m"]).all()
    with pytest.raises(motorcap.InvalidParameterError, match="--substeps"):
        choose_servo(robot, ctrl, task.q_goal, ServoSettings(substeps=1))


def test_a_diverging_trial_is_a_flagged_row_not_an_abort(monkeypatch):
    import motorcap.trials.closed_loop as cl

    robot = motorcap.load_robot(STIFF)
    task = choose_task(robot).task
    monkeypatch.setattr(cl, "choose_servo", lambda m, c, q, s, a=(): ServoChoice(
        ServoSettings(rate_hz=1000.0, substeps=1), ()))
    table = cl.closed_loop_trials(robot, task, [-0.01], speeds_grid(task, [1.0]))
    assert table["diverged"].all() and table["dx_m"].isna().all()
    assert (agreement(table)["reason"] == "diverged").all()


def test_servo_rate_raised_for_stiff_gains_and_said():
    robot = motorcap.load_robot(GRIPPER)
    task = choose_task(robot).task
    ctrl = motorcap.control.default_controller(robot, task.q_goal)
    hot = motorcap.control.Controller("pd-feedforward", ctrl.kp * 100, ctrl.kv * 10)
    choice = choose_servo(robot, hot, task.q_goal, ServoSettings())
    from motorcap.trials.servo import minimum_servo_rate

    need = minimum_servo_rate(robot, hot, task.q_goal)
    assert choice.settings.rate_hz >= 1.2 * need and choice.settings.rate_hz % 250 == 0
    assert "servo rate" in choice.notes[0]
    with pytest.raises(motorcap.InvalidParameterError, match="--servo-rate"):
        choose_servo(robot, hot, task.q_goal, ServoSettings(rate_hz=need / 2))


# --- the command line with no options ----------------------------------------------------------------
@pytest.mark.parametrize("urdf", [GRIPPER, TORSO, STIFF])
def test_commands_need_nothing_but_the_urdf(urdf, tmp_path, capsys):
    assert main(["info", str(urdf)]) == 0
    capsys.readouterr()
    out = tmp_path / "t.csv"
    assert main(["trials", str(urdf), "--out", str(out), "--tmt", "0.4:1.0:0.3"]) == 0
    err = capsys.readouterr().err
    assert "chose target G" in err and "Traceback" not in err
    assert main(["feasibility", str(urdf), "--json"]) == 0
    feas = json.loads(capsys.readouterr().out)
    assert feas["conditions"]
    assert main(["trials", str(urdf), "--mode", "closed-loop", "--out", str(tmp_path / "c.csv"),
                 "--tmt", "0.5:1.0:0.5"]) == 0


def test_options_are_shared_and_take_negative_values(tmp_path, capsys):
    out = tmp_path / "t.csv"
    q = [0.1, -0.7, 1.3, -0.4, 0.5, 0.2]
    argv = ["trials", str(GRIPPER), "--q", ",".join(map(str, q)), "--direction", "-z", "--distances-in", "2,4",
            "--kp", ",".join(["500"] * 6), "--out", str(out), "--tmt", "0.5:1.0:0.5", "--json"]
    assert main(argv) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["q_goal"] == q and s["direction"] == [0, 0, -1] and s["chosen"] == []
    assert main(["compare", str(GRIPPER), str(TORSO), "--ee", "tool0", "--json"]) == 2  # torso has no tool0
    capsys.readouterr()
    assert main(["compare", str(GRIPPER), "puma560", "--json"]) == 0
    rk = json.loads(capsys.readouterr().out)["ranking"]
    assert {"pIp_per_m_s2", "c_m_s2", "a_m"} <= set(rk[0])


def test_errors_stay_one_line_with_choices_made(capsys):
    cli_error(capsys, ["trials", str(GRIPPER), "--kp=1,2", "--out", "x.csv"],
              "--kp = '1,2': expected 6 comma-separated numbers")
    cli_error(capsys, ["trials", str(GRIPPER), "--distances-in", "200", "--out", "x.csv"],
              "give smaller --distances-in")


def test_messages_print_plain_numbers():
    err = motorcap.InvalidParameterError("D", np.float64(-106.28812), "bad")
    assert str(err) == "D = -106.288: bad"
    assert "np.float64" not in str(motorcap.InvalidParameterError("x", [np.float64(1.5), 2], "bad"))
    assert len(repr(motorcap.load_robot("puma560"))) < 300


# --- published arms, when their packages are installed ----------------------------------------------
ARMS = ["ur5", "panda", "iiwa", "kinova", "xarm7", "z1", "so100", "talos", "tiago"]


@pytest.mark.parametrize("name", ARMS)
def test_published_arms_load_by_name_and_get_a_task(name):
    found = motorcap.robots.published_robots()
    if name not in found:
        pytest.skip(f"{name}: its package is not installed (pip install 'motorcap[robots]')")
    robot = motorcap.load_robot(name)
    assert robot.name == name and robot.dof >= 5
    assert not any(w in j.name.lower() for j in robot.joints for w in ("finger", "gripper", "jaw", "hand_"))
    choice = choose_task(robot)
    assert choice.task.distances_m.size >= 3


def test_robots_lists_installed_arms(capsys):
    assert main(["robots", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    names = {r["name"] for r in out["robots"]}
    assert "puma560" in names and set(out["not_installed"]).isdisjoint(names)


def test_a_plant_too_stiff_for_cheap_rk4_gets_the_rosenbrock_method_on_every_tick():
    """Where RK4 would need more plant evaluations per tick than a Rosenbrock tick of
    ``band_substeps`` steps, every tick is one: the note says so, the run counts exactly the
    evaluations the estimate says, and its errors are RK4's at the substeps it needs (the
    accuracy against an independent integrator: tests/test_plant_reference.py)."""
    from motorcap.trials.closed_loop import _paths, closed_loop_work

    robot = motorcap.load_robot(STIFF)
    task = choose_task(robot).task
    ctrl = motorcap.control.default_controller(robot, task.q_goal)
    need = choose_servo(robot, ctrl, task.q_goal, ServoSettings()).settings.substeps
    assert need > 1
    band = 2 * need - 1  # a Rosenbrock tick (2 x band evaluations) now costs less than need RK4 steps (4 x need)
    choice = choose_servo(robot, ctrl, task.q_goal, ServoSettings(band_substeps=band))
    assert (choice.settings.substeps, choice.settings.stiff_substeps) == (1, band)
    assert "Rosenbrock" in choice.notes[0] and f"--substeps {need} for RK4" in choice.notes[0]
    assert choose_servo(robot, ctrl, task.q_goal, ServoSettings(band_substeps=2 * need)).settings.stiff_substeps == 0
    speeds = speeds_grid(task, [0.5, 1.0])
    table = closed_loop_trials(robot, task, [-0.01], speeds, controller=ctrl, settings=choice.settings)
    assert (table["stiff_substeps"] == band).all() and (table["substeps"] == 1).all()
    ticks = np.ceil(_paths(task, speeds, choice.settings).t_stop * choice.settings.rate_hz)
    assert table["plant_evaluations"].sum() == 2 * band * ticks.sum()
    work = closed_loop_work(robot, _paths(task, speeds, choice.settings), 2, choice.settings)
    assert work.evaluations == 2 * table["plant_evaluations"].sum()  # the trials and their twins
    assert "Rosenbrock" in work.describe()
    rk4 = closed_loop_trials(robot, task, [-0.01], speeds, controller=ctrl, settings=ServoSettings(substeps=need))
    d, d_rk4 = (t[["dx_m", "dy_m", "dz_m"]].to_numpy() for t in (table, rk4))
    assert np.abs(d - d_rk4).max() < 1e-3 * np.abs(d_rk4).max()
