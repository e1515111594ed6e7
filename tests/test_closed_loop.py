"""The closed-loop experiment: agreement with quasi-static theory, integrator accuracy,
energy conservation, saturation, reproducibility, bad input; measured trials."""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pandas as pd
import pytest

import motorcap
from motorcap.cli import main
from motorcap.control.controller import default_controller
from motorcap.dynamics.energy import kinetic_energy, potential_energy
from motorcap.task import choose_task, reaching_task, tmt_sweep
from motorcap.trials.agreement import agreement
from motorcap.trials.closed_loop import closed_loop_trials, simulate
from motorcap.trials.measured import errors_from_joint_log, normalize_measured
from motorcap.trials.quasi_static import speeds_grid
from motorcap.trials.servo import ServoSettings, choose_servo
from motorcap.units import INCH
from tests.conftest import file_error

pytestmark = [pytest.mark.slow]


@pytest.fixture(scope="module")
def task(puma):
    return reaching_task(puma, puma.configuration("qg"), np.array([2.0, 16.0]) * INCH)


def joint_errors(table, prefix=""):
    cols = [f"{prefix}e{i}_rad" for i in range(1, 7)]
    return table[cols].to_numpy()


def test_long_cruise_matches_quasi_static_within_1_percent(puma, task):
    """PUMA 560, δ = -1 %, friction errors off: e at G ≈ K (τ_actual - τ_model)."""
    table = closed_loop_trials(puma, task, [-0.01], speeds_grid(task, [2.0]))
    e, e_qs = joint_errors(table), joint_errors(table, "qs_")
    rel = np.linalg.norm(e - e_qs, axis=-1) / np.linalg.norm(e_qs, axis=-1)
    assert rel[0] < 0.01, rel  # D = 2 in, T_mt = 2 s
    assert not table["saturated"].any()
    # the Cartesian error too
    d = table[["dx_m", "dy_m", "dz_m"]].to_numpy()
    d_qs = table[["qs_dx_m", "qs_dy_m", "qs_dz_m"]].to_numpy()
    assert np.linalg.norm(d[0] - d_qs[0]) / np.linalg.norm(d_qs[0]) < 0.01


def test_step_halving_changes_error_by_less_than_0_1_percent(puma, task):
    """With the PUMA's Coulomb friction (the stiff part near rest), at the friction-sensitive corner
    of the grid too (δ = -0.2 %, D = 2 in, T_mt = 0.2 s): halving every step moves d_x and d_z by
    < 0.05 %, the whole joint error by < 0.1 %."""
    speeds = speeds_grid(task, [0.2, 0.3, 1.0])
    one = closed_loop_trials(puma, task, [-0.01, -0.002], speeds, settings=ServoSettings(substeps=1))
    two = closed_loop_trials(puma, task, [-0.01, -0.002], speeds, settings=ServoSettings(substeps=2))
    e1, e2 = joint_errors(one), joint_errors(two)
    change = np.linalg.norm(e1 - e2, axis=-1) / np.linalg.norm(e2, axis=-1)
    ok = ~one["saturated"].to_numpy()  # clipping at the torque limit is a discontinuity: judged apart
    assert ok.sum() >= 8 and change[ok].max() < 1e-3, change
    for col in ("dx_m", "dz_m"):
        rel = np.abs(one[col] - two[col]) / np.abs(two[col])
        assert rel[ok].max() < 5e-4, (col, rel[ok].max())
    assert one["saturated"].tolist() == two["saturated"].tolist()


def test_energy_is_conserved_without_controller_and_friction(puma):
    q0 = puma.configuration("qg")[None]
    v0 = np.array([[0.5, -1.0, 1.0, 0.5, -0.5, 1.0]])
    one = np.ones(1)
    res = simulate(puma, puma, None, q0, np.zeros((1, 6)), one, one, np.array([1.0]), np.array([1.0]),
                   ServoSettings(), record_every=1, start_velocity=v0, friction=False)
    traj = res["trajectory"][0, : res["ticks"][0]]
    q, qd = traj[:, :6], traj[:, 6:]
    energy = kinetic_energy(puma, q, qd) + potential_energy(puma, q)
    e0 = kinetic_energy(puma, q0[0], v0[0]) + potential_energy(puma, q0[0])
    assert np.abs(q[-1] - q0[0]).max() > 0.5  # it really moved (fell) over the second
    assert np.abs(energy - e0).max() / abs(e0) < 1e-6
    assert kinetic_energy(puma, q[-1], qd[-1]) > 10.0


