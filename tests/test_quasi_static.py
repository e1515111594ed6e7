"""Quasi-static trials, the fit, the terms of Eq. 3 and the robot indices on the PUMA 560."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import motorcap
from motorcap.capability.fit import fit_speed_accuracy
from motorcap.constraint.error import error_terms, pseudo_index, quasi_static_error
from motorcap.constraint.indices import index_of_difficulty, index_of_performance
from motorcap.control.controller import Controller, default_controller
from motorcap.task import reaching_task, tmt_sweep
from motorcap.trials.quasi_static import fitts_grid, quasi_static_trials, speeds_grid
from motorcap.units import INCH

DELTAS = (-0.01, -0.006, -0.002)


@pytest.fixture(scope="module")
def study(puma):
    task = reaching_task(puma, puma.configuration("qg"))
    table = quasi_static_trials(puma, task, DELTAS, speeds_grid(task, tmt_sweep(0.18, 1.0, 0.01)))
    return task, table, fit_speed_accuracy(table)


def test_task_matches_design(puma, study):
    task, _, _ = study
    np.testing.assert_allclose(task.distances_m, np.array([2, 4, 8, 16]) * INCH)
    start = puma.forward_kinematics(task.q_start)
    goal = puma.forward_kinematics(task.q_goal)
    np.testing.assert_allclose(start.position, goal.position - task.distances_m[:, None] * [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(start.rotation, np.broadcast_to(goal.rotation, start.rotation.shape), atol=1e-10)
    assert np.all(task.theta_diff[:, [0, 3, 5]] == 0.0)  # stationary joints are exactly still
    assert np.all(task.theta_diff[:, [1, 2]] != 0.0)
    lo, hi = puma.lower_limits, puma.upper_limits
    for q in (task.q_pre, task.q_end):
        assert np.all(q >= lo + np.radians(18)) and np.all(q <= hi - np.radians(18))


def test_grid_size(study):
    _, table, _ = study
    assert len(table) == 3 * 4 * 83 and table["trial"].tolist() == list(range(len(table)))
    np.testing.assert_allclose(table["rho_per_s"], 1 / table["t_mt_s"])


def test_fit_recovers_analytic(study):
    _, _, fit = study
    p = fit.params.to_pandas()
    assert len(p) == 3 * 4 * 4
    np.testing.assert_allclose(p["c_m_s2"], p["analytic_c_m_s2"], rtol=1e-8)
    np.testing.assert_allclose(p["pIp_per_m_s2"], p["analytic_pIp_per_m_s2"], rtol=1e-8)
    # y intercepts are round-off zeros (~1e-19 m): compare against the group's scale there
    scale = p.groupby(["mass_error", "distance_m"])["analytic_a_m"].transform(lambda a: np.abs(a).max())
    assert (np.abs(p["a_m"] - p["analytic_a_m"]) <= 1e-8 * np.abs(p["analytic_a_m"]) + 1e-12 * scale).all()
    assert (p[p["axis"] != "y"]["r2"] >= 0.999999).all()
    assert np.abs(fit.residuals["residual_x_m"]).max() < 1e-15


def test_pip_scales_as_inverse_mass_error(study):
    _, _, fit = study
    p = fit.params.to_pandas().set_index(["mass_error", "distance_m", "axis"])["analytic_pIp_per_m_s2"]
    for D in np.array([2, 4, 8, 16]) * INCH:
        for axis in ("x", "y", "z"):
            base = p[(-0.01, D, axis)]
            assert p[(-0.002, D, axis)] == pytest.approx(5 * base, rel=1e-12)
            assert p[(-0.006, D, axis)] == pytest.approx(base / 0.6, rel=1e-12)
            # the paper's ordering
            assert p[(-0.002, D, axis)] > p[(-0.006, D, axis)] > p[(-0.01, D, axis)]


def test_terms_sum_to_total_and_match_whole_rne(puma):
    rng = np.random.default_rng(3)
    actual = motorcap.with_friction_error(puma.with_mass_error(-0.01), viscous=0.1, coulomb=-0.05)
    actual = motorcap.with_dh_error(actual, a=[0, 1e-4, 0, 0, 0, 0])
    ctrl = default_controller(puma, puma.configuration("qg"))
    q = puma.configuration("qg") + rng.uniform(-0.2, 0.2, (20, 6))
    qd = rng.uniform(-1, 1, (20, 6))
    t = error_terms(puma, actual, ctrl, q, qd)
    parts = t.kinematic + t.gravity + t.coulomb + t.viscous + t.velocity_product
    np.testing.assert_array_equal(parts, t.total)
    d, e = quasi_static_error(puma, actual, ctrl, q, qd)
    np.testing.assert_allclose(t.total, d, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(t.joint_error, e, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(t.kinematic, actual.forward_kinematics(q).position - puma.forward_kinematics(q).position)
    assert np.abs(t.kinematic).max() > 1e-5 and np.abs(t.coulomb).max() > 0 and np.abs(t.viscous).max() > 0


def test_viscous_term_is_linear_and_fitted_with_linear_term(puma):
    task = reaching_task(puma, puma.configuration("qg"), np.array([4.0]) * INCH)
    actual = motorcap.with_friction_error(puma.with_mass_error(-0.01), viscous=0.2)
    ctrl = default_controller(puma, task.q_goal)
    pi = pseudo_index(puma, actual, ctrl, task.q_goal, task.theta_diff[0])
    rho = 1 / tmt_sweep(0.2, 1.0, 0.05)
    d, _ = quasi_static_error(puma, actual, ctrl, task.q_goal, rho[:, None] * task.theta_diff[0])
    np.testing.assert_allclose(d, pi.intercept + rho[:, None] * pi.linear + rho[:, None] ** 2 * pi.quadratic,
                               rtol=0, atol=1e-12 * np.abs(d).max())
    table = pd.DataFrame({"distance_m": 0.1016, "rho_per_s": rho, "dx_m": d[:, 0], "dy_m": d[:, 1],
                          "dz_m": d[:, 2]})
    fit = fit_speed_accuracy(table, linear_term=True, axes=("x",)).params.records()[0]
    assert fit["b_m_s"] == pytest.approx(pi.linear[0], rel=1e-7)
    assert fit["c_m_s2"] == pytest.approx(pi.quadratic[0], rel=1e-7)


def test_computed_torque_compliance(puma):
    q = puma.configuration("qg")
    ctrl = default_controller(puma, q, "computed-torque")
    np.testing.assert_allclose(ctrl.kp, 900.0)
    K = ctrl.compliance(puma, q)
    np.testing.assert_allclose(K @ puma.mass_matrix(q) * 900.0, np.eye(6), atol=1e-12)
    pd_ctrl = default_controller(puma, q)
    np.testing.assert_allclose(pd_ctrl.kp, np.diagonal(puma.mass_matrix(q)) * 900)
    np.testing.assert_allclose(pd_ctrl.kv, np.diagonal(puma.mass_matrix(q)) * 60)


def test_fitts_speeds(puma):
    from motorcap.human.datasets import load_dataset

    task = reaching_task(puma, puma.configuration("qg"))
    conds = load_dataset("fitts1954-1oz")
    grid = fitts_grid(task, conds)
    table = quasi_static_trials(puma, task, [-0.01], grid)
    w = table[np.isclose(table["width_m"], 0.25 * INCH)]
    # docs/method.md §9: W = 0.25 in: 2/0.392, 4/0.484, 8/0.580, 16/0.731 in/s
    np.testing.assert_allclose(w["speed_m_per_s"] / INCH, [2 / 0.392, 4 / 0.484, 8 / 0.580, 16 / 0.731])


def test_robot_indices():
    assert index_of_difficulty(8.0, 0.5) == pytest.approx(5.0)
    np.testing.assert_allclose(index_of_performance([2, 4], [0.25, 0.25], [0.392, 0.484]),
                               [4 / 0.392, 5 / 0.484])
    with pytest.raises(motorcap.InvalidParameterError, match="> 0"):
        index_of_performance(2, 0.25, 0.0)
    with pytest.raises(motorcap.InvalidParameterError, match="tolerance"):
        index_of_difficulty(2, -1)


def test_singular_target_and_unreachable_start(puma):
    ctrl = Controller("pd-feedforward", np.full(6, 1000.0), np.full(6, 50.0))
    with pytest.raises(motorcap.SingularConfigurationError, match="singular"):
        pseudo_index(puma, puma.with_mass_error(-0.01), ctrl, puma.configuration("qs"), np.ones(6))
    q_elbow = puma.configuration("qs").copy()
    q_elbow[2] = -np.pi / 2 + np.arctan2(0.0203, 0.4318)  # a3 and d4: the exact elbow singularity
    with pytest.raises(motorcap.SingularConfigurationError, match="condition number"):
        pseudo_index(puma, puma.with_mass_error(-0.01), ctrl, q_elbow, np.ones(6))
    res = pseudo_index(puma, puma.with_mass_error(-0.01), ctrl, q_elbow, np.ones(6), allow_singular=True)
    assert res.condition_number > 1e12
    with pytest.raises(motorcap.SingularConfigurationError):
        reaching_task(puma, puma.configuration("qs"))
    with pytest.raises(motorcap.UnreachableTargetError, match=r"D = 2\.54 m"):
        reaching_task(puma, puma.configuration("qg"), [100 * INCH])
    # docs/method.md §9: from qn, D = 16 in would drive joint 3 past -225°
    with pytest.raises(motorcap.UnreachableTargetError, match=r"16 in.*joint limit of j3"):
        reaching_task(puma, puma.configuration("qn"), np.array([16.0]) * INCH)
    with pytest.raises(motorcap.InvalidParameterError, match="leaves its limits"):
        reaching_task(puma, puma.configuration("qg"), np.array([16.0]) * INCH, margin=1.0)
