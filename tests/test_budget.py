"""The model-accuracy budget (``motorcap budget``) against direct evaluation: at each linear
parameter's budget the quasi-static error along the task equals the width (to 1e-9), the
feasibility verdict of the trials path flips there, and the joint offsets' linearised budget
is the finite-difference Jacobian's, the exact one the first offset at which the kinematic
error reaches the width."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pandas as pd
import pytest

import motorcap
from motorcap.cli import main
from motorcap.compare.budget import model_budget
from motorcap.compare.transfer import feasibility
from motorcap.constraint.error import quasi_static_error
from motorcap.control.controller import default_controller
from motorcap.task import choose_task, reaching_task
from motorcap.units import INCH


def _task(robot):
    if "qg" in robot.configurations:
        return reaching_task(robot, robot.configuration("qg"), np.array([4.0, 16.0]) * INCH)
    return choose_task(robot).task


def _setup(robot, W_in=0.25, T=0.5):
    task = _task(robot)
    cond = pd.DataFrame({"distance_m": task.distances_m, "width_m": W_in * INCH, "mt_s": T})
    ctrl = default_controller(robot, task.q_goal)
    return task, cond, ctrl, model_budget(robot, task, cond, ctrl)


def _along(robot, actual, ctrl, task, k, T):
    return float(task.direction @ quasi_static_error(robot, actual, ctrl, task.q_goal, task.theta_diff[k] / T)[0])


def _actual(robot, parameter, x):
    """The robot with ``parameter`` off by ``x``, built here from the robot's fields."""
    if parameter == "all link masses and inertias":
        return robot.replace(links=tuple(dataclasses.replace(li, mass=li.mass * (1 + x), inertia=li.inertia * (1 + x))
                                         for li in robot.links))
    what, _, name = parameter.partition(" of ")
    if what in ("mass", "inertia tensor"):
        links = tuple(dataclasses.replace(li, **({"mass": li.mass * (1 + x)} if what == "mass" else
                                                 {"inertia": li.inertia * (1 + x)})) if li.name == name else li
                      for li in robot.links)
        return robot.replace(links=links)
    joints = tuple(dataclasses.replace(j, **({"viscous": j.viscous + x} if what == "viscous friction" else
                                             {"coulomb_pos": j.coulomb_pos + x, "coulomb_neg": j.coulomb_neg - x}))
                   if j.name == name else j for j in robot.joints)
    return robot.replace(joints=joints)


@pytest.mark.parametrize("name", ["puma560", "ur5"])
def test_the_error_at_each_linear_budget_is_the_width(name):
    robot = motorcap.load_robot(name)
    task, _, ctrl, table = _setup(robot)
    linear = table[table["parameter"].str.match(r"(all link|mass of|inertia tensor|viscous|Coulomb)")
                   & np.isfinite(table["budget_paper"])]
    assert len(linear) >= 2 * (1 + robot.dof)  # uniform and per-link masses, friction
    for row in linear.itertuples():
        k = int(np.flatnonzero(np.isclose(task.distances_m, row.distance_m))[0])
        for sign in (1.0, -1.0):
            x = sign * row.budget_paper
            if row.kind == "relative" and x <= -1:
                continue  # a mass below zero
            try:
                actual = _actual(robot, row.parameter, x)
            except motorcap.InvalidParameterError:
                continue  # friction below zero
            d = _along(robot, actual, ctrl, task, k, row.mt_s)
            assert abs(abs(d) - row.width_m) <= 1e-9 * row.width_m, (row.parameter, d, row.width_m)
        assert row.budget_strict == pytest.approx(row.budget_paper / 2, rel=1e-15)


def test_the_feasibility_verdict_flips_at_the_mass_budget():
    """Through the trials path (quasi_static_trials, feasibility): a hair inside the budget the
    robot can, a hair outside it cannot, at the binding condition."""
    robot = motorcap.load_robot("puma560")
    W_in = 0.0025  # narrow, so that the mass budget is a few per cent
    task, cond, ctrl, table = _setup(robot, W_in=W_in, T=0.4)
    mass = table[table["parameter"] == "all link masses and inertias"]
    assert np.all(mass["budget_paper"] < 0.5)
    delta = float(mass["budget_paper"].min())
    for factor, expect in ((0.999, True), (1.001, False)):
        verdict = feasibility(robot, cond, mass_error=-factor * delta, task=task, controller=ctrl)
        assert bool(verdict["feasible_paper"].all()) is expect