def test_saturation_never_exceeds_torque_limits(puma, task):
    weak = puma.replace(joints=tuple(dataclasses.replace(j, torque_limit=j.torque_limit * 0.6) for j in puma.joints))
    table = closed_loop_trials(weak, task, [-0.01], speeds_grid(task, [0.25]))
    assert table["saturated"].any()
    assert (table["peak_torque_ratio"] > 1).any()
    assert (table["peak_applied_torque_ratio"] <= 1.0 + 1e-15).all()
    cmp = agreement(table)
    assert "torque saturation" in set(cmp["reason"])


def test_same_seed_bit_identical_tables(puma, task):
    s = ServoSettings(noise_rad=2e-5, quantization_rad=1e-5, seed=7)
    speeds = speeds_grid(task, [0.5])
    a = closed_loop_trials(puma, task, [-0.01], speeds, settings=s)
    b = closed_loop_trials(puma, task, [-0.01], speeds, settings=s)
    assert a.to_csv(float_format="%.17g") == b.to_csv(float_format="%.17g")
    c = closed_loop_trials(puma, task, [-0.01], speeds, settings=dataclasses.replace(s, seed=8))
    assert not np.array_equal(a["dx_m"], c["dx_m"])


def test_the_table_does_not_depend_on_the_threads(puma, task, monkeypatch):
    """Groups of trials are handed to threads as they free up (longest first): one thread or two,
    and beside a busy process, the same bits."""
    from motorcap.dynamics import threads
    from motorcap.trials import closed_loop

    s = ServoSettings(noise_rad=2e-5, seed=3)
    speeds = speeds_grid(task, np.linspace(0.3, 1.3, 11))
    monkeypatch.setattr(closed_loop, "threads_deserved", lambda *a, **k: 1)
    one = closed_loop_trials(puma, task, [-0.01, -0.002], speeds, settings=s)
    monkeypatch.setattr(closed_loop, "threads_deserved", lambda *a, **k: 2)
    two = closed_loop_trials(puma, task, [-0.01, -0.002], speeds, settings=s)
    assert one.to_csv(float_format="%.17g") == two.to_csv(float_format="%.17g")
    monkeypatch.undo()
    monkeypatch.setattr(threads, "idle_cpus", lambda samples=1: 1)  # another process holds a core
    assert threads.threads_deserved(100, seconds_each=1e-3, pieces=True) == min(2, threads.allowed_threads())
    assert threads.threads_deserved(100, seconds_each=1e-3) == 1


def test_a_trial_does_not_depend_on_its_batch(puma, task):
    """Trials run in lock-step lanes; a trial's result is the same alone or among others."""
    speeds = speeds_grid(task, np.linspace(0.3, 1.3, 11))  # 22 trials: not whole lanes
    together = closed_loop_trials(puma, task, [-0.01], speeds)
    for i in (0, 13, 21):
        alone = closed_loop_trials(puma, task, [-0.01], speeds.take([i]))
        assert np.array_equal(joint_errors(alone)[0], joint_errors(together)[i])


def test_several_actual_robots_in_one_call(puma, task):
    """Trials of robots of different structures (a DH error unfolds the twists) in one call
    equal the same trials run robot by robot."""
    from motorcap.robots.dh import with_dh_error

    robots = [puma.with_mass_error(-0.01), with_dh_error(puma, alpha=1e-3), puma.with_mass_error(-0.002)]
    T = np.array([0.4, 0.6, 0.5, 0.8, 0.45])
    which = np.array([0, 1, 2, 1, 0])
    idx = np.array([0, 1, 1, 0, 1])
    args = (task.q_pre[idx], task.theta_diff[idx], 1 / T, 1 / T**2 / (2 * task.margin), 1.7 * T, 1.7 * T + 1e-3)
    ctrl = default_controller(puma, task.q_goal)
    together = simulate(puma, robots, ctrl, *args, ServoSettings(), actual_index=which, record_every=100)
    assert together["trajectory"].shape == (5, 15, 12)  # up to 1.7 s + 1 ms, every 0.1 s
    for b in range(5):
        alone = simulate(puma, robots[which[b]], ctrl, *(x[[b]] for x in args), ServoSettings(), record_every=100)
        assert np.array_equal(alone["q"][0], together["q"][b]) and alone["ticks"][0] == together["ticks"][b]
        k = alone["trajectory"].shape[1]
        assert np.array_equal(alone["trajectory"][0], together["trajectory"][b, :k])
    with pytest.raises(motorcap.InvalidParameterError, match="actual_index"):
        simulate(puma, robots, ctrl, *args, ServoSettings(), actual_index=np.array([0, 1, 2, 3, 0]))


