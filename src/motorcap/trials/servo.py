"""The digital servo of the closed-loop experiment: its settings, and the rate and substeps it
needs to be stable (docs/method.md §13).

The discrete loop (zero-order hold, backward-difference velocity) is stable when the spectral
radius of its linearisation at the target is below 1; motorcap raises the rate to the next
250 Hz step above 1.2 times the minimum.  The plant's own stiffness (the largest eigenvalue of
``M⁻¹ B``, viscous damping over inertia) sets the RK4 substeps per tick.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from motorcap.control.controller import Controller
from motorcap.dynamics.rigid_body import viscous_torques
from motorcap.exceptions import InvalidParameterError
from motorcap.robots.model import Robot

FloatArray = NDArray[np.float64]


CONTROLLER_CODE = {"pd-feedforward": 0, "computed-torque": 1, "passive": 2}


DEFAULT_RATE_HZ = 1000.0


MAX_RATE_HZ = 1e6


MAX_SUBSTEPS = 4096


RK4_REAL_STABILITY = 2.785  # RK4 is stable for real eigenvalues h·λ in [-2.785, 0]


@dataclass(frozen=True)
class ServoSettings:
    """The digital servo and the simulation.

    Attributes:
        rate_hz: servo rate (Hz); torques are held between ticks.  ``None``: 1 kHz, or the
            lowest round rate with a 20 % stability margin when the gains need more
            (:func:`choose_servo`).
        substeps: RK4 steps per servo tick; ``None``: as many as the plant's own stiffness
            (viscous friction over inertia) needs for RK4 to stay stable (:func:`choose_servo`).
        accel_per_s2: path acceleration of the trapezoid (1/s², the path runs 0 → 1 from
            S to G); None = the gentlest that reaches cruise exactly at S.
        joint_accel_limit_rad_s2: alternatively, per-joint acceleration limits (n,) that
            set the path acceleration (the binding joint reaches its limit).
        quantization_rad: encoder resolution (scalar or (n,)), 0 = ideal.
        noise_rad: standard deviation of position measurement noise, 0 = none.
        seed: noise seed; the same seed gives bit-identical results.
        friction_smoothing_rad_s: the velocity scale ``v_eps`` of the tanh-smoothed Coulomb
            friction of the actual robot (rad/s or m/s): friction is within 1e-8 of
            Coulomb's above ``10 v_eps``.
        band_substeps: steps per servo tick of the L-stable Rosenbrock method (ROS2) that
            integrates a tick while a moving joint is in its Coulomb friction's stiff band
            (32: within 1.1e-4 of a DOP853 reference at the PUMA's most friction-sensitive trial).
        stiff_substeps: Rosenbrock steps per servo tick out of the friction band too, instead of
            RK4: for a plant whose own viscous damping is too stiff for one RK4 step per tick (a
            light joint with a damped axis), which L-stability damps at any step instead of
            resolving it with hundreds of RK4 steps.  0: RK4 out of the band.  Chosen by
            :func:`choose_servo` (``band_substeps``) when ``substeps`` is left ``None``.
        encoder_velocity: the controller takes the velocity as the backward difference of the
            measured positions over one tick, as a real servo does (always so with noise or
            quantization); False with neither: it reads the true velocity.
    """

    rate_hz: float | None = None
    substeps: int | None = None
    accel_per_s2: float | None = None
    joint_accel_limit_rad_s2: tuple[float, ...] | None = None
    quantization_rad: float = 0.0
    noise_rad: float = 0.0
    seed: int = 0
    friction_smoothing_rad_s: float = 1e-4
    band_substeps: int = 32
    stiff_substeps: int = 0
    encoder_velocity: bool = False

    def __post_init__(self) -> None:
        if self.rate_hz is not None and not (np.isfinite(self.rate_hz) and 0 < self.rate_hz <= MAX_RATE_HZ):
            raise InvalidParameterError("servo rate", self.rate_hz, f"must be > 0 and <= {MAX_RATE_HZ:g} Hz")
        if self.substeps is not None and (int(self.substeps) != self.substeps
                                          or not 1 <= self.substeps <= MAX_SUBSTEPS):
            raise InvalidParameterError("substeps", self.substeps, f"must be a whole number in [1, {MAX_SUBSTEPS}]")
        for name in ("quantization_rad", "noise_rad"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise InvalidParameterError(name, v, "must be finite and >= 0")
        if int(self.seed) != self.seed or not 0 <= self.seed < 2**63:
            raise InvalidParameterError("seed", self.seed, "must be a whole number in [0, 2**63)")
        if int(self.band_substeps) != self.band_substeps or not 1 <= self.band_substeps <= MAX_SUBSTEPS:
            raise InvalidParameterError("band substeps", self.band_substeps,
                                        f"must be a whole number in [1, {MAX_SUBSTEPS}]")
        if int(self.stiff_substeps) != self.stiff_substeps or not 0 <= self.stiff_substeps <= MAX_SUBSTEPS:
            raise InvalidParameterError("stiff substeps", self.stiff_substeps,
                                        f"must be a whole number in [0, {MAX_SUBSTEPS}] (0: RK4)")
        if not (np.isfinite(self.friction_smoothing_rad_s) and self.friction_smoothing_rad_s > 0):
            raise InvalidParameterError("friction smoothing", self.friction_smoothing_rad_s, "must be > 0 rad/s")
        if self.accel_per_s2 is not None and not (np.isfinite(self.accel_per_s2) and self.accel_per_s2 > 0):
            raise InvalidParameterError("acceleration", self.accel_per_s2, "must be > 0 (1/s²)")


def _loop_input_gain(model: Robot, controller: Controller, q: ArrayLike) -> FloatArray:
    """``M⁻¹`` of the linearised plant ``qdd = M⁻¹ τ`` (identity for computed torque), (n, n)."""
    if controller.kind == "computed-torque":
        return np.eye(model.dof)
    return np.asarray(np.linalg.inv(model.mass_matrix(q)), dtype=np.float64)


def _spectral_radius(Minv: FloatArray, controller: Controller, rate_hz: float) -> float:
    # the plant is a double integrator, so its zero-order-hold discretisation is exact in
    # closed form: Ad = [[1, T], [0, 1]], Bd = [[T²/2], [T]] M⁻¹
    T = 1.0 / rate_hz
    n = Minv.shape[0]
    eye = np.eye(n)
    Ad = np.block([[eye, T * eye], [np.zeros((n, n)), eye]])
    Bd = np.vstack([0.5 * T * T * Minv, T * Minv])
    gain = np.hstack([np.diag(controller.kp), np.diag(controller.kv)])
    return float(np.max(np.abs(np.linalg.eigvals(Ad - Bd @ gain))))


def servo_spectral_radius(model: Robot, controller: Controller, q: ArrayLike, rate_hz: float) -> float:
    """Spectral radius of the sampled closed loop (ZOH, linearised at ``q``); < 1 is stable."""
    return _spectral_radius(_loop_input_gain(model, controller, q), controller, rate_hz)


def minimum_servo_rate(model: Robot, controller: Controller, q: ArrayLike) -> float:
    """The lowest servo rate (Hz) at which the sampled loop is stable at ``q`` (bisection
    in log rate to 1e-9 relative)."""
    Minv = _loop_input_gain(model, controller, q)
    lo, hi = 1.0, 1e6
    if _spectral_radius(Minv, controller, hi) >= 1.0:
        return np.inf
    while hi / lo > 1.0 + 1e-9:
        mid = np.sqrt(lo * hi)
        if _spectral_radius(Minv, controller, mid) < 1.0:
            hi = mid
        else:
            lo = mid
    return hi


def plant_stiffness(robot: Robot, q: ArrayLike) -> float:
    """The fastest decay rate (1/s) of the plant's own viscous friction, ``max eig(M⁻¹ B)`` at
    ``q``: explicit RK4 needs ``h · rate <= 2.785`` on it.  (The Coulomb slope near rest is taken
    implicitly by the servo kernel and does not bound the step.)"""
    B = viscous_torques(robot, np.eye(robot.dof))  # column j: torques of unit velocity of joint j
    if not np.any(B):
        return 0.0
    lam = np.linalg.eigvals(np.linalg.solve(robot.mass_matrix(q), B.T))
    return float(np.max(np.real(lam)))


class ServoChoice(NamedTuple):
    """Concrete servo settings and, in words, what was chosen and why."""

    settings: ServoSettings
    notes: tuple[str, ...]


def choose_servo(model: Robot, controller: Controller, q: ArrayLike, settings: ServoSettings,
                 actuals: Sequence[Robot] = ()) -> ServoChoice:
    """Fill in the servo rate and substeps left ``None``, or refuse given ones that cannot work.

    The rate: 1 kHz unless the sampled loop (:func:`minimum_servo_rate`) needs more, then the
    next multiple of 250 Hz above 1.2 × that.  Substeps: enough RK4 steps per tick for the
    stiffest plant among ``model`` and ``actuals`` (:func:`plant_stiffness`, 20 % margin), or,
    where those would cost more plant evaluations than a Rosenbrock tick of ``band_substeps``
    steps, that L-stable method on every tick (``stiff_substeps``).
    """
    notes = []
    need = minimum_servo_rate(model, controller, q)
    if not np.isfinite(need):
        raise InvalidParameterError("gains", controller.kp, "no servo rate up to 1 MHz keeps this loop stable; "
                                                            "lower --kp/--kv")
    rate = settings.rate_hz
    if rate is None:
        rate = DEFAULT_RATE_HZ
        if rate < 1.2 * need:
            rate = float(250.0 * np.ceil(1.2 * need / 250.0))
            notes.append(f"servo rate {rate:g} Hz: the gains need > {need:.4g} Hz for a stable sampled loop "
                         f"(1 kHz is not enough); set --servo-rate, or lower --kp/--kv")
    elif rate < 1.2 * need:
        raise InvalidParameterError(
            "servo rate", rate,
            f"too low for these gains: the sampled loop needs > {need:.4g} Hz to be stable (use --servo-rate "
            f"{250.0 * np.ceil(1.2 * need / 250.0):g} or more for a 20 % margin) or lower --kp/--kv")
    lam = max(plant_stiffness(r, q) for r in (model, *actuals))
    sub_need = max(1, int(np.ceil(1.2 * lam / (RK4_REAL_STABILITY * rate))))
    rosenbrock_cheaper = 4 * sub_need > 2 * settings.band_substeps  # RK4 steps: 4 evaluations; ROS2: 2
    substeps, stiff = settings.substeps, settings.stiff_substeps
    if stiff:
        substeps = substeps or 1
    elif substeps is None:
        substeps = sub_need
        if rosenbrock_cheaper:
            substeps, stiff = 1, settings.band_substeps  # every tick a band tick
            notes.append(f"the L-stable Rosenbrock method ({stiff} steps per servo tick) for every tick: the "
                         f"joints' own viscous damping decays in {1 / lam:.3g} s, which RK4 would need "
                         f"{sub_need} steps per {1 / rate:.3g} s tick to follow; --substeps {sub_need} for RK4")
        elif sub_need > 1:
            notes.append(f"{substeps} RK4 substeps per servo tick: the joints' own viscous damping decays in "
                         f"{1 / lam:.3g} s, faster than one {1 / rate:.3g} s step can follow; set --substeps")
    elif substeps < sub_need:
        raise InvalidParameterError(
            "substeps", substeps,
            f"too few: the joints' own viscous damping (time constant {1 / lam:.3g} s) needs --substeps {sub_need} "
            f"or more at {rate:g} Hz" + (" (or leave --substeps out: so stiff a plant is then integrated by an "
                                          "L-stable Rosenbrock method)" if rosenbrock_cheaper else ""))
    if substeps > MAX_SUBSTEPS or rate * max(substeps, stiff) > 1e8:
        raise InvalidParameterError("integration rate", rate * max(substeps, stiff),
                                    "above 1e8 steps per second of motion: the model is too stiff to simulate; "
                                    "check the URDF <dynamics damping> against the link inertias")
    return ServoChoice(dataclasses.replace(settings, rate_hz=float(rate), substeps=int(substeps),
                                           stiff_substeps=int(stiff)), tuple(notes))


def servo_time_constant(model: Robot, controller: Controller, q: ArrayLike) -> float:
    """The slowest joint's error time constant ``2ζ/ωn`` (s) of the continuous loop at ``q``."""
    m = np.ones(model.dof) if controller.kind == "computed-torque" else np.diagonal(model.mass_matrix(q))
    wn = np.sqrt(controller.kp / m)
    zeta = controller.kv / (2 * np.sqrt(controller.kp * m))
    return float(np.max(2 * zeta / wn))