def test_offset_budgets_are_the_jacobian_and_close_to_the_exact_error():
    robot = motorcap.load_robot("puma560")
    task, _, _, table = _setup(robot, W_in=0.25)
    q = task.q_goal
    off = table[table["parameter"].str.startswith("offset") & np.isfinite(table["budget_paper"])]
    assert len(off) >= 2
    for row in off.itertuples():
        j = robot.joint_names.index(row.parameter.removeprefix("offset of "))
        h = np.zeros(robot.dof)
        h[j] = 1e-6
        fd = task.direction @ (robot.forward_kinematics(q + h).position
                               - robot.forward_kinematics(q - h).position) / 2e-6
        assert row.sensitivity_m_per_unit == pytest.approx(fd, rel=1e-6, abs=1e-9)
        assert row.linear_budget == pytest.approx(row.width_m / abs(fd), rel=1e-6)
        # the exact budget: the kinematic error there is the width, and smaller at any smaller offset
        assert row.exact_error_at_budget_m == pytest.approx(row.width_m, rel=1e-9)
        for x in np.linspace(-1, 1, 41) * row.budget_paper * 0.999:
            h[:] = 0
            h[j] = x
            assert abs(task.direction @ (robot.forward_kinematics(q + h).position
                                         - robot.forward_kinematics(q).position)) < row.width_m


@pytest.mark.parametrize("name", ["puma560", "ur5"])
def test_length_budgets_are_exact(name):
    """A length error's d is a cubic: at the budget a direct evaluation gives the width (1e-9), and
    the linearised budget is beside it."""
    robot = motorcap.load_robot(name)
    task, _, ctrl, table = _setup(robot)
    lengths = table[table["parameter"].str.startswith("length") & np.isfinite(table["budget_paper"])]
    assert len(lengths) >= 2
    names = [j.name for j in robot.joints]
    for row in lengths.itertuples():
        j = names.index(row.parameter.removeprefix("length before "))
        offset = robot.joints[j].placement[:3, 3]
        k = int(np.flatnonzero(np.isclose(task.distances_m, row.distance_m))[0])
        errors = []
        for sign in (1.0, -1.0):  # the budget is the smaller |x| of the two signs: |d| = W at one, <= W at the other
            move = np.zeros((len(robot.joints), 3))
            move[j] = sign * row.budget_paper * offset / np.linalg.norm(offset)
            errors.append(abs(_along(robot, motorcap.with_joint_placement_error(robot, move), ctrl, task, k, row.mt_s)))
        assert max(errors) == pytest.approx(row.width_m, rel=1e-9), row.parameter
        assert row.exact_error_at_budget_m == pytest.approx(row.width_m, rel=1e-9)
    assert np.all(lengths["budget_paper"] <= 0.5)


def test_a_monte_carlo_sweep_gives_the_probability_the_budget_implies(tmp_path, capsys):
    """``budget --mass-sd`` predicts P(feasible) for random per-link mass errors from the
    sensitivities alone; ``motorcap sweep`` with the same SD, 4000 samples, agrees within its
    own 95 % interval, at the SD where the prediction is 2/3 (the budget's boundary)."""
    human = tmp_path / "h.csv"
    human.write_text("amplitude_in,width_in,mt_ms\n4,0.004,400\n")
    assert main(["budget", "puma560", "--human", str(human), "--json"]) == 0
    sd95 = json.loads(capsys.readouterr().out)["random_per_link_mass_errors"][0]["sd_for_95"]
    sd = sd95 * 1.959963984540054 / 0.967421566101701  # P(|N(0, 1)| <= 0.9674) = 2/3
    assert main(["budget", "puma560", "--human", str(human), "--mass-sd", f"{sd!r}", "--json"]) == 0
    predicted = json.loads(capsys.readouterr().out)["random_per_link_mass_errors"][0]["probability_paper"]
    assert predicted == pytest.approx(2 / 3, rel=1e-6)
    assert main(["sweep", "puma560", "--human", str(human), "--mass-sd", f"{sd!r}", "--samples", "4000", "--out",
                 str(tmp_path / "s"), "--json"]) == 0
    swept = json.loads(capsys.readouterr().out)["feasibility"][0]
    assert swept["ci95"][0] <= predicted <= swept["ci95"][1], (predicted, swept)