def test_a_diverging_trial_is_flagged_and_stops_alone(puma, task):
    """A trial that blows up is flagged failed; its lane neighbour is untouched."""
    from motorcap.control.controller import controller_with_gains

    ctrl = default_controller(puma, task.q_goal)
    T = np.array([0.5, 0.5])
    args = (task.q_pre[[0, 0]], task.theta_diff[[0, 0]], 1 / T, 1 / T**2 / (2 * task.margin), 1.7 * T, 1.7 * T + 1e-3)
    wild_start = np.zeros((2, 6))
    wild_start[1] = 1e200
    res = simulate(puma, puma, ctrl, *args, ServoSettings(), start_velocity=wild_start)
    alone = simulate(puma, puma, ctrl, *(x[:1] for x in args), ServoSettings())
    assert res["failed"].tolist() == [0, 1]
    assert np.array_equal(res["q"][0], alone["q"][0])
    # gains far beyond the stable ones chatter at the torque limits: bounded, not failed
    wild = controller_with_gains(puma, task.q_goal, "pd-feedforward", np.full(6, 1e9), None)
    chatter = simulate(puma, puma, wild, *args, ServoSettings())
    assert chatter["failed"].tolist() == [0, 0] and (chatter["saturated_ticks"] > 0.9 * chatter["ticks"]).all()
    assert np.isfinite(chatter["q"]).all() and (chatter["peak_applied_torque_ratio"] <= 1.0).all()
    with pytest.raises(motorcap.InvalidParameterError, match="same joints"):
        simulate(puma, puma, None, np.zeros((1, 5)), *args[1:], ServoSettings())


def test_servo_discretisation_matches_the_matrix_exponential(puma, task):
    """The closed-form ZOH discretisation of the double integrator against scipy's expm."""
    import scipy.linalg

    from motorcap.trials.servo import minimum_servo_rate, servo_spectral_radius

    ctrl = default_controller(puma, task.q_goal)
    n, Minv = 6, np.linalg.inv(puma.mass_matrix(task.q_goal))
    for rate in (50.0, 300.0, 1000.0):
        Ac = np.block([[np.zeros((n, n)), np.eye(n)], [np.zeros((n, 2 * n))]])
        Bc = np.vstack([np.zeros((n, n)), Minv])
        big = scipy.linalg.expm(np.block([[Ac, Bc], [np.zeros((n, 3 * n))]]) / rate)
        closed = big[:2 * n, :2 * n] - big[:2 * n, 2 * n:] @ np.hstack([np.diag(ctrl.kp), np.diag(ctrl.kv)])
        expected = np.max(np.abs(np.linalg.eigvals(closed)))
        assert servo_spectral_radius(puma, ctrl, task.q_goal, rate) == pytest.approx(expected, rel=1e-12)
    f = minimum_servo_rate(puma, ctrl, task.q_goal)
    assert servo_spectral_radius(puma, ctrl, task.q_goal, f * (1 + 1e-6)) < 1.0
    assert servo_spectral_radius(puma, ctrl, task.q_goal, f * (1 - 1e-6)) > 1.0


def test_short_cruise_breaks_the_prediction(puma, task):
    table = closed_loop_trials(puma, task, [-0.01], speeds_grid(task, [0.2, 2.0]))
    cmp = agreement(table)
    long_2in = cmp[(cmp["t_mt_s"] == 2.0) & np.isclose(cmp["distance_m"], 2 * INCH)]
    assert long_2in["holds"].all()
    short = cmp[cmp["t_mt_s"] == 0.2]
    assert not short["total_holds"].any() and (short["reason"] != "").all()
    far = short[short["distance_m"] >= 8 * INCH]  # the model-error part itself lags or saturates there
    assert not far["holds"].any() and far["reason"].isin(["short cruise", "torque saturation", "unsettled servo",
                                                          "servo lag"]).all()
    near = short[np.isclose(short["distance_m"], 2 * INCH)]  # the model-error part holds; the servo's own error not
    assert near["holds"].all() and (near["reason"] == "servo's own error").all()


