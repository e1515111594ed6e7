"""The closed loop's own error apart from the model error's, and the reference at phase edges."""

from __future__ import annotations

import numpy as np
import pytest

from motorcap.task import reaching_task
from motorcap.trials import _servo_kernel as K
from motorcap.trials.agreement import with_agreement
from motorcap.trials.closed_loop import closed_loop_trials
from motorcap.trials.quasi_static import speeds_grid
from motorcap.trials.servo import ServoSettings
from motorcap.units import INCH

pytestmark = [pytest.mark.slow]


@pytest.fixture(scope="module")
def table(puma):
    task = reaching_task(puma, puma.configuration("qg"), np.array([2.0, 16.0]) * INCH)
    return with_agreement(closed_loop_trials(puma, task, [-0.01, -0.002], speeds_grid(task, [0.3, 0.95, 1.0])))


def test_servo_own_error_is_the_same_trial_without_model_error(puma, table):
    task = reaching_task(puma, puma.configuration("qg"), np.array([2.0, 16.0]) * INCH)
    alone = closed_loop_trials(puma, task, [0.0], speeds_grid(task, [0.3, 0.95, 1.0]))
    for delta in (-0.01, -0.002):
        block = table[table["mass_error"] == delta].reset_index(drop=True)
        for axis in ("x", "y", "z", "_along"):
            np.testing.assert_array_equal(block[f"servo_own_d{axis}_m"], alone[f"d{axis}_m"])
            np.testing.assert_allclose(block[f"model_part_d{axis}_m"],
                                       block[f"d{axis}_m"] - alone[f"d{axis}_m"], rtol=0, atol=1e-18)
    # about 0.25 µm at D = 2 in, T_mt = 1 s on the PUMA, whatever the mass error
    own = table[np.isclose(table["distance_m"], 2 * INCH) & (table["t_mt_s"] == 1.0)]["servo_own_d_along_m"]
    assert np.all((own > 0.2e-6) & (own < 0.3e-6))


def test_model_error_part_matches_quasi_static_for_small_and_large_mass_errors(table):
    """D = 2 in, T_mt >= 0.95 s: within 1 % of quasi-static for δ = -1 % and -0.2 % alike; the whole
    error at δ = -0.2 % is several % off because the servo's own error does not scale with δ."""
    slow = table[np.isclose(table["distance_m"], 2 * INCH) & (table["t_mt_s"] >= 0.95)]
    for delta in (-0.01, -0.002):
        g = slow[slow["mass_error"] == delta]
        assert (g["joint_error_rel_diff"] < 0.01).all()
        rel_x = np.abs(g["model_part_dx_m"] / g["qs_dx_m"] - 1)
        assert (rel_x < 0.01).all()
        assert g["qs_holds"].all()
    small = slow[slow["mass_error"] == -0.002]["total_rel_diff"].to_numpy()
    large = slow[slow["mass_error"] == -0.01]["total_rel_diff"].to_numpy()
    assert (small > 0.02).all() and (small > 2 * large).all()


def test_noise_gives_each_trial_its_own_twin(puma):
    task = reaching_task(puma, puma.configuration("qg"), [2.0 * INCH])
    noisy = closed_loop_trials(puma, task, [-0.01, -0.002], speeds_grid(task, [1.0]),
                               settings=ServoSettings(noise_rad=1e-6, seed=3))
    a, b = (noisy[noisy["mass_error"] == d]["servo_own_dx_m"].to_numpy() for d in (-0.01, -0.002))
    assert not np.array_equal(a, b)  # each δ trial's twin has that trial's noise
    quiet = closed_loop_trials(puma, task, [-0.01, -0.002], speeds_grid(task, [1.0]))
    a, b = (quiet[quiet["mass_error"] == d]["servo_own_dx_m"].to_numpy() for d in (-0.01, -0.002))
    np.testing.assert_array_equal(a, b)  # without noise one twin serves every δ


def test_the_tick_at_the_end_of_acceleration_is_cruise():
    """On the paper's 0.01 s grid a 1 kHz tick lands on 0.6 T_mt (margin 0.3) to round-off, on
    either side of it; that tick holds the cruise feedforward (acceleration 0) for the tick that
    follows.  One tick more of acceleration moves the T_mt = 0.2 s error by about 3 %."""
    landed = 0
    for T in np.round(np.arange(0.18, 1.0001, 0.01), 12):
        rho = 1.0 / T
        accel = rho**2 / (2 * 0.3)
        t_acc = rho / accel
        k = round(t_acc * 1000)
        if abs(k * 1e-3 - t_acc) > 1e-12:
            continue
        landed += 1
        s, v, a = K._reference(k * 1e-3, accel, rho, t_acc, 10.0)
        assert a == 0.0 and v == rho and s == pytest.approx(0.5 * rho * t_acc, rel=1e-12)
        _, v_before, a_before = K._reference((k - 1) * 1e-3, accel, rho, t_acc, 10.0)
        assert a_before == accel and v_before < rho
    assert landed == 83  # every T_mt of the grid


def test_servo_lag_at_sixteen_inches(table):
    """The README's figure: at D = 16 in, T_mt = 1 s the model-error part lags quasi-static theory
    by about 8 % in d_x (the error follows the torque error about 2ζ/ωn late)."""
    g = table[np.isclose(table["distance_m"], 16 * INCH) & (table["t_mt_s"] == 1.0)]
    rel = np.abs(g["model_part_dx_m"] / g["qs_dx_m"] - 1)
    assert ((rel > 0.075) & (rel < 0.09)).all(), rel
