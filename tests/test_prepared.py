"""``robot.prepared()``: calls on one state or a small batch straight into compiled code.

Checked against Pinocchio (an independent reference) and against the public calls (the
batched path, to 1e-13), on the PUMA 560, the prismatic example arm and a chain with a mimic
joint (which takes the general path); every input the fast path does not take (lists, integers,
broadcasting, other batch shapes, NaN) gives the general path's numbers or its error.
"""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pytest

import motorcap
from tests.conftest import ARM6, pin_puma, random_states

GRIPPER = Path(__file__).parent / "data" / "gripper_arm.urdf"
CALLS = ("inverse_dynamics", "forward_dynamics", "mass_matrix", "gravity_torques")


def _args(name: str, q, qd, x):
    return (q,) if name in ("mass_matrix", "gravity_torques") else (q, qd, x)


def _public(robot, name: str, args, **switches):
    if name == "gravity_torques":
        return robot.gravity_torques(*args)
    if name == "mass_matrix":
        return robot.mass_matrix(*args, motor_inertia=switches.get("motor_inertia", True))
    return getattr(robot, name)(*args, **switches)


@pytest.fixture(scope="module")
def robots():
    return {"puma": motorcap.load_robot("puma560"), "arm6": motorcap.load_robot(ARM6),
            "mimic": motorcap.load_robot(GRIPPER, end_effector="fingertip_pad")}


