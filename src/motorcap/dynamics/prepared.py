"""A robot's dynamics prepared for calls in a loop: one state in one or two microseconds.

:meth:`motorcap.Robot.inverse_dynamics` and its siblings take anything array-like, broadcast,
check and reshape it in Python, which costs tens of microseconds: nothing beside a batch of
thousands of states, everything in a controller or an optimiser that calls once per state.
:class:`Prepared` does that work once, when it is made (the kernels looked up, their parameter
vectors fixed, numba's compiled entry points of :mod:`motorcap.dynamics._small` loaded), and
then hands each call straight to compiled code::

    fast = robot.prepared()                      # about 1 s the first time numba loads
    tau = fast.inverse_dynamics(q, qd, qdd)      # (n,) -> (n,) N·m, or (B, n) -> (B, n)
    fast.inverse_dynamics(q, qd, qdd, out=tau)   # into an array allocated once

The fast path takes float64 arrays of one state ``(n,)`` or a batch ``(B, n)`` (any strides; an
input of one state is shared by a whole batch).  Anything else (lists, integers, other batch
shapes that broadcast, every call of a robot with mimic joints) takes the general path of
:mod:`motorcap.dynamics.rigid_body` and gives the same numbers; so do NaNs and wrong shapes,
where the general path says what is wrong (:class:`~motorcap.exceptions.InvalidParameterError`).
The results are the public calls' to round-off (tested to 1e-13): a batch runs the very kernels
the public calls run, one state a one-lane build of the same code.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from motorcap.dynamics import _small, rigid_body
from motorcap.dynamics.chain import HasChain
from motorcap.dynamics.lanes import lane_kernel
from motorcap.dynamics.states import FloatArray
from motorcap.exceptions import InvalidParameterError

__all__ = ["Prepared"]


@dataclass(frozen=True, slots=True)
class Prepared:
    """The dynamics of ``robot`` with the terms switched once for every call (``gravity``,
    ``motor_inertia``, ``friction``: as in :meth:`motorcap.Robot.inverse_dynamics`).  Immutable
    and safe to share between threads: each call's scratch is its own.  Every method takes
    ``out=`` (an array of the result's shape, written and returned) or allocates its result."""

    robot: HasChain
    gravity: bool = True
    motor_inertia: bool = True
    friction: bool = True
    _held: tuple[np.ndarray, ...] = field(init=False, repr=False)  # what the specs' addresses point to
    _rnea: int = field(init=False, repr=False)  # addresses of the kernels' specs (motorcap.dynamics._small.SPEC)
    _gravity: int = field(init=False, repr=False)
    _crba: int = field(init=False, repr=False)
    _aba: int = field(init=False, repr=False)
    _n: int = field(init=False, repr=False)

    def __post_init__(self) -> None:
        chain = self.robot.chain
        arm = np.array(chain.armature if self.motor_inertia else np.zeros(chain.n), dtype=np.float64)
        held: list[np.ndarray] = [arm]
        specs = {}
        for name, algorithm, switches in (("_rnea", "rnea", (self.gravity, self.motor_inertia, self.friction)),
                                          ("_gravity", "rnea", (True, False, False)),
                                          ("_crba", "crba", (True, self.motor_inertia, True)),
                                          ("_aba", "aba", (self.gravity, True, self.friction))):
            one, wide = lane_kernel(chain, algorithm, 1), lane_kernel(chain, algorithm)
            assert one.slots == wide.slots  # one parameter vector serves both
            P = np.ascontiguousarray(wide.switched(*switches), dtype=np.float64)
            spec = np.array([one.fn.address, wide.fn.address, P.ctypes.data, chain.n,
                             arm.ctypes.data if algorithm == "aba" else 0], dtype=np.int64)
            held += [P, spec]
            # a chain with mimic joints runs on more joints than the robot has: the general path maps them
            specs[name] = int(spec.ctypes.data) if chain.coupling is None else 0
        for array in held:
            array.setflags(write=False)
        for name, value in (*specs.items(), ("_held", tuple(held)), ("_n", chain.n)):
            object.__setattr__(self, name, value)

    def inverse_dynamics(self, q: Any, qd: Any, qdd: Any, out: Any = None) -> FloatArray:
        """Joint torques (..., n) N·m of ``q`` rad, ``qd`` rad/s, ``qdd`` rad/s², each (..., n)."""
        try:
            y = np.empty(q.shape) if out is None else out
            if not _small.rnea(self._rnea, q, qd, qdd, y):
                return y  # type: ignore[no-any-return]
        except (TypeError, AttributeError):  # not float64 arrays: the general path converts them
            pass
        result = rigid_body.inverse_dynamics(self.robot, q, qd, qdd, gravity=self.gravity,
                                             motor_inertia=self.motor_inertia, friction=self.friction)
        return _into(result, out)

    def gravity_torques(self, q: Any, out: Any = None) -> FloatArray:
        """Gravity torques g(q) (..., n) N·m at ``q`` (..., n) rad."""
        try:
            y = np.empty(q.shape) if out is None else out
            if not _small.gravity(self._gravity, q, y):
                return y  # type: ignore[no-any-return]
        except (TypeError, AttributeError):
            pass
        return _into(rigid_body.gravity_torques(self.robot, q), out)

    def mass_matrix(self, q: Any, out: Any = None) -> FloatArray:
        """Joint-space inertia (..., n, n) kg·m² at ``q`` (..., n) rad."""
        try:
            y = np.empty((*q.shape, self._n)) if out is None else out
            if not _small.crba(self._crba, q, y):
                return y  # type: ignore[no-any-return]
        except (TypeError, AttributeError):
            pass
        return _into(rigid_body.mass_matrix(self.robot, q, motor_inertia=self.motor_inertia), out)

    def forward_dynamics(self, q: Any, qd: Any, tau: Any, out: Any = None) -> FloatArray:
        """Joint accelerations (..., n) rad/s² under torques ``tau`` (..., n) N·m."""
        try:
            y = np.empty(q.shape) if out is None else out
            if not _small.aba(self._aba, q, qd, tau, y):
                return y  # type: ignore[no-any-return]
        except (TypeError, AttributeError):
            pass
        result = rigid_body.forward_dynamics(self.robot, q, qd, tau, gravity=self.gravity,
                                             motor_inertia=self.motor_inertia, friction=self.friction)
        return _into(result, out)


def _into(result: FloatArray, out: ArrayLike | None) -> FloatArray:
    """The general path's ``result``, written into ``out`` when one was given (of its shape)."""
    if out is None or not isinstance(out, np.ndarray):
        return result
    if out.shape != result.shape:
        raise InvalidParameterError("out", out.shape, f"must have the result's shape {result.shape}")
    out[...] = result
    return out
