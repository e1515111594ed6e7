"""The experiment on a real arm, end to end, against a stand-in that shares none of motorcap's
code (tests/standin.py: a MuJoCo arm, its own servo, rosbag2 files written by rosbags).

The path a user runs, through the CLI: ``experiment plan`` → the stand-in runs the plan and
records a bag → ``experiment ingest`` → ``experiment identify``.  Judged against the stand-in's
own truth: its end-effector site at each t_G, its mass error and its friction.
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import integrate

from motorcap.cli import main
from motorcap.experiment import read_plan
from motorcap.experiment.plan import trapezoid_path
from tests import standin
from tests.conftest import cli_error

pytestmark = [pytest.mark.e2e, pytest.mark.slow]
pytest.importorskip("mujoco")
pytest.importorskip("rosbags")

OFFSET_NS = 1_765_432_100_123_456_789  # the stand-in's clock: 2025, plus a fraction of a second

# two stand-ins: different servo rates, mass errors, friction, noise, recording rates and formats
SCENARIOS = {
    "1kHz-mcap-jazzy": dict(servo_rate=1000.0, mass_error=-0.03, frictionloss=(0.8, 0.8, 0.3), noise_rad=2e-6,
                            quantization_rad=1e-6, storage="mcap", distro="jazzy", joint_state_every=1,
                            controller_every=10, offset_ns=OFFSET_NS),
    "500Hz-sqlite-humble": dict(servo_rate=500.0, mass_error=0.02, frictionloss=(0.5, 1.2, 0.4), noise_rad=5e-6,
                                quantization_rad=0.0, storage="sqlite3", distro="humble", joint_state_every=1,
                                controller_every=25, offset_ns=OFFSET_NS + 7_654_321_000),
}


@pytest.fixture(scope="module")
def arm_urdf(tmp_path_factory) -> Path:
    return standin.write_urdf(tmp_path_factory.mktemp("arm"))


def _plan(urdf: Path, out: Path, *extra: str) -> Path:
    assert main(["experiment", "plan", str(urdf), "--dwell", "0.5", "--out", str(out), *extra]) == 0
    return out


_RECORDED: dict[str, tuple] = {}


def _record(name: str, arm_urdf: Path, tmp_path_factory) -> tuple:
    """(scenario, plan folder, bag path, stand-in run) of one scenario, recorded once per session."""
    if name not in _RECORDED:
        sc = SCENARIOS[name]
        folder = tmp_path_factory.mktemp(name)
        plan = _plan(arm_urdf, folder / "plan", f"--servo-rate={sc['servo_rate']:g}")
        run = standin.run_plan(plan, mass_error=sc["mass_error"], frictionloss=sc["frictionloss"],
                               servo_rate=sc["servo_rate"], noise_rad=sc["noise_rad"],
                               quantization_rad=sc["quantization_rad"], seed=3)
        bag = standin.write_bag(folder / "bag", run, storage=sc["storage"], distro=sc["distro"],
                                clock_offset_ns=sc["offset_ns"], joint_state_every=sc["joint_state_every"],
                                controller_every=sc["controller_every"])
        if sc["storage"] == "mcap":
            bag = next(bag.glob("*.mcap"))  # the bare MCAP file, as users copy it off the robot
        _RECORDED[name] = (sc, plan, bag, run)
    return _RECORDED[name]


@pytest.fixture(scope="module", params=sorted(SCENARIOS))
def recorded(request, arm_urdf, tmp_path_factory):
    """Each scenario's (scenario, plan folder, bag path, stand-in run)."""
    return _record(request.param, arm_urdf, tmp_path_factory)


@pytest.fixture(scope="module")
def jazzy(arm_urdf, tmp_path_factory):
    """The 1 kHz stand-in recorded as a bare MCAP file with Jazzy's controller state."""
    return _record("1kHz-mcap-jazzy", arm_urdf, tmp_path_factory)


