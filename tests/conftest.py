"""Shared fixtures: motorcap robots and *independent* Pinocchio models of them.

The Pinocchio PUMA 560 is built here straight from the numbers in the package's
TOML file (read with tomllib, not motorcap's loader), following docs/method.md §14; the
URDF robots are loaded by Pinocchio's own URDF parser.
"""

from __future__ import annotations

import math
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

import motorcap

DATA = Path(__file__).parent / "data"
ARM6 = Path(__file__).parents[1] / "examples" / "robots" / "arm6.urdf"  # the example users run, tested


@pytest.fixture(scope="session")
def puma() -> motorcap.Robot:
    return motorcap.load_robot("puma560")


@pytest.fixture(scope="session")
def quick_result():
    """The paper's quick study, run once per test session (a ``StudyResult``; read it, never change it)."""
    from motorcap.study.pipeline import run_study
    from motorcap.study.spec import paper_study

    return run_study(paper_study(quick=True))


@pytest.fixture(scope="session")
def quick_report(tmp_path_factory) -> Path:
    """`motorcap reproduce --quick`, run once per test session: its report folder."""
    from motorcap.cli import main

    out = tmp_path_factory.mktemp("quick") / "report"
    assert main(["reproduce", "--quick", "--svg", "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="session")
def arm6() -> motorcap.Robot:
    return motorcap.load_robot(ARM6)


def puma_table() -> dict:
    text = (resources.files("motorcap.robots.data") / "puma560.toml").read_text()
    return tomllib.loads(text)


def pin_puma(da_m: float = 0.0, dalpha_rad: float = 0.0):
    """(model, ee_frame_id) of the PUMA 560 in Pinocchio, from the raw DH numbers, with every
    link length ``a`` and twist ``alpha`` off by ``da_m`` and ``dalpha_rad``."""
    pin = pytest.importorskip("pinocchio")
    rows = puma_table()["joints"]
    model = pin.Model()
    model.gravity.linear = np.array([0.0, 0.0, -9.81])

    def dh(row: dict) -> pin.SE3:
        al = math.radians(row["alpha_deg"]) + dalpha_rad
        R = np.array([[1, 0, 0], [0, math.cos(al), -math.sin(al)], [0, math.sin(al), math.cos(al)]])
        return pin.SE3(R, np.array([row["a_m"] + da_m, 0.0, row["d_m"]]))  # Tz(d) Tx(a) Rx(alpha)

    parent, placement = 0, pin.SE3.Identity()
    arm = []
    for i, row in enumerate(rows):
        jid = model.addJoint(parent, pin.JointModelRZ(), placement, f"j{i + 1}")
        ixx, iyy, izz, ixy, iyz, ixz = row["inertia_kgm2"]
        I = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        inertia_link = pin.Inertia(row["mass_kg"], np.array(row["com_m"]), I)
        model.appendBodyToJoint(jid, dh(row).act(inertia_link), pin.SE3.Identity())
        arm.append(row["gear_ratio"] ** 2 * row["motor_inertia_kgm2"])
        parent, placement = jid, dh(row)
    fid = model.addFrame(pin.Frame("ee", parent, 0, placement, pin.FrameType.OP_FRAME))
    model.armature = np.array(arm)
    return model, fid


def pin_urdf(path: Path, robot: motorcap.Robot):
    """(model, ee_frame_id) from Pinocchio's URDF parser, armature from the motorcap robot."""
    pin = pytest.importorskip("pinocchio")
    model = pin.buildModelFromUrdf(str(path))
    model.gravity.linear = np.array(robot.gravity)
    names = [model.names[i] for i in range(1, model.njoints)]
    assert names == list(robot.joint_names)
    model.armature = np.array(robot.armature)
    return model, model.getFrameId(robot.end_effector.name)


def random_states(robot: motorcap.Robot, count: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(robot.lower_limits), robot.lower_limits, -math.pi)
    hi = np.where(np.isfinite(robot.upper_limits), robot.upper_limits, math.pi)
    q = rng.uniform(lo, hi, (count, robot.dof))
    qd = rng.uniform(-2, 2, (count, robot.dof))
    qdd = rng.uniform(-5, 5, (count, robot.dof))
    return q, qd, qdd


def cli_error(capsys, argv: list[str], expected: str) -> str:
    """Run the CLI expecting a user error: exit status 2, one line on stderr containing
    ``expected``, no traceback.  Returns that line."""
    from motorcap.cli import main

    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and expected in err and "Traceback" not in err, err
    return err


def file_error(capsys, tmp_path: Path, name: str, text: str, argv: list[str], expected: str) -> str:
    """Write ``text`` to ``tmp_path/name`` and run :func:`cli_error` with ``{file}`` in argv replaced."""
    path = tmp_path / name
    path.write_text(text)
    return cli_error(capsys, [a.replace("{file}", str(path)) for a in argv], expected)
