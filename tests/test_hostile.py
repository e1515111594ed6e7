"""Nothing breaks, nothing is lost: each case a hostile user tried is one line and exit 2 with
nothing created; signals, concurrent runs and outputs that are not files lose nothing."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from motorcap import _io
from motorcap.cli import main
from tests.conftest import DATA

ONE_ROW_LOG = ("t_s,q_des_1,q_des_2,q_des_3,q_des_4,q_des_5,q_des_6,q_meas_1,q_meas_2,q_meas_3,q_meas_4,q_meas_5,"
               "q_meas_6,distance_in,t_mt_s\n0,0,1.2,-2.5,0,0.8,0,0,1.2,-2.5,0,0.8,0,2,1\n")

def _chain(n: int, mimic: str | None = None) -> str:
    """A URDF serial chain of ``n`` revolute joints (alternating axes); with ``mimic``, the last one
    follows the one before it with that multiplier."""
    links = "".join(f'<link name="l{i}"><inertial><mass value="1"/><origin xyz="0 0 0.05"/><inertia ixx="0.01" '
                    f'iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>' for i in range(n + 1))
    joints = "".join(f'<joint name="j{i}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/><origin '
                     f'xyz="0 0 0.1"/><axis xyz="{"0 1 0" if i % 2 else "1 0 0"}"/><limit lower="-3" upper="3" '
                     f'effort="100" velocity="2"/>'
                     + (f'<mimic joint="j{i - 1}" multiplier="{mimic}"/>' if mimic and i == n - 1 else "")
                     + "</joint>" for i in range(n))
    return f'<robot name="c{n}">{links}{joints}</robot>'


def _deep_mimic(n: int) -> str:
    """A chain whose joints 2 .. n-1 each mimic the one before: one DOF moving n - 1 joints."""
    text = _chain(n)
    for i in range(2, n):
        text = text.replace(f'<parent link="l{i}"/>', f'<parent link="l{i}"/><mimic joint="j{i - 1}" multiplier="1"/>')
    return text


CASES = {  # name: (files to write, argv with {d} for the folder, expected text in the one line)
    "mimic_multiplier_1e308": ({"m.urdf": _chain(4, mimic="1e308")}, ["info", "{d}/m.urdf", "--ee", "l4"],
                               "within ±1000"),
    "q_1e308": ({}, ["pip", "puma560", "--q=1e308,0,0,0,0,0", "--qdot0=1,1,1,1,1,1"], "outside its limits"),
    "study_of_100000_mass_errors": ({"s.toml": "[study]\nmass_errors = [" + ",".join(["-0.01"] * 100_000) + "]\n"},
                                    ["study", "{d}/s.toml", "--out", "{d}/r"], "too large"),
    "study_of_100000_compared_robots": ({"s.toml": "[compare]\nrobots = [" + ",".join(['"ur5"'] * 100_000) + "]\n"},
                                        ["study", "{d}/s.toml", "--out", "{d}/r"], "rank at most 50"),
    "mimic_chain_10_deep": ({"m.urdf": _deep_mimic(12)}, ["trials", "{d}/m.urdf", "--ee", "l12", "--out",
                                                            "{d}/t.csv"], "no straight line lies"),
    "chain_of_200_joints": ({"c.urdf": _chain(200)}, ["trials", "{d}/c.urdf", "--out", "{d}/t.csv"],
                            "200 joints from the base to the end-effector"),
    "overflowing_integer": ({"x.toml": f"[robot]\nname='x'\n[[joints]]\nd_m = {10**400}\n"}, ["info", "{d}/x.toml"],
                            "must be finite"),
    "tiny_tmt_step": ({}, ["trials", "puma560", "--tmt", "0.18:1.0:1e-9", "--out", "{d}/t.csv"], "too large"),
    "closed_loop_of_hours": ({}, ["trials", "puma560", "--mode", "closed-loop", "--tmt", "0.2:3000:1", "--out",
                                  "{d}/t.csv"], "too large"),
    "huge_substeps": ({}, ["trials", "puma560", "--mode", "closed-loop", "--substeps", "99999999999999999999",
                           "--out", "{d}/t.csv"], "substeps"),
    "one_row_log": ({"log.csv": ONE_ROW_LOG}, ["convert-log", "{d}/log.csv", "puma560", "--q", "qg", "--out",
                                                "{d}/t.csv"], "at least two rows"),
    "map_outside_limits": ({}, ["map", "puma560", "--joints=j2=10:11:3", "--out", "{d}/m"], "outside the joint"),
    "bad_scheduler": ({}, ["map", "puma560", "--joints=j2=0.5:1:3", "--scheduler", "::not a url::", "--out",
                           "{d}/m"], "not a scheduler address"),
    "negative_seed": ({}, ["sweep", "puma560", "--seed=-1", "--samples", "3", "--out", "{d}/s"], "seed"),
    "reproduce_here": ({}, ["reproduce", "--out", ".", "--force"], "current folder"),
    "huge_fit_values": ({"t.csv": "distance_m,rho_per_s,dx_m,dy_m,dz_m\n0.05,1e300,1e300,0,0\n"},
                        ["fit", "{d}/t.csv"], "beyond"),
    "fifo_urdf": ({"fifo": None}, ["info", "{d}/fifo.urdf"], "not a regular file"),
    "servo_rate_1e9": ({}, ["trials", "puma560", "--mode", "closed-loop", "--servo-rate", "1e9", "--out", "{d}/t.csv"],
                       "servo rate"),
    "map_1e10_points": ({}, ["map", "puma560", "--joints=j2=0.5:1:100000,j3=-3:-2:100000", "--out", "{d}/m"],
                        "too large"),
    "samples_1e12": ({}, ["sweep", "puma560", "--samples", "1000000000000", "--out", "{d}/s"], "too large"),
    "study_tiny_step": ({"s.toml": "[study]\ntmt_s = [0.18, 1.0, 1e-9]\n"}, ["study", "{d}/s.toml", "--out", "{d}/r"],
                        "too large"),
    "duplicate_columns": ({"t.csv": "distance_m,rho_per_s,dx_m,dx_m,dy_m,dz_m\n0.05,1,0,0,0,0\n"},
                          ["fit", "{d}/t.csv"], "more than once"),
    "rho_and_tmt_disagree": ({"t.csv": "distance_m,rho_per_s,t_mt_s,dx_m,dy_m,dz_m\n0.05,1,2,0,0,0\n"},
                             ["fit", "{d}/t.csv"], "agree"),
    "mode_contradicts": ({"t.csv": "distance_mm,t_mt_s,dx_mm,dy_mm,dz_mm,mode\n50,1,0,0,0,quasi-static\n"},
                         ["fit", "{d}/t.csv"], "measured table"),
    "dh_error_on_urdf": ({}, ["sweep", str(DATA / "gripper_arm.urdf"), "--dh-sd-m", "0.05", "--samples", "3",
                              "--out", "{d}/s"], "not a DH-table robot"),
    "workers_negative": ({}, ["map", "puma560", "--joints=j2=0.5:1:3", "--workers=-1", "--out", "{d}/m"],
                         "--workers"),
    "workers_zero": ({}, ["map", "puma560", "--joints=j2=0.5:1:3", "--workers", "0", "--out", "{d}/m"], "--workers"),
    "zero_distance_sweep": ({}, ["sweep", "puma560", "--distances-in", "0", "--samples", "3", "--out", "{d}/s"],
                            "distances"),
    "all_sd_zero": ({}, ["sweep", "puma560", "--mass-sd", "0", "--samples", "3", "--out", "{d}/s"], "all are 0"),
    "study_kp_shape": ({"s.toml": "[study]\nkp = [900, 900]\n"}, ["study", "{d}/s.toml", "--out", "{d}/r"],
                       "kp = [900, 900]: need one gain per joint: 6"),
    "massless_urdf": ({"m.urdf": '<robot name="m"><link name="a"/><link name="b"/><joint name="j" type="revolute">'
                                 '<parent link="a"/><child link="b"/><origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>'
                                 '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint><link name="c"/>'
                                 '<joint name="t" type="fixed"><parent link="b"/><child link="c"/>'
                                 '<origin xyz="0.2 0 0"/></joint></robot>'},
                      ["pip", "{d}/m.urdf", "--q=0.1", "--qdot0=1"], "moves no inertia"),
    "tmt_letters": ({}, ["trials", "puma560", "--tmt", "a:b:c", "--out", "{d}/t.csv"], "START:STOP:STEP in seconds"),
    "gains_no_rate": ({}, ["trials", "puma560", "--mode", "closed-loop", "--kp=1e15,1e15,1e15,1e15,1e15,1e15",
                           "--out", "{d}/t.csv"], "no servo rate up to 1 MHz"),
    "out_dev_null": ({}, ["trials", "puma560", "--tmt", "0.5:1:0.5", "--out", "/dev/null"], "not a regular file"),
    "out_missing_folder": ({}, ["trials", "puma560", "--tmt", "0.5:1:0.5", "--out", "{d}/no/t.csv"],
                           "does not exist"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_hostile_case_is_one_line_exit_2_and_leaves_nothing(case, tmp_path, capsys, monkeypatch):
    files, argv, expected = CASES[case]
    for name, text in files.items():
        if text is None:
            os.mkfifo(tmp_path / f"{name}.urdf")
        else:
            (tmp_path / name).write_text(text)
    before = set(tmp_path.iterdir())
    monkeypatch.chdir(tmp_path)
    code = main([a.replace("{d}", str(tmp_path)) for a in argv])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and expected in err and "Traceback" not in err, err
    assert set(tmp_path.iterdir()) == before, "something was created"


def test_write_errors_name_the_users_path(tmp_path, capsys):
    folder = tmp_path / "ro"
    folder.mkdir()
    os.chmod(folder, 0o500)
    if os.access(folder, os.W_OK):  # root writes anywhere: make the folder a file's child instead
        folder = tmp_path / "file"
        folder.write_text("")
    assert main(["trials", "puma560", "--tmt", "0.5:1:0.5", "--out", str(folder / "t.csv")]) == 2
    err = capsys.readouterr().err
    assert str(folder) in err and ".part" not in err


def test_symlinked_outputs_are_refused(tmp_path, capsys):
    target = tmp_path / "real.csv"
    target.write_text("keep")
    (tmp_path / "link.csv").symlink_to(target)
    assert main(["trials", "puma560", "--tmt", "0.5:1:0.5", "--out", str(tmp_path / "link.csv")]) == 2
    assert "symbolic link" in capsys.readouterr().err and target.read_text() == "keep"
    (tmp_path / "dir").mkdir()
    (tmp_path / "dirlink").symlink_to(tmp_path / "dir")
    assert main(["reproduce", "--quick", "--out", str(tmp_path / "dirlink"), "--force"]) == 2
    assert "symbolic link" in capsys.readouterr().err


def test_a_claimed_output_is_refused_and_a_dead_claim_taken_over(tmp_path):
    out = tmp_path / "report"
    lock = tmp_path / ".report.lock"
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        lock.write_text(str(sleeper.pid))
        with pytest.raises(_io.OutputPathError, match=f"process {sleeper.pid}"), _io.claim(out):
            pass
    finally:
        sleeper.kill()
        sleeper.wait()
    with _io.claim(out):  # its process is gone: the claim is taken over
        assert lock.read_text() == str(os.getpid())
        with _io.claim(out):  # nested in the same process
            pass
        assert lock.exists()
    assert not lock.exists()


def test_staging_folders_of_dead_runs_are_removed(tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / f".report.{dead.pid}.abc.part"
    stale.mkdir()
    (stale / "half.png").write_text("x")
    mine = tmp_path / f".report.{os.getpid()}.xyz.part"
    mine.mkdir()
    assert _io.remove_dead_staging(tmp_path / "report") == [stale]
    assert not stale.exists() and mine.exists()


@pytest.mark.e2e
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_during_reproduce_leaves_nothing(tmp_path, sig):
    out = tmp_path / "report"
    proc = subprocess.Popen([sys.executable, "-m", "motorcap.cli", "reproduce", "--quick", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    deadline = time.time() + 60
    while time.time() < deadline and not list(tmp_path.glob(".report.lock")):
        time.sleep(0.05)
    time.sleep(0.5)  # let it compute a little
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode in (130, 143, 0), err
    if proc.returncode:
        assert err.strip().splitlines()[-1].startswith("motorcap: ") and "Traceback" not in err
        assert sorted(p.name for p in tmp_path.iterdir()) == []  # no report, no staging folder, no lock


@pytest.mark.e2e
def test_two_runs_to_one_folder_never_replace_each_other(tmp_path):
    out = tmp_path / "report"
    runs = [subprocess.Popen([sys.executable, "-m", "motorcap.cli", "reproduce", "--quick", "--out", str(out)],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    results = [(p.wait(timeout=300), p.stderr.read()) for p in runs]
    codes = sorted(c for c, _ in results)
    assert codes == [0, 2], results
    loser = next(e for c, e in results if c == 2)
    assert "another motorcap run" in loser or "already exists" in loser
    assert (out / "summary.json").is_file() and not list(tmp_path.glob(".*"))


def test_a_truncated_chunk_is_recomputed(tmp_path, capsys):
    argv = ["map", "puma560", "--joints=j2=0.8:1.6:4,j3=-2.8:-2.0:3", "--chunk-size", "4", "--out", str(tmp_path / "m"),
            "--json"]
    assert main(argv) == 0
    first = capsys.readouterr().out
    chunk = sorted((tmp_path / "m" / "chunks").glob("chunk_*.npz"))[1]
    chunk.write_bytes(chunk.read_bytes()[:40])  # a kill mid-write of an older version, a full disk...
    assert main(argv) == 0
    again = capsys.readouterr().out
    assert '"computed_chunks": 1' in again
    import json
    a, b = json.loads(first), json.loads(again)
    assert a["pIp_along_per_m_s2"] == b["pIp_along_per_m_s2"]


def test_map_and_sweep_use_the_gains_they_are_given(tmp_path, capsys):
    import json

    runs = {}
    for tag, extra in (("default", []), ("stiff", ["--kp=5000,5000,5000,500,500,500"])):
        assert main(["map", "puma560", "--joints=j2=0.8:1.6:3", "--out", str(tmp_path / tag), "--json", *extra]) == 0
        runs[tag] = json.loads(capsys.readouterr().out)["pIp_along_per_m_s2"]["median"]
    assert runs["stiff"] != runs["default"]


def test_a_huge_human_table_is_refused_before_it_is_read(tmp_path, capsys, monkeypatch):
    """Estimated from the file's size (and checked while reading): one line, exit 2, quickly."""
    monkeypatch.setattr("motorcap.human.datasets.MAX_HUMAN_ROWS", 1000)
    big = tmp_path / "h.csv"
    big.write_text("amplitude_in,width_in,mt_ms\n" + "4,0.25,400\n" * 5000)
    assert main(["feasibility", "puma560", "--human", str(big)]) == 2
    err = capsys.readouterr().err
    assert "about 5,0" in err and "1,000" in err and len(err.strip().splitlines()) == 1
    # a file whose first lines are long comments looks short: the rows read are counted too
    tricky = tmp_path / "t.csv"
    tricky.write_text("#" + "x" * 70_000 + "\namplitude_in,width_in,mt_ms\n" + "4,0.25,400\n" * 1100)
    assert main(["feasibility", "puma560", "--human", str(tricky)]) == 2
    assert "more than 1,000 rows" in capsys.readouterr().err