@pytest.fixture(scope="module")
def humble(arm_urdf, tmp_path_factory):
    """The 500 Hz stand-in recorded as a sqlite3 bag folder with Humble's controller state."""
    return _record("500Hz-sqlite-humble", arm_urdf, tmp_path_factory)


def _ingest(bag: Path, plan: Path, out: Path, *extra: str) -> pd.DataFrame:
    assert main(["experiment", "ingest", str(bag), "--plan", str(plan), "--out", str(out), *extra]) == 0
    return pd.read_csv(out)


def test_ingest_recovers_the_stand_ins_errors_within_the_stated_bound(recorded, tmp_path, capsys):
    sc, plan, bag, run = recorded
    table = _ingest(bag, plan, tmp_path / "trials.csv", "--json")
    summary = json.loads(capsys.readouterr().out)
    assert summary["alignment"] == "reference" and summary["trials"] == len(run.trial_ids) == 16
    # the clock offset is found to the microsecond (stamps are integer ns since 1970)
    assert abs(summary["time_offset_s"] - sc["offset_ns"] * 1e-9) < 1e-6
    assert summary["time_offset_spread_s"] < 1e-6
    d = table[["dx_m", "dy_m", "dz_m"]].to_numpy()
    bound = table[["bound_dx_m", "bound_dy_m", "bound_dz_m"]].to_numpy()
    err = np.abs(d - run.true_d)
    assert np.all(err <= bound), (err / bound).max()
    # the bound is not vacuous: a few encoder noise σ through the Jacobian, not the error itself
    assert bound.max() < 0.03 * np.abs(run.true_d).max()
    # the encoder noise is estimated from the rests: within 30 % of the stand-in's
    sigma = np.array(summary["encoder_sigma_rad"])
    assert np.allclose(sigma, sc["noise_rad"], rtol=0.3), sigma
    assert table["mode"].eq("measured").all() and table["stopped_at_e"].all()
    assert (table["samples_near_g"] >= 3).all()


def test_identify_holds_the_true_mass_error_and_friction_in_its_interval(recorded, tmp_path, capsys):
    sc, plan, bag, _ = recorded
    _ingest(bag, plan, tmp_path / "trials.csv")
    capsys.readouterr()
    assert main(["experiment", "identify", str(tmp_path / "trials.csv"), "--plan", str(plan), "--json"]) == 0
    fit = json.loads(capsys.readouterr().out)
    p = fit["parameters"]
    delta = p["mass_error"]
    assert abs(delta["estimate"] - sc["mass_error"]) <= delta["ci95"], delta
    assert delta["ci95"] < 0.2 * abs(sc["mass_error"])  # an interval that says something
    # the moving joints' Coulomb friction (the yaw joint is still in this task)
    for name, true in zip(("shoulder_pitch", "elbow"), sc["frictionloss"][1:], strict=True):
        c = p[f"coulomb_{name}_nm"]
        assert abs(c["estimate"] - true) <= c["ci95"] and c["ci95"] < 0.1 * true, (name, c)
    assert fit["explained"] > 0.999
    # with viscous coefficients too: the stand-in's damping is the model's, so they come out at 0
    assert main(["experiment", "identify", str(tmp_path / "trials.csv"), "--plan", str(plan), "--json",
                 "--friction", "viscous"]) == 0
    p = json.loads(capsys.readouterr().out)["parameters"]
    assert abs(p["mass_error"]["estimate"] - sc["mass_error"]) <= p["mass_error"]["ci95"]
    for name in ("shoulder_pitch", "elbow"):
        v = p[f"viscous_{name}_nms"]
        assert abs(v["estimate"]) <= v["ci95"] < 0.05, (name, v)


