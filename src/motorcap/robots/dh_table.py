"""A Denavit-Hartenberg table: the kinematic parameters a DH robot was built from (a value).

Standard DH (Spong, Corke): link frame ``i`` is ``Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i)`` from frame
``i - 1``; modified DH (Craig): ``Rx(α_{i-1}) Tx(a_{i-1}) Rz(θ_i) Tz(d_i)``.  m and rad.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from motorcap.arrays import FloatArray, frozen_array
from motorcap.exceptions import InvalidParameterError
from motorcap.geometry import rot_x, rot_z, trans

Convention = Literal["standard", "modified"]


@dataclass(frozen=True)
class DHTable:
    """The kinematic DH parameters: ``d``, ``a`` (m), ``alpha``, ``theta`` (rad offsets), each (n,)."""

    convention: Convention
    d: FloatArray
    a: FloatArray
    alpha: FloatArray
    theta: FloatArray
    prismatic: tuple[bool, ...]

    def __post_init__(self) -> None:
        if self.convention not in ("standard", "modified"):
            raise InvalidParameterError("convention", self.convention, "must be 'standard' or 'modified'")
        n = len(self.prismatic)
        for name in ("d", "a", "alpha", "theta"):
            object.__setattr__(self, name, frozen_array(getattr(self, name), (n,), f"DH {name}"))

    def placements(self) -> tuple[list[FloatArray], list[FloatArray], FloatArray]:
        """Joint placements (4, 4) each, link-frame offsets (4, 4) each (link frame in the
        joint frame after motion), and the flange offset of the last joint frame."""
        n = len(self.prismatic)
        place, link = [], []
        prev = np.eye(4)  # the previous link frame expressed in the previous joint frame
        for i in range(n):
            d, a, al, th = self.d[i], self.a[i], self.alpha[i], self.theta[i]
            if self.convention == "standard":
                # link frame = joint frame (after Rz(q + θ) or Tz(q + d)) * rest
                if self.prismatic[i]:
                    P, rest = prev @ rot_z(th) @ trans(z=d), trans(x=a) @ rot_x(al)
                else:
                    P, rest = prev @ rot_z(th), trans(z=d) @ trans(x=a) @ rot_x(al)
            else:
                if self.prismatic[i]:
                    P, rest = prev @ rot_x(al) @ trans(x=a) @ rot_z(th) @ trans(z=d), np.eye(4)
                else:
                    P, rest = prev @ rot_x(al) @ trans(x=a) @ rot_z(th), trans(z=d)
            place.append(P)
            link.append(rest)
            prev = rest
        return place, link, prev

    def perturbed(self, d: ArrayLike = 0.0, a: ArrayLike = 0.0, alpha: ArrayLike = 0.0,
                  theta: ArrayLike = 0.0) -> DHTable:
        """This table with the given additive errors (scalars or (n,))."""
        def add(base: FloatArray, delta: ArrayLike) -> FloatArray:
            return np.asarray(base + np.asarray(delta, dtype=np.float64), dtype=np.float64)

        return dataclasses.replace(self, d=add(self.d, d), a=add(self.a, a), alpha=add(self.alpha, alpha),
                                   theta=add(self.theta, theta))