def _processes_naming(text: str) -> list[int]:
    """Processes whose command line contains ``text`` (Linux /proc)."""
    found = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/cmdline", "rb") as f:
                    if text.encode() in f.read():
                        found.append(int(entry))
            except OSError:
                continue
    return found


@pytest.mark.e2e
@pytest.mark.skipif(not os.path.isdir("/proc"), reason="Linux /proc")
def test_a_map_interrupted_while_it_computes_leaves_no_map_and_no_process(tmp_path):
    """Ctrl-C from the terminal (SIGINT to the whole process group) while the map's chunks are
    computed on threads: one line from the command, exit 130, neither ``map.nc`` nor the heat map
    written (the chunks done so far are kept, for the next run to resume), nothing left running."""
    out = tmp_path / "stopped-map"
    proc = subprocess.Popen([sys.executable, "-m", "motorcap.cli", "map", "puma560",
                             "--joints=j2=0.5:2:900,j3=-3:-1.5:900", "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
                            start_new_session=True)
    deadline = time.time() + 60
    while time.time() < deadline and not list(out.glob("chunks/*.npz")):  # computing: a first chunk saved
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and err.count("\n") == 1 and "interrupted" in err and "Traceback" not in err, err
    assert not (out / "map.nc").exists() and not (out / "map_heatmaps.png").exists()
    assert _processes_naming(str(out)) == []