def test_the_sqlite_bag_folder_and_csv_log_give_the_same_errors(humble, tmp_path):
    """The bag folder (metadata.yaml beside the storage file) reads as the file does, and the same
    samples as a joint-log CSV give the same errors at G."""
    _, plan, bag, run = humble
    a = _ingest(bag, plan, tmp_path / "a.csv")
    b = _ingest(next(bag.glob("*.db3")), plan, tmp_path / "b.csv")
    assert np.array_equal(a[["dx_m", "dy_m", "dz_m"]].to_numpy(), b[["dx_m", "dy_m", "dz_m"]].to_numpy())
    log = pd.DataFrame({"t_s": run.t + 12.5})
    for j in range(3):
        log[f"q_des_{j + 1}"] = run.reference[:, j]
    for j in range(3):
        log[f"q_meas_{j + 1}"] = run.measured[:, j]
    log.to_csv(tmp_path / "log.csv", index=False, float_format="%.17g")
    c = _ingest(tmp_path / "log.csv", plan, tmp_path / "c.csv")
    bound = c[["bound_dx_m", "bound_dy_m", "bound_dz_m"]].to_numpy()
    assert np.all(np.abs(c[["dx_m", "dy_m", "dz_m"]].to_numpy() - run.true_d) <= bound)
    assert np.allclose(c["time_offset_s"], 12.5, atol=1e-9)


def test_a_log_of_some_trials_gives_those_and_names_the_missing(jazzy, tmp_path, capsys):
    sc, plan, _, run = jazzy
    p = read_plan(plan)
    cut = p.trials[6].t_end_s  # the recording stopped after trial 6
    keep = run.t <= cut
    part = standin.Run(run.t[keep], run.measured[keep], run.reference[keep], run.true_d[:7], run.trial_ids[:7])
    short = standin.write_bag(tmp_path / "short", part, clock_offset_ns=sc["offset_ns"])
    table = _ingest(short, plan, tmp_path / "t.csv", "--json")
    out = json.loads(capsys.readouterr().out)
    assert table["plan_trial"].tolist() == list(range(7))
    assert out["missing_trials"] == list(range(7, 16))
    assert any("9 of 16 trials not measured" in n for n in out["notes"])
    assert np.all(np.abs(table[["dx_m", "dy_m", "dz_m"]].to_numpy() - run.true_d[:7])
                  <= table[["bound_dx_m", "bound_dy_m", "bound_dz_m"]].to_numpy())


def test_goals_sent_apart_are_aligned_trial_by_trial(jazzy, tmp_path, capsys):
    """The plan run as one goal per trial, each sent 0.7 s after the last ended: the log has a gap
    before every trial and the clock drifts by 10.5 s over the run; every trial is still found."""
    sc, plan, _, run = jazzy
    p = read_plan(plan)
    ends = np.array([tr.t_end_s for tr in p.trials])
    shifted = standin.Run(run.t + 0.7 * np.searchsorted(ends, run.t, side="left"), run.measured, run.reference,
                          run.true_d, run.trial_ids)
    bag = standin.write_bag(tmp_path / "apart", shifted, clock_offset_ns=sc["offset_ns"])
    table = _ingest(bag, plan, tmp_path / "t.csv", "--json")
    out = json.loads(capsys.readouterr().out)
    assert len(table) == 16 and abs(out["time_offset_spread_s"] - 10.5) < 1e-6
    assert np.all(np.abs(table[["dx_m", "dy_m", "dz_m"]].to_numpy() - run.true_d)
                  <= table[["bound_dx_m", "bound_dy_m", "bound_dz_m"]].to_numpy())


def test_stamp_jitter_widens_the_bound_to_cover_it(jazzy, tmp_path):
    """Joint-state stamps off by 30 µs (σ) from the instant the encoders were read: the bound takes
    the jitter estimated from the stamps, and the errors stay inside it."""
    sc, plan, _, run = jazzy
    bag = standin.write_bag(tmp_path / "jitter", run, clock_offset_ns=sc["offset_ns"], jitter_s=30e-6, seed=5)
    table = _ingest(bag, plan, tmp_path / "t.csv")
    err = np.abs(table[["dx_m", "dy_m", "dz_m"]].to_numpy() - run.true_d)
    bound = table[["bound_dx_m", "bound_dy_m", "bound_dz_m"]].to_numpy()
    assert np.all(err <= bound), (err / bound).max()
    assert err.max() > 4e-6  # the jitter does move the measurement: beyond the bound without it (~3 µm)


