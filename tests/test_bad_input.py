"""Bad robot files and names: one specific exception (API), one line and status 2 (CLI)."""

from __future__ import annotations

import pytest

import motorcap
from motorcap.cli import main

LINK = ('<link name="{n}"><inertial><mass value="{m}"/>'
        '<inertia ixx="{i}" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>')
JOINT = ('<joint name="{n}" type="revolute"><parent link="{p}"/><child link="{c}"/><axis xyz="0 0 1"/>'
         '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>')


def urdf(body: str, head: str = "") -> str:
    return f'<?xml version="1.0"?>{head}<robot name="bad">{body}</robot>'


GOOD = LINK.format(n="a", m=1, i=0.1) + LINK.format(n="b", m=1, i=0.1) + JOINT.format(n="j", p="a", c="b")

BAD_URDFS = {
    "billion_laughs": (urdf(GOOD.replace('name="bad"', "") + "<!-- &lol9; -->",
                            '<!DOCTYPE robot [<!ENTITY lol "lol"><!ENTITY lol2 "&lol;&lol;&lol;&lol;">'
                            '<!ENTITY lol9 "&lol2;&lol2;&lol2;">]>').replace("<!-- &lol9; -->",
                                                                            '<link name="&lol9;"/>'),
                       "entities"),
    "external_entity": (urdf('<link name="&ext;"/>', '<!DOCTYPE robot [<!ENTITY ext SYSTEM "file:///etc/passwd">]>'),
                        "entities"),
    "malformed": ("<robot><link name='a'></robot>", "malformed XML"),
    "not_robot": ('<?xml version="1.0"?><model/>', "expected <robot>"),
    "missing_parent": (urdf(LINK.format(n="b", m=1, i=0.1) + JOINT.format(n="j", p="ghost", c="b")),
                       "parent link 'ghost' does not exist"),
    "two_parents": (urdf(GOOD + LINK.format(n="c", m=1, i=0.1) + JOINT.format(n="k", p="a", c="c")
                         + JOINT.format(n="l", p="c", c="b")), "two parent joints"),
    "cycle": (urdf(LINK.format(n="a", m=1, i=0.1) + LINK.format(n="b", m=1, i=0.1)
                   + JOINT.format(n="j", p="a", c="b") + JOINT.format(n="k", p="b", c="a")), "no root link"),
    "negative_mass": (urdf(LINK.format(n="a", m=1, i=0.1) + LINK.format(n="b", m=-2, i=0.1)
                           + JOINT.format(n="j", p="a", c="b")), "mass.*moves with joint 'j'"),
    "nan_mass": (urdf(GOOD.replace('<mass value="1"/>', '<mass value="nan"/>', 1)), "finite"),
    "not_psd": (urdf(LINK.format(n="a", m=1, i=0.1) + LINK.format(n="b", m=1, i=-0.5)
                     + JOINT.format(n="j", p="a", c="b")), "positive semi-definite"),
    "bad_number": (urdf(GOOD.replace('xyz="0 0 1"', 'xyz="0 zero 1"')), "expected 3 finite numbers"),
    # a floating base (a mobile one) is held fixed: then nothing moves
    "floating": (urdf(GOOD.replace('type="revolute"', 'type="floating"')), "no moving joint"),
    "no_limit": (urdf(GOOD.replace('<limit lower="-1" upper="1" effort="1" velocity="1"/>', "")), "<limit"),
}


