"""A serial chain as flat, read-only arrays: the one value the dynamics code reads.

``dynamics`` knows nothing of robots files or models: a :class:`~motorcap.robots.model.Robot`
builds its :class:`Chain` (``robot.chain``) and every function of this package takes anything
with a ``chain`` attribute (:class:`HasChain`), a ``Chain`` included.

Joint ``i`` sits at ``place_R[i], place_p[i]`` in the frame of body ``i - 1`` (the base frame
for ``i = 0``), moves about/along ``axis[i]`` (a unit vector in its own frame; ``kind[i]`` 0 =
revolute, 1 = prismatic) and carries body ``i``: mass ``mass[i]``, centre of mass ``com[i]``
and rotational inertia ``inertia[i]`` about the centre of mass, both in the joint frame after
its motion.  Friction and armature are joint side; ``gravity`` is in the world frame.  SI units.
"""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


class Chain(NamedTuple):
    """A robot's serial chain as arrays: ``m`` chain joints, ``n`` degrees of freedom (``m > n``
    when mimic joints follow their leaders: chain coordinates ``q_chain = G q + offset``)."""

    name: str
    kind: NDArray[np.int64]  # (m,) 0 revolute, 1 prismatic
    place_R: FloatArray  # (m, 3, 3)
    place_p: FloatArray  # (m, 3)
    axis: FloatArray  # (m, 3)
    mass: FloatArray  # (m,)
    com: FloatArray  # (m, 3)
    inertia: FloatArray  # (m, 3, 3)
    armature: FloatArray  # (m,)
    viscous: FloatArray  # (m,)
    coulomb_pos: FloatArray  # (m,)
    coulomb_neg: FloatArray  # (m,)
    base_R: FloatArray  # (3, 3)
    base_p: FloatArray  # (3,)
    gravity: FloatArray  # (3,)
    ee_link: int  # the chain body that carries the end-effector (-1: the base)
    ee_R: FloatArray  # (3, 3)
    ee_p: FloatArray  # (3,)
    joint_names: tuple[str, ...]  # (n,) the degrees of freedom
    lower: FloatArray  # (n,) joint limits, rad or m (±inf: none)
    upper: FloatArray  # (n,)
    coupling: tuple[FloatArray, FloatArray] | None  # (G (m, n), offset (m,)), None without mimic joints

    @property
    def n(self) -> int:
        """Chain joints ``m``."""
        return int(self.kind.shape[0])

    @property
    def dof(self) -> int:
        """Degrees of freedom ``n``."""
        return len(self.joint_names)

    @property
    def chain(self) -> Chain:
        """Itself: a chain is a :class:`HasChain`."""
        return self


class HasChain(Protocol):
    """Anything with a :class:`Chain`, e.g. a :class:`~motorcap.robots.model.Robot`."""

    @property
    def chain(self) -> Chain: ...
