"""motorcap.statistics against scipy.stats (the reference it replaces at start-up)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from motorcap.statistics import line_fit, normal_quantile, t_quantile


def test_normal_quantile_is_scipys():
    p = np.array([1e-12, 0.0005, 0.025, 0.3, 0.5, 0.8, 0.975, 1 - 1e-9])
    np.testing.assert_allclose(normal_quantile(p), stats.norm.ppf(p), rtol=1e-13, atol=1e-15)
    assert normal_quantile(0.975).shape == ()


@pytest.mark.parametrize("dof", [1, 2, 5, 30, 1000])
def test_t_quantile_is_scipys(dof):
    assert t_quantile(0.975, dof) == pytest.approx(float(stats.t.ppf(0.975, dof)), rel=1e-13)


def test_line_fit_is_linregress():
    rng = np.random.default_rng(3)
    x = rng.uniform(1, 7, 16)
    y = 0.2 + 0.1 * x + rng.normal(0, 0.02, 16)
    ref = stats.linregress(x, y)
    a, b, r2 = line_fit(x, y)
    assert (a, b, r2) == pytest.approx((ref.intercept, ref.slope, ref.rvalue**2), rel=1e-12)