def test_bad_servo_rate_and_acceleration(puma, task):
    with pytest.raises(motorcap.InvalidParameterError, match=r"servo rate.*too low"):
        closed_loop_trials(puma, task, [-0.01], speeds_grid(task, [1.0]), settings=ServoSettings(rate_hz=40.0))
    with pytest.raises(motorcap.InvalidParameterError, match="cruise segment would not contain G"):
        closed_loop_trials(puma, task, [-0.01], speeds_grid(task, [0.2]), settings=ServoSettings(accel_per_s2=1.0))
    with pytest.raises(motorcap.InvalidParameterError, match="servo rate"):
        ServoSettings(rate_hz=-5)


def test_cli_closed_loop(tmp_path, capsys):
    out = tmp_path / "cl.csv"
    assert main(["trials", "puma560", "--mode", "closed-loop", "--distances-in", "2", "--tmt", "0.5:1.0:0.5",
                 "--mass-errors=-0.01", "--out", str(out)]) == 0
    table = pd.read_csv(out)
    assert (table["mode"] == "closed-loop").all() and "qs_breaks_because" in table.columns
    assert "quasi-static prediction" in capsys.readouterr().out
    assert main(["trials", "puma560", "--mode", "closed-loop", "--servo-rate", "30", "--out",
                 str(tmp_path / "x.csv")]) == 2
    assert "too low" in capsys.readouterr().err and not (tmp_path / "x.csv").exists()


def test_a_long_closed_loop_is_announced_before_it_runs(tmp_path, capsys, monkeypatch):
    """The estimate is on stderr before the first trial runs (not with the lines kept for the end)."""
    from motorcap.trials import closed_loop

    monkeypatch.setattr(closed_loop, "NOTICE_S", 0.0)
    heard_first: list[str] = []
    real = closed_loop._simulate_in_parts

    def run(*args, **kwargs):
        heard_first.append(capsys.readouterr().err)
        return real(*args, **kwargs)

    monkeypatch.setattr(closed_loop, "_simulate_in_parts", run)
    assert main(["trials", "puma560", "--mode", "closed-loop", "--distances-in", "2", "--tmt", "0.5:1.0:0.5",
                 "--mass-errors=-0.01", "--out", str(tmp_path / "cl.csv")]) == 0
    assert "puma560: the closed loop will take about" in heard_first[0]
    assert "the closed loop will take" not in capsys.readouterr().err  # said once
    from motorcap.trials.closed_loop import ClosedLoopWork

    stiff = ClosedLoopWork(3.5e7, 0.0, 12.0, (), 7).describe()  # what the xArm7's says: why it takes long
    assert stiff.startswith("about 12 s (3.5e+07 plant evaluations)") and "7 RK4 steps per servo tick" in stiff
    band = ClosedLoopWork(2.7e7, 2.3e7, 9.0, ("arm_3_joint",), 1).describe()
    assert "85 % of it integrates the Coulomb friction band of arm_3_joint" in band and "RK4" not in band


@pytest.mark.parametrize("mode", ["closed-loop", "quasi-static"])
def test_cli_starts_the_servo_warmup_only_for_a_closed_loop_and_waits_for_it(tmp_path, monkeypatch, mode):
    import subprocess
    import sys

    from motorcap.trials import warmup

    children = []

    def start():
        children.append(subprocess.Popen([sys.executable, "-c", "import time; time.sleep(2)"]))
        return children[-1]

    monkeypatch.setattr(warmup, "start", start)
    assert main(["trials", "puma560", "--mode", mode, "--distances-in", "2", "--tmt", "0.5:1.0:0.5",
                 "--mass-errors=-0.01", "--out", str(tmp_path / "cl.csv")]) == 0
    assert len(children) == (mode == "closed-loop")
    assert all(c.returncode == 0 for c in children)  # waited for (finished, not killed as an unused child is)


