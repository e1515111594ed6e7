"""The reaching motion's trapezoid, as the servo evaluates it at tick times and as the limit
check samples it by phase: both against the closed form, and the path integral of the speed
(scipy's quad) against the position."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from motorcap.task import choose_task
from motorcap.trials._servo_kernel import _reference
from motorcap.trials.limits import trapezoid_states

reference = _reference.py_func  # the same formulas, run by Python


def closed_form(t: float, a: float, rho: float, m: float) -> tuple[float, float, float]:
    """s, ṡ, s̈ of the path 0 → m (accelerate at a) → 1 + m (cruise at ρ) → 1 + 2m (decelerate)."""
    t1 = rho / a
    t2 = t1 + 1.0 / rho
    if t < t1:
        return 0.5 * a * t * t, a * t, a
    if t < t2:
        return m + rho * (t - t1), rho, 0.0
    u = min(t - t2, t1)
    return 1 + m + rho * u - 0.5 * a * u * u, rho - a * u, -a if t - t2 < t1 else 0.0


@pytest.mark.parametrize("rho, m", [(1.0, 0.05), (4.0, 0.2), (0.3, 0.01)])
def test_servo_reference_is_the_closed_form(rho, m):
    a = rho**2 / (2 * m)
    t_acc, t_dec = rho / a, rho / a + 1.0 / rho
    for t in np.linspace(0.0, t_dec + t_acc * 1.5, 997):
        if min(abs(t - t_acc), abs(t - t_dec)) < 1e-9:
            continue  # boundaries belong to the phase that starts there (tested in test_closed_loop)
        np.testing.assert_allclose(reference(t, a, rho, t_acc, t_dec), closed_form(t, a, rho, m),
                                   rtol=1e-12, atol=1e-12)
    end = reference(t_dec + 2 * t_acc, a, rho, t_acc, t_dec)
    assert end[1] == 0.0 and end[2] == 0.0 and end[0] == pytest.approx(1 + 2 * m, rel=1e-12)
    speed = lambda t: reference(t, a, rho, t_acc, t_dec)[1]  # noqa: E731
    for t in (0.3 * t_acc, 0.5 * (t_acc + t_dec), t_dec + 0.7 * t_acc):
        assert quad(speed, 0.0, t, points=[t_acc, t_dec], epsabs=1e-13)[0] == pytest.approx(
            reference(t, a, rho, t_acc, t_dec)[0], rel=1e-10)


def test_limit_samples_are_the_closed_form_on_both_sides_of_each_boundary(puma):
    task = choose_task(puma, puma.configuration("qg")).task
    m, rho = task.margin, np.array([0.8, 2.5])
    q, qd, qdd = trapezoid_states(task, 0, rho, samples=16)
    th = task.theta_diff[0]
    j = int(np.argmax(np.abs(th)))
    s, sd, sdd = ((q[..., j] - task.q_pre[0, j]) / th[j], qd[..., j] / th[j], qdd[..., j] / th[j])
    f = np.linspace(0.0, 1.0, 16)
    for r, row in enumerate(rho):
        a = row**2 / (2 * m)
        t1 = row / a
        acc = [closed_form(x * t1, a, row, m) for x in f[:-1]] + [(m, row, a)]  # the left side of S
        dec = [closed_form(t1 + 1 / row + x * t1, a, row, m) for x in f[:-1]] + [(1 + 2 * m, 0.0, -a)]
        want = np.array([*acc, (1 + m, row, 0.0), *dec])
        np.testing.assert_allclose(np.c_[s[r], sd[r], sdd[r]], want, rtol=1e-12, atol=1e-12)
        assert sd[r, -1] == 0.0 and sd[r, 0] == 0.0  # rest is exactly zero speed
