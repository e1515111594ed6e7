"""`motorcap pip`, `trials` and `fit`: JSON keys, values against the API, bad input."""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from motorcap.cli import main
from motorcap.constraint.error import pseudo_index
from motorcap.control.controller import default_controller
from tests.conftest import cli_error, file_error

pytestmark = [pytest.mark.e2e]

QD0 = "--qdot0=0,-0.3,0.5,0,-0.2,0"


def run_json(capsys, *argv):
    assert main([*argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_pip_json_matches_api(capsys, puma):
    out = run_json(capsys, "pip", "puma560", "--q", "qg", QD0, "--mass-error=-0.006", "--direction", "x")
    for key in ("quadratic_coefficient_m", "pIp_per_m", "intercept_m", "terms_m", "kp", "q", "qdot0", "mass_error"):
        assert key in out
    q = puma.configuration("qg")
    qd0 = np.array([0, -0.3, 0.5, 0, -0.2, 0])
    ref = pseudo_index(puma, puma.with_mass_error(-0.006), default_controller(puma, q), q, qd0)
    for i, axis in enumerate("xyz"):
        assert out["quadratic_coefficient_m"][axis] == pytest.approx(ref.quadratic[i], rel=1e-15)
        assert out["pIp_per_m"][axis] == pytest.approx(ref.pIp[i], rel=1e-15)
        assert out["intercept_m"][axis] == pytest.approx(ref.intercept[i], rel=1e-15, abs=1e-30)
    assert out["direction"]["pIp_per_m"] == pytest.approx(ref.pIp[0])
    np.testing.assert_allclose(np.sum([out["terms_m"][k] for k in ("kinematic", "gravity", "coulomb", "viscous",
                                                                   "velocity_product")], axis=0),
                               out["terms_m"]["total"], rtol=1e-14, atol=1e-30)
    assert out["mass_error"] == -0.006 and len(out["kp"]) == 6


def test_pip_custom_gains_and_direction_vector(capsys):
    out = run_json(capsys, "pip", "puma560", "--q=0,1.2,-2.5,0,0.8,0", QD0, "--kp=1000,2000,900,200,200,200",
                   "--direction=1,0,1", "--controller", "computed-torque")
    assert out["kp"] == [1000, 2000, 900, 200, 200, 200] and out["controller"] == "computed-torque"
    np.testing.assert_allclose(out["direction"]["u"], [2**-0.5, 0, 2**-0.5])


def test_pip_zero_mass_error_is_null_with_note(capsys):
    out = run_json(capsys, "pip", "puma560", "--q", "qg", QD0, "--mass-error", "0")
    assert out["pIp_per_m"] == {"x": None, "y": None, "z": None}
    assert any("infinite" in n for n in out["notes"])


def test_pip_text(capsys):
    assert main(["pip", "puma560", "--q", "qg", QD0]) == 0
    assert "velocity_product" in capsys.readouterr().out


BAD = {
    "nan_qdot0": (["pip", "puma560", "--q", "qg", "--qdot0=nan,0,0,0,0,0"], "finite"),
    "short_q": (["pip", "puma560", "--q=0,1", QD0], "expected 6"),
    "zero_direction": (["pip", "puma560", "--q", "qg", QD0, "--direction=0,0,0"], "non-zero length"),
    "bad_direction": (["pip", "puma560", "--q", "qg", QD0, "--direction", "w"], "direction"),
    "mass_error_-100": (["pip", "puma560", "--q", "qg", QD0, "--mass-error=-1"], "-1"),
    "unknown_config": (["pip", "puma560", "--q", "qx", QD0], "unknown configuration 'qx'; valid: qg, qn"),
    "singular": (["pip", "puma560", "--q", "qs", QD0], "singular"),
    "negative_kp": (["pip", "puma560", "--q", "qg", QD0, "--kp=-1,1,1,1,1,1"], "positive"),
    "tmt_zero": (["trials", "puma560", "--tmt", "0:1:0.1", "--out", "{out}"], "--tmt START"),
    "tmt_nan": (["trials", "puma560", "--tmt", "nan:1:0.1", "--out", "{out}"], "finite"),
    "tmt_form": (["trials", "puma560", "--tmt", "0.2-1", "--out", "{out}"], "START:STOP:STEP"),
    "mass_errors": (["trials", "puma560", "--mass-errors=-0.01,-1.5", "--out", "{out}"], "-1"),
    "unreachable": (["trials", "puma560", "--distances-in", "2,100", "--out", "{out}"], "D = 2.54 m"),
    "dataset": (["trials", "puma560", "--fitts-speeds", "fitts2000", "--out", "{out}"], "valid: fitts1954-1oz"),
    "no_qg": (["trials", "examples/robots/arm6.urdf", "--q", "qg", "--out", "{out}"], "unknown configuration 'qg'"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_one_line_exit_2(case, capsys, tmp_path):
    argv, expected = BAD[case]
    out = tmp_path / "t.csv"
    cli_error(capsys, [a.replace("{out}", str(out)) for a in argv], expected)
    assert not out.exists() and not list(tmp_path.iterdir())  # nothing written, no temp files


def test_trials_then_fit(capsys, tmp_path):
    out = tmp_path / "t.csv"
    summary = run_json(capsys, "trials", "puma560", "--tmt", "0.2:1.0:0.1", "--out", str(out))
    assert summary["trials"] == 3 * 4 * 9
    table = pd.read_csv(out)
    assert {"mass_error", "distance_m", "t_mt_s", "rho_per_s", "dx_m", "dy_m", "dz_m"} <= set(table.columns)
    fit = run_json(capsys, "fit", str(out))
    groups = pd.DataFrame(fit["groups"])
    np.testing.assert_allclose(groups["pIp_per_m_s2"], groups["analytic_pIp_per_m_s2"], rtol=1e-8)
    assert main(["fit", str(out)]) == 0
    assert "pI_p 1/(m·s²)" in capsys.readouterr().out


def test_trials_fitts_speeds(capsys, tmp_path):
    out = tmp_path / "f.csv"
    run_json(capsys, "trials", "puma560", "--fitts-speeds", "--out", str(out))
    table = pd.read_csv(out)
    assert len(table) == 3 * 16 and table["width_m"].notna().all()


FIT_BAD = {
    "missing": ("distance_m,rho_per_s,dx_m\n0.1,1,0.001\n", "missing column dy_m"),
    "nan": ("distance_m,rho_per_s,dx_m,dy_m,dz_m\n0.1,1,nan,0,0\n0.1,2,0,0,0\n", "not a finite number"),
    "negative_rho": ("distance_m,rho_per_s,dx_m,dy_m,dz_m\n0.1,-1,0,0,0\n0.1,2,0,0,0\n", "must be > 0"),
    "one_speed": ("distance_m,rho_per_s,dx_m,dy_m,dz_m\n0.1,1,0,0,0\n0.1,1,0,0,0\n", "distinct speeds"),
    "empty": ("", "empty file"),
    "text": ("distance_m,rho_per_s,dx_m,dy_m,dz_m\n0.1,fast,0,0,0\n", "'fast' is not a finite number"),
    "along_text": ("distance_m,rho_per_s,dx_m,dy_m,dz_m,d_along_m\n0.1,1,0,0,0,x\n0.1,2,0,0,0,0\n",
                   "column d_along_m row 1: 'x' is not a finite number"),
}


@pytest.mark.parametrize("case", sorted(FIT_BAD))
def test_fit_bad_csv(case, capsys, tmp_path):
    text, expected = FIT_BAD[case]
    file_error(capsys, tmp_path, "m.csv", text, ["fit", "{file}"], expected)


def test_fit_missing_file(capsys, tmp_path):
    assert main(["fit", str(tmp_path / "none.csv")]) == 2
    assert "file not found" in capsys.readouterr().err


def test_fit_leaves_out_saturated_trials_and_says_when_no_residual_is_left(tmp_path, capsys):
    """A closed-loop table whose fastest trials saturated: they are left out by default (said),
    kept with --keep-saturated; a group of two trials for two parameters has no R²."""
    rho = np.linspace(1.0, 5.0, 9)
    table = pd.DataFrame({"robot": "r", "mode": "closed-loop", "mass_error": -0.01, "distance_m": 0.05,
                          "rho_per_s": rho, "dx_m": 1e-5 + 2e-7 * rho**2, "dy_m": 0.0, "dz_m": 0.0,
                          "saturated": rho > 4.0})
    table.loc[table["saturated"], "dx_m"] += 1e-3  # what saturation does to the error
    path = tmp_path / "t.csv"
    table.to_csv(path, index=False)
    assert main(["fit", str(path), "--json"]) == 0
    out = capsys.readouterr()
    rows = [g for g in json.loads(out.out)["groups"] if g["axis"] == "x"]
    assert rows[0]["n"] == 7 and abs(rows[0]["c_m_s2"] - 2e-7) < 1e-15
    assert "left out 2 trials that saturated" in out.err
    assert main(["fit", str(path), "--json", "--keep-saturated"]) == 0
    assert next(g for g in json.loads(capsys.readouterr().out)["groups"] if g["axis"] == "x")["n"] == 9
    table.iloc[:2].to_csv(path, index=False)
    assert main(["fit", str(path)]) == 0
    out = capsys.readouterr()
    assert "no more trials than the fit's 2 parameters" in out.err
    assert out.out.splitlines()[-1].split()[-1] == "-"  # no R² without a residual


@pytest.mark.e2e
@pytest.mark.skipif(not hasattr(os, "openpty"), reason="a pseudo-terminal")
@pytest.mark.parametrize(("command", "bar"), [
    (["map", "puma560", "--joints=j2=0.8:1.6:4,j3=-2.8:-2.0:3", "--chunk-size", "4"], b"chunks: 100%"),
    (["reproduce", "--quick"], b"step/s"),
])
def test_a_progress_bar_on_a_terminal_and_none_in_a_pipe(tmp_path, command, bar):
    """A map's chunks and a study's steps show tqdm's bar when stderr is a terminal; in a pipe
    (and in CI) stderr has no bar, only the command's own lines."""
    import fcntl
    import struct
    import termios

    argv = [sys.executable, "-m", "motorcap.cli", *command]
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    leader, follower = os.openpty()
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # 100 columns, as a terminal
    with subprocess.Popen([*argv, "--out", str(tmp_path / "tty")], stdout=subprocess.DEVNULL, stderr=follower,
                          env=env) as proc:
        os.close(follower)
        seen = b""
        with contextlib.suppress(OSError):  # the terminal closes with the command
            while chunk := os.read(leader, 4096):
                seen += chunk
        assert proc.wait(timeout=120) == 0
    os.close(leader)
    assert bar in seen and b"%|" in seen, seen
    piped = subprocess.run([*argv, "--out", str(tmp_path / "pipe")], capture_output=True, text=True, env=env,
                           timeout=120)
    assert piped.returncode == 0 and "%|" not in piped.stderr and bar.decode() not in piped.stderr, piped.stderr