def test_measured_csv_in_inches_fits_like_si(tmp_path, capsys):
    rho = np.array([1.0, 2.0, 3.0, 4.0])
    d_m = 1e-4 + 2e-6 * rho**2
    si = pd.DataFrame({"distance_m": 0.1016, "t_mt_s": 1 / rho, "dx_m": d_m, "dy_m": 0.0, "dz_m": -d_m})
    inch = pd.DataFrame({"label": "run1", "distance_in": 4.0, "mt_ms": 1000 / rho, "dx_in": d_m / INCH,
                         "dy_in": 0.0, "dz_in": -d_m / INCH})
    (tmp_path / "si.csv").write_text(si.to_csv(index=False))
    (tmp_path / "in.csv").write_text(inch.to_csv(index=False))
    fits = []
    for name in ("si.csv", "in.csv"):
        assert main(["fit", str(tmp_path / name), "--json"]) == 0
        import json

        g = pd.DataFrame(json.loads(capsys.readouterr().out)["groups"])
        fits.append(g.set_index("axis")["c_m_s2"])
    assert fits[0]["x"] == pytest.approx(2e-6, rel=1e-9)
    assert fits[1]["x"] == pytest.approx(2e-6, rel=1e-9)


MEASURED_BAD = {
    "mixed_distance": ("distance_m,distance_in,t_mt_s,dx_m,dy_m,dz_m\n0.1,4,1,0,0,0\n", "mixed units"),
    "mixed_errors": ("distance_m,t_mt_s,dx_m,dy_in,dz_m\n0.1,1,0,0,0\n", "mixed units across dx, dy, dz"),
    "mixed_error_units": ("distance_m,t_mt_s,dx_m,dy_mm,dz_m,dy_m\n0.1,1,0,0,0,0\n", "mixed units"),
    "negative_time": ("distance_m,t_mt_s,dx_m,dy_m,dz_m\n0.1,-1,0,0,0\n0.1,1,0,0,0\n", "must be > 0"),
    "no_speed": ("distance_m,dx_m,dy_m,dz_m\n0.1,0,0,0\n", "missing a speed column"),
    "nan": ("distance_in,t_mt_s,dx_in,dy_in,dz_in\n4,1,nan,0,0\n", "not a finite number"),
}


@pytest.mark.parametrize("case", sorted(MEASURED_BAD))
def test_measured_bad_csv(case, tmp_path, capsys):
    text, expected = MEASURED_BAD[case]
    file_error(capsys, tmp_path, "m.csv", text, ["fit", "{file}"], expected)


def test_joint_log_to_errors_at_goal(puma, tmp_path, capsys):
    qg = puma.configuration("qg")
    theta = np.array([0, -0.2, 0.3, 0, -0.05, 0])
    t = np.linspace(0, 1, 101)
    q_des = qg + (t[:, None] - 0.503) * theta  # passes G between samples, at t = 0.503 s
    offset = np.array([1e-4, -2e-4, 3e-4, 0, 1e-4, 0])
    q_meas = q_des - offset
    log = pd.DataFrame({"t_s": t, "trial": 0, "distance_in": 2.0, "t_mt_s": 0.8})
    for i in range(6):
        log[f"q_des_{i + 1}"] = q_des[:, i]
        log[f"q_meas_{i + 1}"] = q_meas[:, i]
    trials = errors_from_joint_log(puma, log, qg)
    expected = puma.forward_kinematics(qg - offset).position - puma.forward_kinematics(qg).position
    np.testing.assert_allclose(trials[["dx_m", "dy_m", "dz_m"]].to_numpy()[0], expected, atol=1e-15)
    assert trials["t_at_goal_s"].iloc[0] == pytest.approx(0.503)
    path = tmp_path / "log.csv"
    path.write_text(log.to_csv(index=False))
    out = tmp_path / "measured.csv"
    assert main(["convert-log", str(path), "puma560", "--q", "qg", "--out", str(out)]) == 0
    assert len(normalize_measured(pd.read_csv(out))) == 1
    far = log.assign(**{f"q_des_{i + 1}": q_des[:, i] + 0.1 for i in range(6)})
    with pytest.raises(motorcap.TableError, match="never passes G"):
        errors_from_joint_log(puma, far, qg)
    with pytest.raises(motorcap.TableError, match="strictly increasing"):
        errors_from_joint_log(puma, log.assign(t_s=-log["t_s"]), qg)