def test_joint_states_alone_are_aligned_by_the_motion_with_a_warning(jazzy, tmp_path, capsys):
    sc, plan, _, run = jazzy
    bare = standin.write_bag(tmp_path / "bare", run, clock_offset_ns=sc["offset_ns"], controller=False)
    table = _ingest(bare, plan, tmp_path / "t.csv", "--json")
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert out["alignment"] == "measured motion" and len(table) == 16
    # matched over the slow moves into each trial, the unmodelled friction reads as a lag: a few ms
    assert abs(out["time_offset_s"] - sc["offset_ns"] * 1e-9) < 6e-3
    assert "the error along the motion is not measured" in captured.err


def test_time_offset_option_overrides_the_alignment(jazzy, tmp_path):
    sc, plan, bag, _ = jazzy
    given = _ingest(bag, plan, tmp_path / "g.csv", f"--time-offset={sc['offset_ns'] * 1e-9!r}")
    found = _ingest(bag, plan, tmp_path / "f.csv")
    assert np.allclose(given[["dx_m", "dy_m", "dz_m"]], found[["dx_m", "dy_m", "dz_m"]], rtol=0, atol=1e-9)


# --- the plan itself --------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def plan_dir(arm_urdf, tmp_path_factory) -> Path:
    return _plan(arm_urdf, tmp_path_factory.mktemp("p") / "plan")