def test_prepared_calls_equal_pinocchio_on_one_state():
    """Inverse and forward dynamics, the mass matrix and gravity of the PUMA 560 (no friction:
    Pinocchio's model has none), one state per call, against pin.rnea/aba/crba."""
    pin = pytest.importorskip("pinocchio")
    robot = motorcap.load_robot("puma560")
    fast = robot.prepared(friction=False)
    model, _ = pin_puma()
    data = model.createData()
    q, qd, x = random_states(robot, 20, seed=3)
    for i in range(20):
        np.testing.assert_allclose(fast.inverse_dynamics(q[i], qd[i], x[i]), pin.rnea(model, data, q[i], qd[i], x[i]),
                                   rtol=1e-12, atol=1e-11)
        np.testing.assert_allclose(fast.forward_dynamics(q[i], qd[i], x[i]), pin.aba(model, data, q[i], qd[i], x[i]),
                                   rtol=1e-11, atol=1e-10)
        pin.crba(model, data, q[i])
        M = np.triu(data.M) + np.triu(data.M, 1).T
        np.testing.assert_allclose(fast.mass_matrix(q[i]), M, rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(fast.gravity_torques(q[i]), pin.computeGeneralizedGravity(model, data, q[i]),
                                   rtol=1e-12, atol=1e-11)


@pytest.mark.parametrize("which", ["puma", "arm6", "mimic"])
def test_prepared_calls_give_the_batched_numbers(robots, which):
    """One state (through the one-lane kernel), batches of 1, 7, 8, 9 and 100 (through the wide
    one), with every switch: the public calls' numbers to 1e-13, in the input's shape."""
    robot = robots[which]
    q, qd, x = random_states(robot, 100, seed=5)
    for switches in ({}, {"gravity": False}, {"motor_inertia": False}, {"friction": False}):
        fast = robot.prepared(**switches)
        for name in CALLS:
            sw = {k: v for k, v in switches.items() if name != "gravity_torques"
                  and (name != "mass_matrix" or k == "motor_inertia")}
            big = _public(robot, name, _args(name, q, qd, x), **sw)
            for rows in (5, slice(0, 1), slice(0, 7), slice(3, 11), slice(0, 9), slice(None)):
                got = getattr(fast, name)(*_args(name, q[rows], qd[rows], x[rows]))
                assert got.shape == big[rows].shape, (name, rows)
                np.testing.assert_allclose(got, big[rows], rtol=1e-13, atol=1e-13, err_msg=f"{name} {rows} {switches}")


def test_out_is_written_and_returned_and_other_inputs_take_the_general_path(robots):
    robot = robots["puma"]
    fast = robot.prepared()
    q, qd, x = random_states(robot, 4, seed=8)
    want = robot.inverse_dynamics(q, qd, x)
    out = np.empty((4, 6))
    assert fast.inverse_dynamics(q, qd, x, out=out) is out
    np.testing.assert_allclose(out, want, rtol=1e-13, atol=1e-13)
    M = np.empty((6, 6))
    assert fast.mass_matrix(q[1], M) is M
    np.testing.assert_allclose(M, robot.mass_matrix(q[1]), rtol=1e-13, atol=1e-13)
    # lists, integers, a shared qd row, a batch of batches, strided views, read-only arrays
    np.testing.assert_allclose(fast.inverse_dynamics(list(q[0]), list(qd[0]), list(x[0])), want[0], rtol=1e-13)
    ints = np.arange(6)
    np.testing.assert_allclose(fast.gravity_torques(ints), robot.gravity_torques(ints.astype(float)), rtol=1e-13)
    np.testing.assert_allclose(fast.inverse_dynamics(q, qd[0], x), robot.inverse_dynamics(q, qd[0], x), rtol=1e-13)
    np.testing.assert_allclose(fast.inverse_dynamics(q[0], qd, x), robot.inverse_dynamics(q[0], qd, x), rtol=1e-13)
    grid = np.stack([q, q + 0.1])
    assert fast.mass_matrix(grid).shape == (2, 4, 6, 6)
    np.testing.assert_allclose(fast.mass_matrix(grid), robot.mass_matrix(grid), rtol=1e-13, atol=1e-13)
    wide = np.zeros((4, 12))
    wide[:, ::2] = q
    np.testing.assert_allclose(fast.inverse_dynamics(wide[:, ::2], qd, x), want, rtol=1e-13, atol=1e-13)
    frozen = robot.configuration("qg")
    assert not frozen.flags.writeable
    np.testing.assert_allclose(fast.gravity_torques(frozen), robot.gravity_torques(frozen), rtol=1e-13)
    # an out of the general path's result: written too
    out3 = np.empty((2, 4, 6))
    assert fast.gravity_torques(grid, out3) is out3
    np.testing.assert_allclose(out3, robot.gravity_torques(grid), rtol=1e-13)


def test_bad_input_is_refused_as_by_the_public_calls(robots):
    robot = robots["puma"]
    fast = robot.prepared()
    q = np.zeros(6)
    with pytest.raises(motorcap.InvalidParameterError, match="qd"):
        fast.inverse_dynamics(q, np.full(6, np.nan), q)
    with pytest.raises(motorcap.InvalidParameterError, match="tau"):
        fast.forward_dynamics(q, q, np.array([0, 0, np.inf, 0, 0, 0.0]))
    with pytest.raises(motorcap.InvalidParameterError, match="6 joints"):
        fast.mass_matrix(np.zeros(7))
    with pytest.raises(motorcap.InvalidParameterError, match="6 joints"):
        fast.inverse_dynamics(np.zeros((3, 5)), np.zeros((3, 5)), np.zeros((3, 5)))
    with pytest.raises(motorcap.InvalidParameterError, match="broadcast"):
        fast.inverse_dynamics(np.zeros((3, 6)), np.zeros((2, 6)), q)
    with pytest.raises(motorcap.InvalidParameterError, match="out"):
        fast.inverse_dynamics(q, q, q, out=np.empty(5))
    with pytest.raises(motorcap.InvalidParameterError, match="out"):
        fast.mass_matrix(q, np.empty((6, 5)))


def test_a_massless_chain_end_is_refused_by_forward_dynamics():
    """The articulated-body pivots are checked in the fast path too."""
    robot = motorcap.load_robot("puma560")
    links = list(robot.links)
    links[-1] = links[-1].scaled(0.0)
    bare = robot.replace(links=tuple(links))
    fast = bare.prepared(motor_inertia=False)
    with pytest.raises(motorcap.InvalidParameterError, match="positive definite"):
        fast.forward_dynamics(np.zeros(6), np.zeros(6), np.zeros(6))


def test_a_mimic_chain_takes_its_robots_joints_not_its_chains(robots):
    """The chain of a robot with a mimic joint has more joints than the robot: an array of the
    chain's length is refused as the public call refuses it (not run on the chain)."""
    robot = robots["mimic"]
    m, n = len(robot.chain.kind), robot.dof
    assert m > n
    fast = robot.prepared()
    for call, args in (("inverse_dynamics", 3), ("forward_dynamics", 3), ("mass_matrix", 1), ("gravity_torques", 1)):
        with pytest.raises(motorcap.InvalidParameterError, match=f"{n} joints"):
            getattr(fast, call)(*([np.zeros(m)] * args))


def test_threads_share_one_prepared_object(robots):
    """Each call's scratch is its own: two threads calling at once get their own numbers."""
    robot = robots["arm6"]
    fast = robot.prepared()
    q, qd, x = random_states(robot, 200, seed=11)
    want = robot.forward_dynamics(q, qd, x)
    results: dict[int, np.ndarray] = {}

    def work(k: int) -> None:
        results[k] = np.array([fast.forward_dynamics(q[i], qd[i], x[i]) for i in range(k, 200, 2)])

    threads = [threading.Thread(target=work, args=(k,)) for k in (0, 1)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    np.testing.assert_allclose(results[0], want[0::2], rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(results[1], want[1::2], rtol=1e-13, atol=1e-13)


def test_float64_arrays_never_take_the_general_path(robots, monkeypatch):
    """One state and batches of float64 arrays run in compiled code alone: with the general
    path broken they still give the numbers (and NaN is still refused)."""
    import motorcap.dynamics.prepared as prepared

    robot = robots["arm6"]
    fast = robot.prepared()
    q, qd, x = random_states(robot, 9, seed=2)
    want = {name: _public(robot, name, _args(name, q, qd, x)) for name in CALLS}

    class Broken:
        def __getattr__(self, name):
            raise AssertionError(f"the general path ran ({name})")

    monkeypatch.setattr(prepared, "rigid_body", Broken())
    for name in CALLS:
        for rows in (4, slice(None)):
            np.testing.assert_allclose(getattr(fast, name)(*_args(name, q[rows], qd[rows], x[rows])), want[name][rows],
                                       rtol=1e-13, atol=1e-13)
    with pytest.raises(AssertionError, match="general path"):
        fast.inverse_dynamics(q[0], q[0] * np.nan, x[0])


def test_the_readmes_python_api_runs():
    """The README's Python API blocks, in order, in one namespace (the prepared call's forward
    dynamics gives back the accelerations the inverse dynamics was asked for)."""
    import re

    text = (Path(__file__).parents[1] / "README.md").read_text()
    section = text.split("## Python API", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    assert len(blocks) >= 2
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, "README.md", "exec"), namespace)
    np.testing.assert_allclose(namespace["out"], namespace["qdd"], atol=1e-9)
    assert namespace["M"].shape == (6, 6)
