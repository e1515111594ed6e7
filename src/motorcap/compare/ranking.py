"""Ranking robots (or controllers, or model errors) by pI_p along a direction (paper Fig. 3).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from motorcap.constraint.error import pseudo_index
from motorcap.control.controller import Controller
from motorcap.geometry import along, unit_direction
from motorcap.robots.model import Robot


@dataclass(frozen=True)
class RankEntry:
    """One robot (model + actual + controller) on the shared task."""

    label: str
    model: Robot
    actual: Robot
    controller: Controller
    q: np.ndarray
    qd0: np.ndarray
    direction: ArrayLike | str | None = None  # this entry's task direction (default: rank_robots')


def rank_robots(entries: Sequence[RankEntry], direction: ArrayLike | str = "x", rho: float = 1.0) -> pd.DataFrame:
    """Paper Fig. 3: entries ranked by pI_p along ``direction`` (larger is better), and by
    the whole error |a' + c ρ²| at the reference speed ``rho`` (intercepts included)."""
    rows = []
    for e in entries:
        pi = pseudo_index(e.model, e.actual, e.controller, e.q, e.qd0)
        u = unit_direction(direction if e.direction is None else e.direction)
        a, c = float(along(pi.intercept, u)), float(along(pi.quadratic, u))
        rows.append({"label": e.label, "pIp_per_m_s2": float(np.inf if c == 0 else 1 / abs(c)), "c_m_s2": c,
                     "a_m": a, "error_at_rho_m": abs(a + c * rho**2)})
    out = pd.DataFrame(rows)
    out["rank_by_pIp"] = out["pIp_per_m_s2"].rank(ascending=False, method="min").astype(int)
    out["rank_with_intercept"] = out["error_at_rho_m"].rank(ascending=True, method="min").astype(int)
    return out.sort_values("rank_by_pIp", kind="stable").reset_index(drop=True)
