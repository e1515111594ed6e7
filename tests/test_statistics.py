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


DOFS = [0.5, 1, 1.5, 2, 3, 4, 5, 7, 10, 13, 30, 99, 100, 101, 150, 1000, 1e4, 5e4, 99999, 1e5, 1e6, 1e9]
PS = [1e-12, 1e-6, 0.001, 0.025, 0.1, 0.25, 0.26, 0.3, 0.4999, 0.5001, 0.6, 0.74, 0.76, 0.9, 0.975, 0.995,
      1 - 1e-6, 1 - 1e-12]


@pytest.mark.parametrize("dof", DOFS)
def test_t_quantile_is_scipys(dof):
    """Against scipy.special.stdtrit to 1e-12, and through scipy's CDF back to p (to 1e-11 of the
    tail).  Near the centre at 4 degrees of freedom stdtrit itself is off by 1.6e-9 (its own CDF
    says so, as does the closed form below): there only the CDF is asked."""
    from scipy.special import stdtr, stdtrit

    for p in PS:
        t = t_quantile(p, dof)
        if not (dof == 4 and abs(p - 0.5) < 0.01):
            assert t == pytest.approx(float(stdtrit(dof, p)), rel=1e-12), p
        assert abs(float(stdtr(dof, t)) - p) <= 1e-11 * min(p, 1 - p), p


def test_log_gamma_ratio_series_is_lgamma():
    """The series that replaces lgamma(a + 1/2) - lgamma(a) for large a meets it at a = 100 and
    stays on it, to the round-off of the two lgammas subtracted (a few ulps of lgamma(a))."""
    import math

    from motorcap.statistics import _log_gamma_ratio

    for a in [100.0, 101.5, 300.0, 1e3, 1e4]:
        ulps = 4 * 2.2e-16 * math.lgamma(a)
        assert _log_gamma_ratio(a) == pytest.approx(math.lgamma(a + 0.5) - math.lgamma(a), rel=0, abs=ulps)


def test_t_quantile_in_closed_form():
    """Cauchy (1 degree of freedom), 2 and 4 degrees of freedom, where the CDF is elementary."""
    for p in [1e-9, 0.01, 0.3, 0.5001, 0.975, 1 - 1e-9]:
        t = t_quantile(p, 1)
        assert np.arctan(1 / abs(t)) / np.pi == pytest.approx(min(p, 1 - p), rel=1e-9 if p > 0.99 else 1e-15)
        assert np.sign(t) == np.sign(p - 0.5)
        t = t_quantile(p, 2)
        assert 0.5 + t / (2 * np.sqrt(2 + t * t)) == pytest.approx(p, rel=1e-15)
        t = t_quantile(p, 4)
        cdf = 0.5 + 0.375 * t / np.sqrt(1 + t * t / 4) * (1 - t * t / (12 * (1 + t * t / 4)))
        assert cdf == pytest.approx(p, rel=4e-16, abs=1e-16)
    assert t_quantile(0.5, 7) == 0.0 and t_quantile(0.975, 9) == -t_quantile(0.025, 9)
    assert all(np.isnan(t_quantile(p, d)) for p, d in [(0.0, 5), (1.0, 5), (0.5, 0), (0.9, -1), (np.nan, 3)])


def test_line_fit_is_linregress():
    rng = np.random.default_rng(3)
    x = rng.uniform(1, 7, 16)
    y = 0.2 + 0.1 * x + rng.normal(0, 0.02, 16)
    ref = stats.linregress(x, y)
    a, b, r2 = line_fit(x, y)
    assert (a, b, r2) == pytest.approx((ref.intercept, ref.slope, ref.rvalue**2), rel=1e-12)
