"""Text and JSON views of a speed-accuracy fit (``motorcap fit``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from motorcap.capability.fit import SpeedAccuracyFit
from motorcap.units import INCH


def fit_summary(fit: SpeedAccuracyFit, source: str) -> dict[str, Any]:
    records = fit.params.records()
    return {"source": source, "model": "d = a + b rho + c rho^2" if fit.model.linear_term else "d = a + c rho^2",
            "units": {"rho": "1/s", "a_m": "m", "b_m_s": "m·s", "c_m_s2": "m·s²", "pIp_per_m_s2": "1/(m·s²)"},
            "groups": records}


def format_fit(fit: SpeedAccuracyFit) -> str:
    """One line per group and axis: n, a ± 95 %, b (with the linear term), c ± 95 % and its standard
    error, pI_p (1/(m·s²) and 1/(in·s²)) beside the analytic value, R²."""
    p = fit.params
    b_head = f" {'b m·s':>11s}" if fit.model.linear_term else ""
    head = (f"{'robot':10s} {'mode':12s} {'δ':>7s} {'D in':>6s} {'axis':5s} {'n':>4s} {'a m':>11s} {'±95%':>9s}"
            f"{b_head} {'c m·s²':>11s} {'±95%':>9s} {'s.e.':>9s} {'pI_p 1/(m·s²)':>14s} {'pI_p 1/(in·s²)':>15s} "
            f"{'analytic':>12s} {'rel diff':>9s} {'R²':>10s}")
    lines = [f"model: {'d = a + b rho + c rho^2' if fit.model.linear_term else 'd = a + c rho^2'} (rho = 1/T_mt in "
             "1/s; 95 % intervals from Student's t)", head, "-" * len(head)]
    for r in p.records():
        an = r.get("analytic_pIp_per_m_s2", np.nan)
        rel = r.get("pIp_rel_diff", np.nan)
        b = f" {_n(r.get('b_m_s'), '.4e'):>11s}" if fit.model.linear_term else ""
        lines.append(
            f"{r.get('robot', '')!s:10.10s} {r.get('mode', '')!s:12.12s} {_n(r.get('mass_error'), '+.3%'):>7s} "
            f"{_n(r.get('distance_m', np.nan) / INCH, '.4g'):>6s} {r['axis']:5s} {int(r['n']):>4d} "
            f"{_n(r['a_m'], '.4e'):>11s} {_n(r.get('ci95_a_m'), '.2e'):>9s}{b} "
            f"{_n(r['c_m_s2'], '.4e'):>11s} {_n(r.get('ci95_c_m_s2'), '.2e'):>9s} {_n(r.get('se_c_m_s2'), '.2e'):>9s} "
            f"{_n(r['pIp_per_m_s2'], '.5g'):>14s} {_n(r['pIp_per_m_s2'] * INCH, '.5g'):>15s} {_n(an, '.5g'):>12s} "
            f"{_n(rel, '.1e'):>9s} {_n(r['r2'], '.7f'):>10s}")
    return "\n".join(lines)


def _n(x: Any, fmt: str) -> str:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return "-"
    if np.isnan(v):
        return "-"
    if np.isinf(v):
        return "inf"
    return format(v, fmt)