def test_budget_through_the_cli(tmp_path, capsys):
    assert main(["budget", "puma560", "--width-in", "0.01", "--tmt-s", "0.5", "--csv", str(tmp_path / "b.csv"),
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["verdict"].startswith("feasible while the model's masses are within ±")
    table = pd.read_csv(tmp_path / "b.csv")
    assert set(table["width_m"]) == {0.01 * INCH}
    assert main(["budget", "puma560", "--width-in", "0.01"]) == 2
    err = capsys.readouterr().err
    assert "--width-in/--tmt-s" in err and len(err.strip().splitlines()) == 1
    assert main(["budget", "puma560", "--width-in", "nan", "--tmt-s", "1"]) == 2


@pytest.mark.parametrize("kind", ["pd-feedforward", "computed-torque"])
def test_the_gain_budgets_against_direct_evaluation(kind):
    """Kp: the lowest factor on every joint's gain that keeps the error of the given mass error
    within W: by direct evaluation the error is W at it (1e-9), above W a little below it, within
    W a little above; Kv does not act on the quasi-static error (budget 0)."""
    robot = motorcap.load_robot("puma560")
    task = _task(robot)
    cond = pd.DataFrame({"distance_m": task.distances_m, "width_m": 0.004 * INCH, "mt_s": 0.3})
    ctrl = default_controller(robot, task.q_goal, kind)
    table = model_budget(robot, task, cond, ctrl, mass_error=-0.01)
    actual = robot.with_mass_error(-0.01)
    kp = table[table["parameter"].str.startswith("Kp")]
    assert len(kp) == len(cond) and kp["budget_paper"].notna().any()
    for (_, row), k in zip(kp.iterrows(), range(len(cond)), strict=True):
        x = row["budget_paper"]
        if not np.isfinite(x):
            continue
        scaled = dataclasses.replace(ctrl, kp=ctrl.kp * x)
        err = abs(_along(robot, actual, scaled, task, k, 0.3))
        assert err == pytest.approx(row["width_m"], rel=1e-9)
        assert row["exact_error_at_budget_m"] == pytest.approx(row["width_m"], rel=1e-9)
        for f, outside in ((0.999, True), (1.001, False)):
            e = abs(_along(robot, actual, dataclasses.replace(ctrl, kp=ctrl.kp * x * f), task, k, 0.3))
            assert (e > row["width_m"]) is outside
        assert row["budget_strict"] == pytest.approx(2 * x, rel=1e-12)
    kv = table[table["parameter"].str.startswith("Kv")]
    assert (kv["budget_paper"].dropna() == 0.0).all() and kv["budget_paper"].notna().any()


def test_a_gain_law_other_than_one_over_the_gain_is_solved_by_root_finding():
    """Should a controller's error not scale as 1/Kp (here |d| = a + b/x), the closed form is not
    used: the factor is found by root finding, and the error there is the width."""
    from motorcap.compare.budget import _gain_budget

    ctrl = default_controller(motorcap.load_robot("puma560"), np.zeros(6))

    def along(actual, c):
        x = float(c.kp[0] / ctrl.kp[0])
        return 1e-4 + 2e-4 / x

    row = _gain_budget(along, ctrl, None, "kp", 1e-3)
    x = row["budget_paper"]
    assert along(None, dataclasses.replace(ctrl, kp=ctrl.kp * x)) == pytest.approx(1e-3, rel=1e-9)
    assert x == pytest.approx(2e-4 / (1e-3 - 1e-4), rel=1e-9)
    assert row["exact_error_at_budget_m"] == pytest.approx(1e-3, rel=1e-9)
    assert row["sensitivity_m_per_unit"] == pytest.approx(-2e-4, rel=1e-4)  # d|d|/dx at 1
