"""Text and JSON views of a speed-accuracy fit (``motorcap fit``)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from motorcap.capability.fit import SpeedAccuracyFit
from motorcap.units import INCH


def fit_summary(fit: SpeedAccuracyFit, source: str) -> dict[str, Any]:
    records = fit.params.replace({np.inf: None}).to_dict(orient="records")
    return {"source": source, "model": "d = a + b rho + c rho^2" if fit.model.linear_term else "d = a + c rho^2",
            "units": {"rho": "1/s", "a_m": "m", "b_m_s": "m·s", "c_m_s2": "m·s²", "pIp_per_m_s2": "1/(m·s²)"},
            "groups": records}


def format_fit(fit: SpeedAccuracyFit) -> str:
    p = fit.params
    head = (f"{'robot':10s} {'mode':12s} {'δ':>7s} {'D in':>6s} {'axis':5s} {'n':>4s} {'c m·s²':>12s} "
            f"{'pI_p 1/(m·s²)':>14s} {'pI_p 1/(in·s²)':>15s} {'analytic':>12s} {'rel diff':>9s} {'R²':>10s}")
    lines = [head, "-" * len(head)]
    for _, r in p.iterrows():
        an = r.get("analytic_pIp_per_m_s2", np.nan)
        rel = r.get("pIp_rel_diff", np.nan)
        lines.append(
            f"{r.get('robot', '')!s:10.10s} {r.get('mode', '')!s:12.12s} {_n(r.get('mass_error'), '+.3%'):>7s} "
            f"{_n(r.get('distance_m', np.nan) / INCH, '.4g'):>6s} {r['axis']:5s} {int(r['n']):>4d} "
            f"{_n(r['c_m_s2'], '.4e'):>12s} {_n(r['pIp_per_m_s2'], '.5g'):>14s} "
            f"{_n(r['pIp_per_m_s2'] * INCH, '.5g'):>15s} {_n(an, '.5g'):>12s} {_n(rel, '.1e'):>9s} "
            f"{_n(r['r2'], '.7f'):>10s}")
    return "\n".join(lines)


def _n(x: Any, fmt: str) -> str:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return "-"
    if pd.isna(v):
        return "-"
    if np.isinf(v):
        return "inf"
    return format(v, fmt)