@pytest.mark.parametrize("case", sorted(BAD_URDFS))
def test_bad_urdf(tmp_path, case, capsys):
    text, expected = BAD_URDFS[case]
    path = tmp_path / f"{case}.urdf"
    path.write_text(text)
    with pytest.raises(motorcap.RobotFileError, match=expected) as info:
        motorcap.load_robot(path)
    assert str(path) in str(info.value)
    assert main(["info", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("motorcap: error:") and "Traceback" not in err


def test_good_minimal_urdf_loads(tmp_path):
    path = tmp_path / "ok.urdf"
    path.write_text(urdf(GOOD))
    assert motorcap.load_robot(path).dof == 1


DH_HEAD = '[robot]\nname = "t"\n'
BAD_TOMLS = {
    "syntax": ("[robot\nname=1", "invalid TOML"),
    "unknown_key": (DH_HEAD + "[[joints]]\nd_m = 0.1\nmasss_kg = 1\n", "joints\\[0\\].masss_kg: unknown key"),
    "nan": (DH_HEAD + "[[joints]]\nd_m = nan\n", "joints\\[0\\].d_m: must be finite"),
    "negative_mass": (DH_HEAD + "[[joints]]\nmass_kg = -1\n", "mass"),
    "wrong_type": (DH_HEAD + '[[joints]]\na_m = "long"\n', "joints\\[0\\].a_m: must be a number"),
    "no_joints": (DH_HEAD, "non-empty \\[\\[joints\\]\\]"),
    "two_units": (DH_HEAD + "[[joints]]\nalpha_deg = 1\nalpha_rad = 1\n", "only one of"),
    "bad_coulomb": (DH_HEAD + "[[joints]]\ncoulomb_nm = [-1, 1]\n", "coulomb_nm"),
    "limits": (DH_HEAD + "[[joints]]\nlimits_deg = [10, -10]\n", "lower must be <= upper"),
    "config_length": (DH_HEAD + "[[joints]]\nd_m = 0\n[configurations_rad]\nqa = [1, 2]\n", "list of 1 numbers"),
    "convention": ('[robot]\nconvention = "craig"\n[[joints]]\n', "standard"),
}


@pytest.mark.parametrize("case", sorted(BAD_TOMLS))
def test_bad_dh_toml(tmp_path, case, capsys):
    text, expected = BAD_TOMLS[case]
    path = tmp_path / f"{case}.toml"
    path.write_text(text)
    with pytest.raises(motorcap.RobotFileError, match=expected):
        motorcap.load_robot(path)
    assert main(["info", str(path)]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_bad_sidecar_names_the_key(tmp_path):
    from tests.conftest import ARM6

    (tmp_path / "arm6.urdf").write_text(ARM6.read_text())
    (tmp_path / "arm6.motorcap.toml").write_text("[joints.j9]\ngear_ratio = 2\n")
    with pytest.raises(motorcap.RobotFileError, match=r"joints\.j9: no moving joint"):
        motorcap.load_robot(tmp_path / "arm6.urdf")
    (tmp_path / "arm6.motorcap.toml").write_text("[joints.j1]\ngear_ratio = 0\n")
    with pytest.raises(motorcap.RobotFileError, match="gear_ratio"):
        motorcap.load_robot(tmp_path / "arm6.urdf")


def test_missing_file_and_unknown_name(tmp_path, capsys):
    with pytest.raises(motorcap.RobotFileError, match="file not found"):
        motorcap.load_robot(tmp_path / "nope.urdf")
    with pytest.raises(motorcap.UnknownNameError, match="puma560"):
        motorcap.load_robot("puma600")
    assert main(["info", "puma600"]) == 2
    err = capsys.readouterr().err
    assert "valid: puma560" in err and err.count("\n") == 1
    (tmp_path / "robot.stl").write_text("solid")
    with pytest.raises(motorcap.RobotFileError, match="unknown robot file type"):
        motorcap.load_robot(tmp_path / "robot.stl")


def test_unknown_configuration_lists_valid(puma):
    with pytest.raises(motorcap.UnknownNameError, match="qg, qn, qr, qs, qz"):
        puma.configuration("qx")


def test_argparse_errors_are_one_line(capsys):
    assert main(["frobnicate"]) == 2  # main returns the status; the console script exits with it
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "invalid choice: 'frobnicate'" in err


def test_every_motorcap_error_pickles_to_itself():
    """Each exception class motorcap raises survives a trip through pickle (a worker process, a
    Dask worker) with its type, its message and the values it carries."""
    import inspect
    import pickle

    import motorcap.exceptions as E

    made = {"InvalidParameterError": E.InvalidParameterError("x", float("nan"), "must be finite"),
            "LogFileError": E.LogFileError("a.mcap", "no joint states"),
            "OutputExistsError": E.OutputExistsError("out"),
            "OutputPathError": E.OutputPathError("out", "is a file"),
            "ResourceLimitError": E.ResourceLimitError("points", "1e9", "1e8", "fewer points"),
            "RobotFileError": E.RobotFileError("r.urdf", "no links"),
            "SingularConfigurationError": E.SingularConfigurationError([0.0, 1.0], 1e9, 100.0, "move j3"),
            "StudyFileError": E.StudyFileError("s.toml", "no robot"),
            "TableError": E.TableError("t.csv", "no rows"),
            "UnknownNameError": E.UnknownNameError("robot", "pumaa", ["puma560", "ur5"]),
            "UnreachableTargetError": E.UnreachableTargetError([1.0, 2.0, 3.0], 0.1, 0.0, "too far")}
    classes = {n for n, c in inspect.getmembers(E, inspect.isclass)
               if issubclass(c, E.MotorcapError) and c is not E.MotorcapError and not n.startswith("_")}
    assert classes == set(made)  # a new class is added here too
    for error in made.values():
        back = pickle.loads(pickle.dumps(error))
        assert type(back) is type(error) and str(back) == str(error) and back.args == error.args
        assert {k: repr(v) for k, v in vars(back).items()} == {k: repr(v) for k, v in vars(error).items()}
