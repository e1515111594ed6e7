"""Controllers and their steady-state compliance ``K`` (docs/method.md §3).

Under a ramp reference (constant joint velocity, ``qdd_d = 0``) the tracking error
``e = q_d - q`` settles to ``K (tau_actual - tau_model)``:

* ``pd-feedforward``: ``tau = tau_model(q_d, qd_d, qdd_d) + Kp (q_d - q) + Kv (qd_d - qd)``,
  gains in N·m/rad and N·m·s/rad, ``K = Kp⁻¹``;
* ``computed-torque``: ``tau = M_model(q) (qdd_d + Kv ė + Kp e) + h_model(q, qd) + g_model(q)
  + F_model(qd_d)`` (friction compensated at the reference velocity), gains in 1/s² and 1/s,
  ``K = Kp⁻¹ M_model(q)⁻¹``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from motorcap.arrays import frozen_array
from motorcap.exceptions import InvalidParameterError
from motorcap.robots.model import Robot

ControllerKind = Literal["pd-feedforward", "computed-torque"]
CONTROLLERS: tuple[ControllerKind, ...] = ("pd-feedforward", "computed-torque")
FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Controller:
    """A joint-space controller: ``kind`` and per-joint gains ``kp``, ``kv`` (n,)."""

    kind: ControllerKind
    kp: FloatArray
    kv: FloatArray

    def __post_init__(self) -> None:
        if self.kind not in CONTROLLERS:
            raise InvalidParameterError("controller", self.kind, f"must be one of {', '.join(CONTROLLERS)}")
        kp = np.asarray(self.kp, dtype=np.float64)
        object.__setattr__(self, "kp", frozen_array(kp, kp.shape, "kp"))
        object.__setattr__(self, "kv", frozen_array(self.kv, kp.shape, "kv"))
        if kp.ndim != 1 or np.any(self.kp <= 0):
            raise InvalidParameterError("kp", self.kp, "gains must be a vector of positive numbers")
        if np.any(self.kv < 0):
            raise InvalidParameterError("kv", self.kv, "gains must be >= 0")

    def compliance(self, model: Robot, q: ArrayLike) -> FloatArray:
        """Steady-state ``K`` (..., n, n) at ``q`` (..., n): rad per N·m of torque error."""
        if self.kp.shape != (model.dof,):
            raise InvalidParameterError("kp", self.kp, f"need {model.dof} gains for {model.name}")
        q = np.asarray(q, dtype=np.float64)
        kinv = np.diag(1.0 / self.kp)
        if self.kind == "pd-feedforward":
            return np.broadcast_to(kinv, (*q.shape[:-1], model.dof, model.dof)).copy()
        return kinv @ np.linalg.inv(model.mass_matrix(q))

    def joint_error(self, model: Robot, q: ArrayLike, dtau: ArrayLike) -> FloatArray:
        """Steady-state joint error ``e = K Δτ`` (..., n) rad for torque errors ``dtau`` (..., n) N·m
        at ``q`` (..., n).  Under PD + feedforward ``K`` is diagonal and this is ``Δτ / Kp``,
        the same numbers as the matrix product without its zero terms."""
        dtau = np.asarray(dtau, dtype=np.float64)
        if self.kind == "pd-feedforward":
            if self.kp.shape != (model.dof,):
                raise InvalidParameterError("kp", self.kp, f"need {model.dof} gains for {model.name}")
            return np.asarray(dtau * (1.0 / self.kp), dtype=np.float64)
        return np.asarray(np.einsum("...ij,...j->...i", self.compliance(model, q), dtau), dtype=np.float64)


def default_controller(model: Robot, q_ref: ArrayLike, kind: ControllerKind = "pd-feedforward", *,
                       omega_n: float = 30.0, zeta: float = 1.0) -> Controller:
    """Gains of docs/method.md §3 for ``model`` at its reference configuration ``q_ref`` (n,).

    PD + feedforward: ``Kp_i = M_ii(q_ref) ωn²``, ``Kv_i = 2 ζ M_ii(q_ref) ωn`` with the
    model's mass matrix (reflected motor inertia included).  Computed torque: the same
    closed-loop poles with the model's inertia factored out, ``Kp = ωn²``, ``Kv = 2 ζ ωn``.
    """
    if not (np.isfinite(omega_n) and omega_n > 0):
        raise InvalidParameterError("omega_n", omega_n, "must be > 0 rad/s")
    if not (np.isfinite(zeta) and zeta >= 0):
        raise InvalidParameterError("zeta", zeta, "must be >= 0")
    if kind == "computed-torque":
        ones = np.ones(model.dof)
        return Controller(kind, ones * omega_n**2, ones * 2 * zeta * omega_n)
    m = np.diagonal(model.mass_matrix(np.asarray(q_ref, dtype=np.float64)))
    bad = np.flatnonzero(~(m > 0))
    if bad.size:
        names = ", ".join(model.joint_names[j] for j in bad)
        raise InvalidParameterError("default gains", [float(m[j]) for j in bad],
                                    f"joint {names} moves no inertia (massless links, no motor inertia), so the "
                                    "M_ii ωn² rule gives no gain: give --kp/--kv, or armature_kgm2 in the sidecar")
    return Controller(kind, m * omega_n**2, 2 * zeta * m * omega_n)


def controller_with_gains(model: Robot, q_ref: ArrayLike, kind: ControllerKind, kp: ArrayLike | None,
                          kv: ArrayLike | None) -> Controller:
    """The default controller with any of its gains replaced (per joint, (n,))."""
    for name, gains in (("kp", kp), ("kv", kv)):
        if gains is not None and np.shape(gains) != (model.dof,):
            raise InvalidParameterError(name, gains, f"need one gain per joint: {model.dof} for {model.name}, "
                                                     f"got {np.size(gains)}")
    base = default_controller(model, q_ref, kind)
    return Controller(kind, base.kp if kp is None else np.asarray(kp, dtype=np.float64),
                      base.kv if kv is None else np.asarray(kv, dtype=np.float64))