def test_the_reference_is_the_trapezoid_through_s_and_g_to_e(plan_dir):
    """At t_S and t_G the reference is at S and G with the cruise velocity θ_diff/T_mt, at t_E at E
    at rest; velocity and acceleration are the derivatives of position (finite differences)."""
    p = read_plan(plan_dir)
    task = p.task
    for tr in p.trials:
        th = task.theta_diff[tr.distance_index]
        q, qd, _ = p.reference(np.array([tr.t_s_s, tr.t_g_s, tr.t_e_s, tr.t_motion_s]))
        np.testing.assert_allclose(q[0], task.q_start[tr.distance_index], atol=1e-12)
        np.testing.assert_allclose(q[1], task.q_goal, atol=1e-12)
        np.testing.assert_allclose(q[2], task.q_end[tr.distance_index], atol=1e-12)
        np.testing.assert_allclose(qd[:2], np.tile(th / tr.t_mt_s, (2, 1)), rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(qd[2:], 0.0, atol=1e-12)
    t = np.linspace(0.0, p.duration_s, 200_001)
    q, qd, qdd = p.reference(t)
    h = t[1] - t[0]
    assert np.max(np.abs(np.gradient(q, h, axis=0) - qd)) < 2e-3 * np.max(np.abs(qd))
    smooth = np.all(np.abs(np.diff(qdd, axis=0)) < 1e-6, axis=1)  # away from the acceleration steps
    fd = np.gradient(qd, h, axis=0)
    assert np.max(np.abs(fd - qdd)[1:-1][smooth[1:] & smooth[:-1]]) < 1e-4 * np.max(np.abs(qdd))


def test_trapezoid_path_integrates_its_own_velocity():
    """Path = ∫ speed (scipy's adaptive quadrature), at every phase; it stops exactly at its length."""
    rho, margin, t_dec, length = 2.5, 0.3, 0.7, 1.6
    accel = rho**2 / (2 * margin)
    s_dec = margin + rho * (t_dec - rho / accel)
    decel = rho**2 / (2 * (length - s_dec))
    t_stop = t_dec + rho / decel
    for t in (0.1, 0.5, 0.75, t_stop, 1.2):
        s, _, _ = trapezoid_path(np.array([t]), rho, accel, t_dec, decel, length)
        ds = integrate.quad(lambda x: float(trapezoid_path(np.array([x]), rho, accel, t_dec, decel, length)[1][0]),
                            0.0, t, points=[rho / accel, t_dec, t_stop], epsabs=1e-13, limit=200)[0]
        assert abs(s[0] - ds) < 1e-11, t
    assert trapezoid_path(np.array([t_stop + 1e-9]), rho, accel, t_dec, decel, length)[0][0] == length


def test_the_plan_files_are_deterministic_and_consistent(plan_dir, arm_urdf, tmp_path):
    again = _plan(arm_urdf, tmp_path / "again")
    names = sorted(p.relative_to(plan_dir).as_posix() for p in plan_dir.rglob("*") if p.is_file())
    assert "plan.mcap" in names and "trajectories.csv" in names and "goals/trial_015.json" in names
    for name in names:
        assert (plan_dir / name).read_bytes() == (again / name).read_bytes(), name
    p = read_plan(plan_dir)
    csv = pd.read_csv(plan_dir / "trajectories.csv")
    assert list(csv.columns[:4]) == ["trial", "t_s", "q_shoulder_yaw_rad", "q_shoulder_pitch_rad"]
    assert set(csv["trial"]) == {-1, *range(16)}
    np.testing.assert_allclose(np.diff(csv["t_s"]), 1 / 500, rtol=1e-9)
    meta = json.loads((plan_dir / "plan.json").read_text())
    assert meta["joint_names"] == ["shoulder_yaw", "shoulder_pitch", "elbow"] and meta["rate_hz"] == 500
    for tr in meta["trials"]:
        assert tr["t_move_s"] <= tr["t_rest_s"] < tr["t_motion_s"] < tr["t_s_s"] < tr["t_g_s"] < tr["t_e_s"]
        assert len(tr["predicted_quasi_static_d_m"]) == 3
    # the rosbag2: one JointTrajectory per trial whose points are the CSV's samples
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    with Reader(plan_dir / "plan.mcap") as reader:
        msgs = [store.deserialize_cdr(raw, c.msgtype) for c, _, raw in reader.messages()]
        assert {c.topic for c in reader.connections} == {"/motorcap/plan"}
    assert len(msgs) == 16
    m = msgs[3]
    tr = p.trials[3]
    t0 = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
    assert abs(t0 - tr.t_move_s) < 1e-9 and list(m.joint_names) == list(p.joint_names)
    times = np.array([pt.time_from_start.sec + pt.time_from_start.nanosec * 1e-9 for pt in m.points]) + t0
    rows = csv[(csv["t_s"] > tr.t_move_s + 1e-9) & (csv["t_s"] <= tr.t_end_s + 1e-9)]
    np.testing.assert_allclose(times, rows["t_s"], atol=1e-9)
    np.testing.assert_allclose(np.array([pt.positions for pt in m.points]),
                               rows[[f"q_{n}_rad" for n in p.joint_names]], rtol=0, atol=1e-15)
    goal = json.loads((plan_dir / "goals" / "trial_003.json").read_text())
    assert goal["trajectory"]["joint_names"] == list(p.joint_names)
    assert len(goal["trajectory"]["points"]) == len(m.points)


def test_a_plan_beyond_the_limits_is_refused_before_writing(arm_urdf, tmp_path, capsys):
    out = tmp_path / "fast"
    line = cli_error(capsys, ["experiment", "plan", str(arm_urdf), "--tmt", "0.05:0.1:0.05", "--out", str(out)],
                     "beyond 90% of its limit 3 rad/s")
    assert re.search(r"trial \d+ \(D = \d+ in, T_mt = 0.05 s\): joint \w+ needs -?[\d.]+ rad/s at t = [\d.]+ s", line)
    assert "--tmt" in line
    assert not out.exists() and not list(tmp_path.iterdir())


def test_the_puma_plan_leaves_out_what_its_torques_cannot_do(tmp_path, capsys):
    assert main(["experiment", "plan", "puma560", "--out", str(tmp_path / "p")]) == 0
    captured = capsys.readouterr()
    assert "left out the condition D = 16 in, MT = 0.388 s: joint j2 needs" in captured.err
    assert "wrote the plan of 15 trials" in captured.out
    cli_error(capsys, ["experiment", "plan", "puma560", "--fitts-speeds", "--out", str(tmp_path / "q")],
              "beyond 90% of its limit 97 N·m")
    assert not (tmp_path / "q").exists()


# --- logs that must be refused -----------------------------------------------------------------------------


def test_hostile_and_wrong_logs_are_one_line_and_exit_2(jazzy, tmp_path, capsys):
    _, plan, bag, run = jazzy
    out = tmp_path / "t.csv"
    args = ["--plan", str(plan), "--out", str(out)]
    # truncated
    cut = tmp_path / "cut.mcap"
    data = bag.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    cli_error(capsys, ["experiment", "ingest", str(cut), *args], "cut.mcap")
    # garbage, an empty file, a folder without metadata
    (tmp_path / "junk.mcap").write_bytes(b"\x89MCAP0\r\n" + bytes(range(256)) * 10)
    cli_error(capsys, ["experiment", "ingest", str(tmp_path / "junk.mcap"), *args], "junk.mcap")
    (tmp_path / "empty.db3").write_bytes(b"")
    cli_error(capsys, ["experiment", "ingest", str(tmp_path / "empty.db3"), *args], "empty.db3")
    (tmp_path / "folder").mkdir()
    cli_error(capsys, ["experiment", "ingest", str(tmp_path / "folder"), *args], "without metadata.yaml")
    # NaN in the positions
    nan = standin.Run(run.t, run.measured.copy(), run.reference, run.true_d, run.trial_ids)
    nan.measured[5000, 1] = np.nan
    cli_error(capsys, ["experiment", "ingest", str(standin.write_bag(tmp_path / "nan", nan,
                                                                     clock_offset_ns=OFFSET_NS)), *args],
              "non-finite value")
    # the right topic name with the wrong message type
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    wrong = tmp_path / "wrong"
    with Writer(wrong, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection("/joint_states", "std_msgs/msg/String", typestore=store)
        for k in range(10):
            w.write(c, k * 1_000_000, store.serialize_cdr(store.types["std_msgs/msg/String"](data="q"),
                                                          "std_msgs/msg/String"))
    cli_error(capsys, ["experiment", "ingest", str(wrong), *args], "has no sensor_msgs/msg/JointState")
    # another robot: its joints have other names
    other = standin.write_bag(tmp_path / "other", run, clock_offset_ns=OFFSET_NS, names=("a1", "a2", "a3"))
    cli_error(capsys, ["experiment", "ingest", str(other), *args], "has no joint shoulder_yaw")
    # another plan: the same arm, another task
    other_plan = tmp_path / "other_plan"
    assert main(["experiment", "plan", str(read_plan(plan).robot), "--dwell", "0.8", "--direction", "x",
                 "--out", str(other_plan)]) == 0
    capsys.readouterr()
    cli_error(capsys, ["experiment", "ingest", str(bag), "--plan", str(other_plan), "--out", str(out)],
              "does not follow the plan")
    assert not out.exists()


def test_a_bag_of_a_hundred_million_messages_is_refused_before_reading(humble, tmp_path, capsys):
    _, plan, bag, _ = humble
    big = tmp_path / "big"
    shutil.copytree(bag, big)
    meta = (big / "metadata.yaml").read_text()
    assert meta.count("message_count:") >= 3  # the bag's and each topic's
    meta = re.sub(r"message_count: \d+", "message_count: 100000000", meta)
    (big / "metadata.yaml").write_text(meta)
    cli_error(capsys, ["experiment", "ingest", str(big), "--plan", str(plan), "--out", str(tmp_path / "t.csv")],
              "100,000,000 messages")


@pytest.mark.parametrize("name", ["ur5", "panda", "lerobot/so101"])
def test_plan_ingest_identify_on_published_arms_with_no_option(name, tmp_path, capsys):
    """The whole path on published arms, nothing but the robot's name: a plan, a joint log of an arm
    that tracks it with a constant 0.1 mrad lag of every joint plus noise (CSV), its ingestion (the
    errors at G are FK(q_G - 1e-4) - FK(q_G), to the stated bound) and its identification."""
    import motorcap

    if name not in motorcap.published_robots():
        pytest.skip(f"{name}'s package is not installed")

    plan_dir = tmp_path / "plan"
    assert main(["experiment", "plan", name, "--out", str(plan_dir)]) == 0
    p = read_plan(plan_dir)
    t = p.sample_times()
    q, _, _ = p.reference(t)
    rng = np.random.default_rng(0)
    log = pd.DataFrame({"t_s": t + 100.0})
    for j in range(p.dof):
        log[f"q_des_{j + 1}"] = q[:, j]
    for j in range(p.dof):
        log[f"q_meas_{j + 1}"] = q[:, j] - 1e-4 + rng.normal(0.0, 1e-6, t.size)
    log.to_csv(tmp_path / "log.csv", index=False, float_format="%.17g")
    table = _ingest(tmp_path / "log.csv", plan_dir, tmp_path / "trials.csv")
    robot = motorcap.load_robot(name)
    expect = (robot.forward_kinematics(p.task.q_goal - 1e-4).position
              - robot.forward_kinematics(p.task.q_goal).position)
    err = np.abs(table[["dx_m", "dy_m", "dz_m"]].to_numpy() - expect)
    assert np.all(err <= table[["bound_dx_m", "bound_dy_m", "bound_dz_m"]].to_numpy())
    capsys.readouterr()
    assert main(["experiment", "identify", str(tmp_path / "trials.csv"), "--plan", str(plan_dir), "--json"]) == 0
    fit = json.loads(capsys.readouterr().out)
    assert np.isfinite(fit["parameters"]["mass_error"]["estimate"]) and fit["trials"] == len(table)


def test_a_study_shows_the_measured_points_and_the_identified_model_error(jazzy, arm_urdf, tmp_path, capsys):
    """`[measured] plan + log` in a study: the report has the measured trials, the identification
    and the measured pI_p beside the analytic one; the study takes the plan's task and servo."""
    sc, plan, bag, _ = jazzy
    study = tmp_path / "study.toml"
    study.write_text(f'[study]\nrobot = "{arm_urdf}"\ntmt_s = [0.3, 1.0, 0.1]\n[closed_loop]\nenabled = false\n'
                     f'[measured]\nplan = "{plan}"\nlog = "{bag}"\n')
    out = tmp_path / "report"
    assert main(["study", str(study), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "the arm behaves as if its model's masses were off by" in err
    s = json.loads((out / "summary.json").read_text())
    m = s["measured"]
    assert m["trials"] == 16 and len(m["pIp"]) == 4
    delta = m["identification"]["parameters"]["mass_error"]
    assert abs(delta["estimate"] - sc["mass_error"]) <= delta["ci95"]
    assert s["parameters"]["q_goal_rad"] == read_plan(plan).task.q_goal.tolist()
    trials = pd.read_csv(out / "trials.csv")
    assert (trials["mode"] == "measured").sum() == 16
    page = (out / "report.html").read_text()
    assert "Measured on the arm" in page and "measured pI<sub>p</sub>" in page


def test_a_study_log_without_its_plan_is_refused(tmp_path, capsys):
    study = tmp_path / "s.toml"
    study.write_text('[measured]\nlog = "run.mcap"\n')
    cli_error(capsys, ["study", str(study), "--out", str(tmp_path / "r")], "a log is read against its plan")
