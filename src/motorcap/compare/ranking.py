"""Ranking robots (or controllers, or model errors) by pI_p along a direction (paper Fig. 3).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from motorcap.arrays import inverse_abs
from motorcap.constraint.error import pseudo_index
from motorcap.control.controller import Controller
from motorcap.geometry import along, unit_direction
from motorcap.robots.model import Robot
from motorcap.tables import Table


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


def rank_robots(entries: Sequence[RankEntry], direction: ArrayLike | str = "x", rho: float = 1.0) -> Table:
    """Paper Fig. 3: entries ranked by pI_p along ``direction`` (larger is better), and by
    the whole error |a' + c ρ²| at the reference speed ``rho`` (intercepts included): columns
    ``label, pIp_per_m_s2, c_m_s2, a_m, error_at_rho_m, rank_by_pIp, rank_with_intercept``,
    best pI_p first (ties keep the entries' order and share the better rank)."""
    a, c = np.zeros(len(entries)), np.zeros(len(entries))
    for i, e in enumerate(entries):
        pi = pseudo_index(e.model, e.actual, e.controller, e.q, e.qd0)
        u = unit_direction(direction if e.direction is None else e.direction)
        a[i], c[i] = float(along(pi.intercept, u)), float(along(pi.quadratic, u))
    pip = inverse_abs(c)
    error = np.abs(a + c * rho**2)
    table = Table({"label": np.array([e.label for e in entries], dtype=object), "pIp_per_m_s2": pip, "c_m_s2": c,
                   "a_m": a, "error_at_rho_m": error, "rank_by_pIp": _min_rank(-pip),
                   "rank_with_intercept": _min_rank(error)})
    return table.take(np.argsort(table["rank_by_pIp"], kind="stable"))


def _min_rank(x: np.ndarray) -> np.ndarray:
    """1 + how many values are smaller: ties share the lower rank (pandas ``rank(method="min")``)."""
    return (np.searchsorted(np.sort(x), x, side="left") + 1).astype(np.int64)