def test_computed_torque_long_cruise_matches_quasi_static(puma):
    """Without friction (whose stiction holds the stationary joints, which quasi-static
    theory ignores) the computed-torque loop settles to Kp⁻¹ M⁻¹ Δτ as well."""
    frictionless = puma.replace(joints=tuple(dataclasses.replace(j, coulomb_pos=0.0, coulomb_neg=0.0, viscous=0.0)
                                             for j in puma.joints))
    task = reaching_task(frictionless, puma.configuration("qg"), np.array([2.0]) * INCH)
    table = closed_loop_trials(frictionless, task, [-0.01], speeds_grid(task, [3.0]),
                               controller_kind="computed-torque")
    e, e_qs = joint_errors(table), joint_errors(table, "qs_")
    assert np.linalg.norm(e - e_qs) / np.linalg.norm(e_qs) < 0.01


def test_the_servo_loop_warmup_compiles_a_pendulum_trial(tmp_path, monkeypatch):
    """The child that compiles the servo loop on an empty cache runs a real (one-joint) trial,
    and is not started once the loop is cached."""
    from motorcap.trials import _warmup_child, warmup

    pendulum = _warmup_child.pendulum()
    assert pendulum.dof == 1 and pendulum.mass_matrix([0.3])[0, 0] == pytest.approx(0.01 + 0.09)  # I + m r²
    _warmup_child.compile_closed_loop()  # compiles (or loads) the loop, without error
    assert warmup.servo_loop_cached()
    assert warmup.start() is None  # cached: no child
    monkeypatch.setattr(warmup, "servo_loop_cached", lambda: False)
    monkeypatch.setattr(warmup, "threads_deserved", lambda items, seconds_each=0.0: 1)
    assert warmup.start() is None  # no second CPU free: no child


def test_the_work_estimate_measures_the_friction_band_before_the_run():
    """TIAGo (example-robot-data): joints stuck in their Coulomb friction spend whole trials in the
    band, which the reference alone does not show; the pilot measures it, the estimate is within
    a factor of 2 of the evaluations the run then takes, and it is announced when long."""
    if motorcap.robots._package_data_root("example-robot-data") is None:
        pytest.skip("example-robot-data is not installed")
    from motorcap.trials.closed_loop import NOTICE_S, _check_size, _paths, closed_loop_work

    tiago = motorcap.load_robot("tiago")
    task = choose_task(tiago).task
    speeds = speeds_grid(task, tmt_sweep(0.2, 0.5, 0.02))
    ctrl = default_controller(tiago, task.q_goal)
    settings = choose_servo(tiago, ctrl, task.q_goal, ServoSettings(), [tiago]).settings
    paths = _paths(task, speeds, settings)
    # one short trial first: on an empty kernel cache the run would time the compiling too
    closed_loop_trials(tiago, task, [0.0], speeds_grid(task, [0.5]), controller=ctrl, settings=settings)
    t0 = time.perf_counter()
    table = closed_loop_trials(tiago, task, [0.0], speeds, controller=ctrl, settings=settings)
    wall = time.perf_counter() - t0
    actual = 2 * table["plant_evaluations"].sum()  # the trials and their δ = 0 twins
    analytic = closed_loop_work(tiago, paths, 2, settings)
    heard: list[str] = []
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr("motorcap.trials.closed_loop.NOTICE_S", 1e-3)
        mp.setattr("motorcap.trials.closed_loop.PILOT_S", 1e-3)  # this reduced grid is short: pilot it anyway
        work = _check_size(tiago, tiago, ctrl, paths, 2, settings, heard.append)
    assert analytic.evaluations < 0.5 * actual  # the reference alone underestimates it ...
    assert 0.5 < work.evaluations / actual < 2.0  # ... the pilot does not
    # nor the time by the pilot's own (its lanes mix trials in and out of the band: it once said 6x);
    # wide bounds: this machine's speed and the other test process's load vary by 2x
    assert 0.2 < work.seconds / wall < 4.0, (work.seconds, wall)
    assert work.band > 0.5 * work.evaluations
    assert len(heard) == 1 and "Coulomb friction band" in heard[0] and "plant evaluations" in heard[0]
    assert NOTICE_S == 5.0
