"""Arms that are not six-axis: planar arms run every command with no option; arms whose
end-effector cannot move along a line are refused with the reason and what would make them work."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import motorcap
from motorcap.cli import main
from tests.conftest import cli_error

pytestmark = pytest.mark.e2e


def planar_urdf(folder: Path, lengths: tuple[float, ...], axis: str = "0 0 1", name: str = "planar") -> Path:
    """A planar arm of ``len(lengths)`` revolute joints about parallel axes, a tool at the tip."""
    lines = [f'<robot name="{name}"><link name="base"/>']
    parent, offset = "base", 0.0
    for i, length in enumerate(lengths):
        lines += [f'<joint name="j{i + 1}" type="revolute"><parent link="{parent}"/><child link="l{i + 1}"/>'
                  f'<origin xyz="{offset} 0 0"/><axis xyz="{axis}"/>'
                  '<limit lower="-2.6" upper="2.6" effort="40" velocity="4"/></joint>',
                  f'<link name="l{i + 1}"><inertial><origin xyz="{length / 2} 0 0"/><mass value="{2.0 - 0.4 * i}"/>'
                  '<inertia ixx="0.002" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial></link>']
        parent, offset = f"l{i + 1}", length
    lines += [f'<joint name="tip" type="fixed"><parent link="{parent}"/><child link="tool0"/>'
              f'<origin xyz="{offset} 0 0"/></joint><link name="tool0"/></robot>']
    path = folder / f"{name}.urdf"
    path.write_text("\n".join(lines))
    return path


COMMANDS = (["info"], ["trials", "--out", "{out}/t.csv"], ["feasibility"],
            ["trials", "--mode", "closed-loop", "--out", "{out}/c.csv"], ["experiment", "plan", "--out", "{out}/p"])


def run_all(robot: str, tmp_path: Path, capsys) -> None:
    for cmd in COMMANDS:
        argv = [cmd[0], robot, *cmd[1:]] if cmd[0] != "experiment" else ["experiment", "plan", robot, *cmd[2:]]
        assert main([a.replace("{out}", str(tmp_path)) for a in argv]) == 0, capsys.readouterr().err
    capsys.readouterr()


def test_a_planar_three_link_arm_runs_every_command_in_its_plane(tmp_path, capsys):
    path = planar_urdf(tmp_path, (0.4, 0.3, 0.2), name="planar3")
    run_all(str(path), tmp_path, capsys)
    robot = motorcap.load_robot(path)
    task = motorcap.task.choose_task(robot).task
    assert abs(task.direction[2]) < 1e-12  # in the plane it moves in (z is out of it)


def test_the_textbook_two_link_arm_runs_every_command(tmp_path, capsys):
    run_all(str(planar_urdf(tmp_path, (0.35, 0.3), name="twolink")), tmp_path, capsys)


@pytest.mark.parametrize("name", ["gymnasium/reacher"])
def test_a_planar_mjcf_arm_runs_every_command(name, tmp_path, capsys):
    if name not in motorcap.published_robots():
        pytest.skip("gymnasium is not installed")
    run_all(name, tmp_path, capsys)


def test_the_double_pendulum_is_refused_with_the_fix_and_runs_with_it(tmp_path, capsys):
    """example-robot-data's double pendulum ends at its second joint (no tip frame): the end-effector
    moves on a circle. The refusal names the sidecar's tool offset, which then makes it work."""
    root = motorcap.robots._package_data_root("example-robot-data")
    if root is None:
        pytest.skip("example-robot-data is not installed")
    src = root / "double_pendulum_description" / "urdf" / "double_pendulum.urdf"
    line = cli_error(capsys, ["trials", str(src), "--out", str(tmp_path / "t.csv")], "joint2 cannot move 'link2'")
    assert "tool_xyz_m under [end_effector]" in line
    urdf = tmp_path / "dp.urdf"
    urdf.write_text(src.read_text())
    urdf.with_suffix(".motorcap.toml").write_text("[end_effector]\ntool_xyz_m = [0, 0, 0.2]\n")
    run_all(str(urdf), tmp_path, capsys)


def test_a_pan_tilt_is_refused_with_the_reason(tmp_path, capsys):
    """Yaw then pitch, the tool 0.3 m out: the end-effector moves on a sphere."""
    text = ('<robot name="pantilt"><link name="base"/>'
            '<joint name="pan" type="revolute"><parent link="base"/><child link="a"/><origin xyz="0 0 0.2"/>'
            '<axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="3"/></joint>'
            '<link name="a"><inertial><mass value="0.5"/><inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" '
            'iyz="0"/></inertial></link>'
            '<joint name="tilt" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0 0 0.05"/>'
            '<axis xyz="0 1 0"/><limit lower="-1.5" upper="1.5" effort="10" velocity="3"/></joint>'
            '<link name="b"><inertial><origin xyz="0.15 0 0"/><mass value="0.4"/><inertia ixx="1e-4" iyy="3e-3" '
            'izz="3e-3" ixy="0" ixz="0" iyz="0"/></inertial></link>'
            '<joint name="t" type="fixed"><parent link="b"/><child link="tool0"/><origin xyz="0.3 0 0"/></joint>'
            '<link name="tool0"/></robot>')
    path = tmp_path / "pantilt.urdf"
    path.write_text(text)
    line = cli_error(capsys, ["trials", str(path), "--out", str(tmp_path / "t.csv")], "moves on a curved surface")
    assert "needs a third joint" in line
    assert main(["info", str(path)]) == 0
    assert np.isfinite(motorcap.load_robot(path).masses).all()
