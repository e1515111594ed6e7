"""The words that describe a closed-loop experiment to the compiled servo loop, and the fields
they are made of.

The compiled loop (:mod:`motorcap.trials.servo_code`) reads the whole experiment from one
array of int64 words (:func:`describe`): each array as its type code, address and shape, each
number as its code and value, a float as its bits.  It checks every code and the words' count,
and runs nothing (:data:`LAYOUT`) when they do not describe the experiment it was compiled
for; the shapes it takes as given, which is why only :func:`describe` writes the words, from
the arrays themselves.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from motorcap.exceptions import MotorcapError

INT, FLOAT = 1, 2  # the codes of a number's word pair: (code, value)
INTS, FLOATS = 10, 20  # plus the dimension count: the codes of an array's words (code, address, *shape)
OK, NO_MEMORY, LAYOUT, RAISED = 0, 1, 2, 3  # what the compiled loop returns


class Plant(NamedTuple):
    """The actual robots (R of one structure): ``params`` (R, p) their ABA parameter vectors;
    (R, n) armature, viscous and Coulomb friction, torque and velocity limits, and the mass
    matrix diagonal (the substep rule's joint inertia); ``group_robot`` (G,) the robot each
    group of lanes drives."""

    params: np.ndarray
    armature: np.ndarray
    viscous: np.ndarray
    coulomb_pos: np.ndarray
    coulomb_neg: np.ndarray
    torque_limit: np.ndarray
    velocity_limit: np.ndarray
    group_robot: np.ndarray
    inertia_diag: np.ndarray


class Model(NamedTuple):
    """What the controller knows: the model's RNEA parameters (p,) and friction (n,)."""

    params: np.ndarray
    viscous: np.ndarray
    coulomb_pos: np.ndarray
    coulomb_neg: np.ndarray


class Servo(NamedTuple):
    """The digital servo: ``kind`` (0 PD + feedforward, 1 computed torque, 2 passive), gains
    ``kp, kv`` (n,), friction smoothing ``v_eps``, quantisation and noise (n,, rad), the noise
    ``seed``, the tick ``period`` (s), RK4 ``substeps`` per tick, ``band_substeps`` Rosenbrock
    steps per tick in the friction band, ``stiff_substeps`` Rosenbrock steps per tick out of it
    (0: RK4 there; else every tick is a Rosenbrock tick, for a plant whose own viscous damping
    is too stiff for RK4); ``exact`` when there is neither noise nor quantisation (the
    controller reads the true velocity)."""

    kind: int
    kp: np.ndarray
    kv: np.ndarray
    v_eps: np.ndarray
    quantization: np.ndarray
    noise: np.ndarray
    seed: int
    period: float
    substeps: int
    band_substeps: int
    stiff_substeps: int
    exact: bool  # no noise, no quantisation: the controller reads the true state


class Trials(NamedTuple):
    """Per trial ``b``: ``trial_id`` (B,) the noise key; ``q_pre, theta_diff`` (B, n) the
    reference ``q_pre + s(t) θ_diff``; ``rho, accel`` (B,) its path speed and acceleration;
    ``t_read, t_stop`` (B,) when to read the state (G) and stop; ``q_start, qd_start`` (B, n)."""

    trial_id: np.ndarray
    q_pre: np.ndarray
    theta_diff: np.ndarray
    rho: np.ndarray
    accel: np.ndarray
    t_read: np.ndarray
    t_stop: np.ndarray
    q_start: np.ndarray
    qd_start: np.ndarray


class Results(NamedTuple):
    """Outputs, per trial: (B, n) actual ``q, qd`` and reference ``qref, qdref`` at ``t_read``,
    the joint error rate ``edot``; (B,) ``saturated`` ticks, ``ticks`` run, ``velocity`` limit
    breach (0/1), ``failed`` (1: non-positive articulated inertia or non-finite state; the trial
    stops there), ``evaluations`` the plant's ABA evaluations (the work); ``tau_ratio`` (B, 2) peak
    |τ|/limit commanded and applied; ``traj`` (B, k, 2n)
    ``q, qd`` after every ``traj_every``-th tick when k > 0."""

    q: np.ndarray
    qd: np.ndarray
    qref: np.ndarray
    qdref: np.ndarray
    edot: np.ndarray
    saturated: np.ndarray
    ticks: np.ndarray
    velocity: np.ndarray
    tau_ratio: np.ndarray
    failed: np.ndarray
    evaluations: np.ndarray
    traj: np.ndarray
    traj_every: int


def describe(lanes: int, aba: int, rnea: int, *parts: tuple[object, ...]) -> np.ndarray:
    """The int64 words that describe one experiment to the compiled loop: its lane count, the
    addresses of the plant's ABA and the model's RNEA lane kernels, then every field of
    ``parts`` (:class:`Plant`, :class:`Model`, :class:`Servo`, :class:`Trials`, :class:`Results`)
    in order.  Arrays must be C-contiguous float64 or int64 and stay alive while the loop runs:
    the words hold their addresses.  The first word is the words' count."""
    words: list[int] = [0, INT, lanes, INT, aba, INT, rnea]
    for value in (v for part in parts for v in part):
        if isinstance(value, np.ndarray):
            code = {np.dtype(np.float64): FLOATS, np.dtype(np.int64): INTS}.get(value.dtype)
            if code is None or not value.flags.c_contiguous:
                raise MotorcapError(f"the servo loop takes C-contiguous float64 or int64 arrays, not "
                                    f"{value.dtype} {value.shape} (a motorcap bug: please report it)")
            words += [code + value.ndim, value.ctypes.data, *value.shape]
        elif isinstance(value, float | np.floating):
            words += [FLOAT, int(np.float64(value).view(np.int64))]
        else:
            words += [INT, int(value)]  # type: ignore[call-overload]
    words[0] = len(words)
    return np.array(words, dtype=np.int64)
