"""The flat, read-only arrays of a robot that the numba kernels read."""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from motorcap.robots.model import Robot


def _ro(a: NDArray) -> NDArray:  # type: ignore[type-arg]
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


class Chain(NamedTuple):
    """A robot as arrays, ``n`` joints (see :mod:`motorcap.dynamics._kernels`).

    Friction and armature are joint side; ``gravity`` is in the world frame.
    """

    kind: NDArray[np.int64]  # (n,) 0 revolute, 1 prismatic
    place_R: NDArray[np.float64]  # (n, 3, 3)
    place_p: NDArray[np.float64]  # (n, 3)
    axis: NDArray[np.float64]  # (n, 3)
    mass: NDArray[np.float64]  # (n,)
    com: NDArray[np.float64]  # (n, 3)
    inertia: NDArray[np.float64]  # (n, 3, 3)
    armature: NDArray[np.float64]  # (n,)
    viscous: NDArray[np.float64]  # (n,)
    coulomb_pos: NDArray[np.float64]  # (n,)
    coulomb_neg: NDArray[np.float64]  # (n,)
    base_R: NDArray[np.float64]  # (3, 3)
    base_p: NDArray[np.float64]  # (3,)
    gravity: NDArray[np.float64]  # (3,)
    ee_link: int
    ee_R: NDArray[np.float64]  # (3, 3)
    ee_p: NDArray[np.float64]  # (3,)

    @property
    def n(self) -> int:
        return int(self.kind.shape[0])

    @classmethod
    def from_robot(cls, robot: Robot) -> Chain:
        J, L = robot.joints, robot.links
        ee = robot.end_effector
        assert ee is not None
        return cls(
            kind=_ro(np.array([0 if j.kind == "revolute" else 1 for j in J], dtype=np.int64)),
            place_R=_ro(np.array([j.placement[:3, :3] for j in J])),
            place_p=_ro(np.array([j.placement[:3, 3] for j in J])),
            axis=_ro(np.array([j.axis for j in J])),
            mass=_ro(np.array([link.mass for link in L])),
            com=_ro(np.array([link.com for link in L])),
            inertia=_ro(np.array([link.inertia for link in L])),
            armature=_ro(np.array([j.armature for j in J])),
            viscous=_ro(np.array([j.viscous for j in J])),
            coulomb_pos=_ro(np.array([j.coulomb_pos for j in J])),
            coulomb_neg=_ro(np.array([j.coulomb_neg for j in J])),
            base_R=_ro(robot.base[:3, :3].copy()),
            base_p=_ro(robot.base[:3, 3].copy()),
            gravity=_ro(robot.gravity.copy()),
            ee_link=int(ee.link),
            ee_R=_ro(ee.offset[:3, :3].copy()),
            ee_p=_ro(ee.offset[:3, 3].copy()),
        )
