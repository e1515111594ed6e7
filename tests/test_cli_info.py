"""`motorcap robots` and `motorcap info`: text and JSON."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from motorcap.cli import main

pytestmark = [pytest.mark.e2e]


def test_robots_lists_puma(capsys):
    assert main(["robots", "--json"]) == 0
    names = [r["name"] for r in json.loads(capsys.readouterr().out)["robots"]]
    assert "puma560" in names


def test_info_json_carries_si_values(capsys, puma):
    assert main(["info", "puma560", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["dof"] == 6 and info["name"] == "puma560"
    assert [j["link_mass_kg"] for j in info["joints"]] == [0.0, 17.4, 4.8, 0.82, 0.34, 0.09]
    np.testing.assert_allclose(info["joints"][1]["limits_rad"], np.radians([-45, 225]))
    assert info["joints"][1]["torque_limit_nm"] == 97.0
    assert info["joints"][0]["velocity_limit_rad_s"] is None  # unknown: null, not Infinity
    np.testing.assert_allclose(info["configurations"]["qz"]["end_effector_position_m"], [0.4521, -0.15005, 1.1036],
                               atol=5e-5)


def test_info_text_shows_joints_and_positions(capsys):
    assert main(["info", "puma560"]) == 0
    out = capsys.readouterr().out
    assert "j3" in out and "[-225, 45]deg" in out and "qn" in out and "0.5963" in out


def test_console_script_runs():
    out = subprocess.run([sys.executable, "-m", "motorcap.cli", "info", "puma560", "--json"], capture_output=True,
                         text=True, check=True)
    assert json.loads(out.stdout)["dof"] == 6


@pytest.mark.parametrize("argv", [["trials", "puma560", "--mode", "closed-loop", "--kp=1,2,3,4,5,6", "--out", "t.csv"],
                                  ["fit", "t.csv", "--linear-term"], ["experiment", "plan", "ur5", "--out", "p"],
                                  ["compare", "puma560", "ur5", "--controllers", "computed-torque"],
                                  ["map", "puma560", "--joints", "j2=-1:1:5", "--out", "m"]])
def test_a_command_line_parses_the_same_with_only_its_command_built(argv):
    """The dispatcher builds only the named command's options; the values are the full parser's."""
    from motorcap.cli.options import first_word, get_argument_parser

    def plain(ns):
        return {k: (v.tolist() if hasattr(v, "tolist") else v) for k, v in vars(ns).items()}

    assert first_word(argv) == argv[0]
    assert plain(get_argument_parser(argv[0]).parse_args(argv)) == plain(get_argument_parser().parse_args(argv))
    assert len(get_argument_parser(argv[0])._subparsers._group_actions[0].choices) == 1


def test_an_unknown_command_gets_the_full_parser_and_its_list(capsys):
    from motorcap.cli.options import first_word, get_argument_parser

    assert first_word(["--version"]) is None and first_word([]) is None
    with pytest.raises(SystemExit) as exc:
        get_argument_parser("trialz").parse_args(["trialz"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'trialz'" in err and "'feasibility'" in err and "'experiment'" in err
