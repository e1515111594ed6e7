"""The robot model: immutable values describing a serial chain and its drives.

A :class:`Robot` is a chain of :class:`Joint` s, each carrying one :class:`Link`
(rigid body).  Joint ``i`` is placed in the frame of link ``i - 1`` (the base for
``i = 0``) by a homogeneous transform, then rotates about (revolute) or slides
along (prismatic) its unit ``axis``; link ``i``'s inertial data are expressed in
joint ``i``'s frame after that motion.  Units are SI throughout: m, rad, kg,
kg·m², N·m (N for prismatic joints), s.

Drive data follow docs/method.md §2: the reflected motor inertia (armature) is
``gear_ratio**2 * motor_inertia`` and friction is held on the joint side,
``viscous * qd + coulomb_pos`` (``qd > 0``) or ``+ coulomb_neg`` (``qd < 0``).

Values are frozen and their arrays read-only; every change (a model error, a new
end-effector) returns a new :class:`Robot`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from types import MappingProxyType
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from motorcap.arrays import frozen_array, read_only, relative_errors
from motorcap.dynamics import kinematics, rigid_body
from motorcap.dynamics.chain import Chain
from motorcap.dynamics.kinematics import Pose
from motorcap.exceptions import InvalidParameterError, UnknownNameError
from motorcap.robots.dh_table import DHTable

if TYPE_CHECKING:
    from motorcap.dynamics.prepared import Prepared

FloatArray = NDArray[np.float64]
JointKind = Literal["revolute", "prismatic"]


MAX_MIMIC_MULTIPLIER = 1e3  # |q_follower / q_leader| of a mimic joint, composed along a chain

_EYE3 = np.eye(3)
_ROTATION_TOL = 1e-9 + 1e-5 * _EYE3  # numpy.allclose(R Rᵀ, I, atol=1e-9), entry by entry
_LAST_ROW = np.array([0.0, 0.0, 0.0, 1.0])
_LAST_ROW_TOL = 1e-8 + 1e-5 * _LAST_ROW  # numpy.allclose's defaults


def _check_transform(T: FloatArray, name: str) -> None:
    """A proper rigid transform (4, 4), as ``numpy.allclose`` would judge it, without its overhead
    (a robot is checked transform by transform each time a model error makes a new one)."""
    R = T[:3, :3]
    (a, b, c), (d, e, f), (g, h, i) = R.tolist()
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    if not (np.all(np.abs(R @ R.T - _EYE3) <= _ROTATION_TOL) and det > 0):
        raise InvalidParameterError(name, T, "rotation part is not a proper rotation matrix")
    if not np.all(np.abs(T[3] - _LAST_ROW) <= _LAST_ROW_TOL):
        raise InvalidParameterError(name, T, "last row of a homogeneous transform must be [0, 0, 0, 1]")


@dataclass(frozen=True)
class Link:
    """A rigid body: ``mass`` (kg), ``com`` (3,) m and ``inertia`` (3, 3) kg·m² about the COM.

    ``com`` and ``inertia`` are expressed in the frame of the joint that carries the link.
    """

    name: str
    mass: float
    com: FloatArray
    inertia: FloatArray

    def __post_init__(self) -> None:
        m = float(self.mass)
        if not math.isfinite(m) or m < 0.0:
            raise InvalidParameterError(f"link {self.name!r} mass", self.mass, "must be finite and >= 0 kg")
        object.__setattr__(self, "mass", m)
        object.__setattr__(self, "com", frozen_array(self.com, (3,), f"link {self.name!r} com"))
        inertia = frozen_array(self.inertia, (3, 3), f"link {self.name!r} inertia")
        scale = max(1.0, float(np.abs(inertia).max()))
        if not np.allclose(inertia, inertia.T, atol=1e-12 * scale):
            raise InvalidParameterError(f"link {self.name!r} inertia", inertia, "must be symmetric")
        eig = np.linalg.eigvalsh(inertia)
        if eig.min() < -1e-12 * scale:
            raise InvalidParameterError(
                f"link {self.name!r} inertia",
                inertia,
                f"must be positive semi-definite (smallest eigenvalue {eig.min():.3g} kg·m²)",
            )
        object.__setattr__(self, "inertia", inertia)

    def scaled(self, factor: float) -> Link:
        """This link with mass and inertia tensor multiplied by ``factor`` (COM unchanged)."""
        return dataclasses.replace(self, mass=self.mass * factor, inertia=self.inertia * factor)

    def moved(self, T: FloatArray) -> Link:
        """This link re-expressed after the rigid transform ``T`` (4, 4) of its frame."""
        R = T[:3, :3]
        return dataclasses.replace(self, com=R @ self.com + T[:3, 3], inertia=R @ self.inertia @ R.T)


@dataclass(frozen=True)
class Joint:
    """One joint and its drive.

    Attributes:
        placement: (4, 4) transform of the joint frame (before motion) in the parent link frame.
        axis: (3,) unit axis in the joint frame.
        lower, upper: position limits (rad or m); ``±inf`` when unlimited.
        velocity_limit: rad/s (m/s); ``inf`` when unknown.
        torque_limit: N·m (N), joint side; ``inf`` when unknown.
        gear_ratio: motor turns per joint turn (sign kept, informational beyond the armature).
        motor_inertia: kg·m², motor side; reflected (armature) is ``gear_ratio**2 * motor_inertia``.
        viscous: joint-side viscous friction, N·m·s/rad.
        coulomb_pos, coulomb_neg: joint-side Coulomb friction (N·m) for ``qd > 0`` (>= 0)
            and ``qd < 0`` (<= 0).
        mimic_of: name of the leader joint this joint follows (URDF ``<mimic>``), or ``""``:
            ``q = mimic_multiplier * q_leader + mimic_offset``.  A follower is not a degree of
            freedom; its limits and drive are those of the mechanism, not checked separately.
    """

    name: str
    kind: JointKind
    placement: FloatArray
    axis: FloatArray
    lower: float = -math.inf
    upper: float = math.inf
    velocity_limit: float = math.inf
    torque_limit: float = math.inf
    gear_ratio: float = 1.0
    motor_inertia: float = 0.0
    viscous: float = 0.0
    coulomb_pos: float = 0.0
    coulomb_neg: float = 0.0
    mimic_of: str = ""
    mimic_multiplier: float = 1.0
    mimic_offset: float = 0.0

    def __post_init__(self) -> None:
        who = f"joint {self.name!r}"
        if self.kind not in ("revolute", "prismatic"):
            raise InvalidParameterError(f"{who} kind", self.kind, "must be 'revolute' or 'prismatic'")
        T = frozen_array(self.placement, (4, 4), f"{who} placement")
        _check_transform(T, f"{who} placement")
        object.__setattr__(self, "placement", T)
        axis = np.array(self.axis, dtype=np.float64)
        norm = float(np.linalg.norm(axis)) if axis.shape == (3,) else float("nan")
        if not (math.isfinite(norm) and norm > 1e-12):
            raise InvalidParameterError(f"{who} axis", self.axis, "must be a non-zero finite 3-vector")
        object.__setattr__(self, "axis", frozen_array(axis / norm, (3,), f"{who} axis"))
        for attr in ("lower", "upper", "velocity_limit", "torque_limit", "gear_ratio", "motor_inertia",
                     "viscous", "coulomb_pos", "coulomb_neg", "mimic_multiplier", "mimic_offset"):
            value = float(getattr(self, attr))
            if math.isnan(value):
                raise InvalidParameterError(f"{who} {attr}", value, "must not be NaN")
            object.__setattr__(self, attr, value)
        if not self.lower <= self.upper:
            raise InvalidParameterError(f"{who} limits", (self.lower, self.upper), "lower must be <= upper")
        checks = {
            "velocity_limit": self.velocity_limit > 0,
            "torque_limit": self.torque_limit > 0,
            "gear_ratio": math.isfinite(self.gear_ratio) and self.gear_ratio != 0,
            "motor_inertia": math.isfinite(self.motor_inertia) and self.motor_inertia >= 0,
            "viscous": math.isfinite(self.viscous) and self.viscous >= 0,
            "coulomb_pos": math.isfinite(self.coulomb_pos) and self.coulomb_pos >= 0,
            "coulomb_neg": math.isfinite(self.coulomb_neg) and self.coulomb_neg <= 0,
            "mimic_multiplier": abs(self.mimic_multiplier) <= MAX_MIMIC_MULTIPLIER,
            "mimic_offset": math.isfinite(self.mimic_offset),
        }
        for attr, ok in checks.items():
            if not ok:
                valid = {"velocity_limit": "> 0", "torque_limit": "> 0", "gear_ratio": "finite and non-zero",
                         "coulomb_neg": "<= 0 (it opposes negative velocity)",
                         "mimic_multiplier": f"within ±{MAX_MIMIC_MULTIPLIER:g} (composed along a chain of mimic "
                                             "joints; a coupling beyond that is a unit or typing error)",
                         "mimic_offset": "finite"}.get(attr, "finite and >= 0")
                raise InvalidParameterError(f"{who} {attr}", getattr(self, attr), f"must be {valid}")

    @property
    def armature(self) -> float:
        """Reflected motor inertia ``gear_ratio**2 * motor_inertia`` (kg·m²), joint side."""
        return self.gear_ratio**2 * self.motor_inertia


@dataclass(frozen=True)
class Frame:
    """A named frame rigidly attached to link ``link`` (``-1`` = the base) at ``offset`` (4, 4)."""

    name: str
    link: int
    offset: FloatArray

    def __post_init__(self) -> None:
        T = frozen_array(self.offset, (4, 4), f"frame {self.name!r} offset")
        _check_transform(T, f"frame {self.name!r} offset")
        object.__setattr__(self, "offset", T)


def _freeze_configs(configs: Mapping[str, ArrayLike], n: int) -> Mapping[str, FloatArray]:
    return MappingProxyType({k: frozen_array(v, (n,), f"configuration {k!r}") for k, v in configs.items()})


@dataclass(frozen=True)
class Robot:
    """A serial-chain robot: kinematics, link inertias and drives, immutable.

    Attributes:
        name: short identifier.
        joints, links: one link per joint, in chain order.
        base: (4, 4) pose of the base frame in the world.
        gravity: (3,) gravitational acceleration in the world, m/s².
        end_effector: the frame whose position the task controls.
        frames: named frames that can become the end-effector.
        configurations: named joint vectors (n,), e.g. ``qz``, ``qn``.
        source: where the parameters come from.
        notes: facts a user should know (locked joints, missing data...).
        dh: the DH table the kinematics came from, if any (enables DH errors).
        ee_candidates: frames that can serve as end-effector: those rigidly attached to the
            end-effector's body, then the ends of the robot's other chains (URDF leaves).
    """

    name: str
    joints: tuple[Joint, ...]
    links: tuple[Link, ...]
    base: FloatArray = field(default_factory=lambda: np.eye(4))
    gravity: FloatArray = field(default_factory=lambda: np.array([0.0, 0.0, -9.81]))
    end_effector: Frame | None = None
    frames: Mapping[str, Frame] = field(default_factory=dict)
    configurations: Mapping[str, FloatArray] = field(default_factory=dict)
    source: str = ""
    notes: tuple[str, ...] = ()
    dh: DHTable | None = None
    ee_candidates: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        n = len(self.joints)
        if n == 0:
            raise InvalidParameterError("joints", self.joints, "a robot needs at least one moving joint")
        names = [j.name for j in self.joints]
        for j in self.joints:
            if j.mimic_of and (j.mimic_of not in names or self.joints[names.index(j.mimic_of)].mimic_of):
                raise InvalidParameterError(f"joint {j.name!r} mimic", j.mimic_of,
                                            "must name an independent (non-mimic) joint of the chain")
        if len(self.links) != n:
            raise InvalidParameterError("links", len(self.links), f"need one link per joint ({n})")
        object.__setattr__(self, "joints", tuple(self.joints))
        object.__setattr__(self, "links", tuple(self.links))
        base = frozen_array(self.base, (4, 4), "base")
        _check_transform(base, "base")
        object.__setattr__(self, "base", base)
        object.__setattr__(self, "gravity", frozen_array(self.gravity, (3,), "gravity"))
        ee = self.end_effector or Frame(self.links[-1].name, n - 1, np.eye(4))
        if not -1 <= ee.link < n:
            raise InvalidParameterError("end_effector.link", ee.link, f"must be in [-1, {n - 1}]")
        object.__setattr__(self, "end_effector", ee)
        frames = dict(self.frames)
        frames.setdefault(ee.name, ee)
        object.__setattr__(self, "frames", MappingProxyType(frames))
        object.__setattr__(self, "configurations", _freeze_configs(self.configurations, self.dof))
        object.__setattr__(self, "notes", tuple(self.notes))
        object.__setattr__(self, "ee_candidates", tuple(self.ee_candidates))

    def __reduce__(self) -> tuple[object, ...]:
        """Pickled by its fields (read-only mappings as dictionaries), rebuilt and checked as made."""
        return (_robot_from_fields, ({f.name: dict(v) if isinstance(v, MappingProxyType) else v
                                      for f in dataclasses.fields(self) for v in [getattr(self, f.name)]},))

    def __repr__(self) -> str:
        return (f"Robot({self.name!r}, dof={self.dof}, joints={list(self.joint_names)}, "
                f"end_effector={self.end_effector.name if self.end_effector else None!r}, source={self.source!r})")

    # --- description -------------------------------------------------------------------
    @property
    def actuated(self) -> tuple[Joint, ...]:
        """The independent joints (degrees of freedom), in chain order; mimic followers excluded."""
        return tuple(j for j in self.joints if not j.mimic_of)

    @property
    def dof(self) -> int:
        """Number of degrees of freedom ``n`` (moving joints less mimic followers)."""
        return len(self.actuated)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the ``n`` degrees of freedom."""
        return tuple(j.name for j in self.actuated)

    @cached_property
    def coupling(self) -> tuple[FloatArray, FloatArray] | None:
        """``(G, offset)`` with chain coordinates ``q_chain = G q + offset`` ((m, n) and (m,)) when
        the chain has mimic joints (``m`` chain joints, ``n`` DOF); ``None`` otherwise."""
        if self.dof == len(self.joints):
            return None
        index = {j.name: i for i, j in enumerate(self.actuated)}
        G = np.zeros((len(self.joints), self.dof))
        offset = np.zeros(len(self.joints))
        for r, j in enumerate(self.joints):
            if j.mimic_of:
                G[r, index[j.mimic_of]] = j.mimic_multiplier
                offset[r] = j.mimic_offset
            else:
                G[r, index[j.name]] = 1.0
        G.setflags(write=False)
        offset.setflags(write=False)
        return G, offset

    def _joint_array(self, attr: str) -> FloatArray:
        arr = np.array([getattr(j, attr) for j in self.actuated], dtype=np.float64)
        arr.setflags(write=False)
        return arr

    @property
    def lower_limits(self) -> FloatArray:
        """(n,) lower position limits, rad (m)."""
        return self._joint_array("lower")

    @property
    def upper_limits(self) -> FloatArray:
        """(n,) upper position limits, rad (m)."""
        return self._joint_array("upper")

    @property
    def velocity_limits(self) -> FloatArray:
        """(n,) joint velocity limits, rad/s (m/s); inf where unknown."""
        return self._joint_array("velocity_limit")

    @property
    def torque_limits(self) -> FloatArray:
        """(n,) joint-side torque limits, N·m (N); inf where unknown."""
        return self._joint_array("torque_limit")

    @property
    def armature(self) -> FloatArray:
        """(n,) reflected motor inertias, kg·m²."""
        return self._joint_array("armature")

    @property
    def masses(self) -> FloatArray:
        """(n,) link masses, kg."""
        arr = np.array([link.mass for link in self.links])
        arr.setflags(write=False)
        return arr

    def configuration(self, name: str) -> FloatArray:
        """The named configuration (n,) rad, or :class:`UnknownNameError` listing the valid ones."""
        try:
            return self.configurations[name]
        except KeyError:
            raise UnknownNameError("configuration", name, sorted(self.configurations)) from None

    @cached_property
    def chain(self) -> Chain:
        """The flat, read-only arrays the dynamics code reads (derived)."""
        J, L = self.joints, self.links
        ee = self.end_effector
        assert ee is not None
        return Chain(
            name=self.name,
            kind=read_only(np.array([0 if j.kind == "revolute" else 1 for j in J], dtype=np.int64)),
            place_R=read_only(np.array([j.placement[:3, :3] for j in J])),
            place_p=read_only(np.array([j.placement[:3, 3] for j in J])),
            axis=read_only(np.array([j.axis for j in J])),
            mass=read_only(np.array([link.mass for link in L])),
            com=read_only(np.array([link.com for link in L])),
            inertia=read_only(np.array([link.inertia for link in L])),
            armature=read_only(np.array([j.armature for j in J])),
            viscous=read_only(np.array([j.viscous for j in J])),
            coulomb_pos=read_only(np.array([j.coulomb_pos for j in J])),
            coulomb_neg=read_only(np.array([j.coulomb_neg for j in J])),
            base_R=read_only(self.base[:3, :3]),
            base_p=read_only(self.base[:3, 3]),
            gravity=read_only(self.gravity),
            ee_link=int(ee.link),
            ee_R=read_only(ee.offset[:3, :3]),
            ee_p=read_only(ee.offset[:3, 3]),
            joint_names=self.joint_names,
            lower=read_only(self.lower_limits),
            upper=read_only(self.upper_limits),
            coupling=self.coupling,
        )

    # --- changes return new robots ---------------------------------------------------------
    def replace(self, **changes: object) -> Robot:
        """A copy with fields replaced (validated again)."""
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]

    def with_end_effector(self, name: str, tool: ArrayLike | None = None) -> Robot:
        """This robot with end-effector the named frame, optionally followed by ``tool`` (4, 4)."""
        try:
            frame = self.frames[name]
        except KeyError:
            raise UnknownNameError("frame", name, sorted(self.frames)) from None
        if tool is not None:
            T = frozen_array(tool, (4, 4), "tool")
            frame = Frame(f"{name}+tool", frame.link, frame.offset @ T)
        return self.replace(end_effector=frame)

    def with_link_mass_scale(self, delta: ArrayLike) -> Robot:
        """Every link ``i``'s mass and inertia tensor times ``1 + delta[i]`` (COMs, drives unchanged).

        ``delta`` is a scalar or one value per chain link (``len(links)``; the DOF ``n`` unless
        mimic joints follow their leaders), relative (``-0.01`` = -1 %), each > -1.
        """
        d = relative_errors("mass error", delta, len(self.links))
        return self.replace(links=tuple(link.scaled(1.0 + di) for link, di in zip(self.links, d, strict=True)))

    def with_mass_error(self, delta: float) -> Robot:
        """The *actual* robot of docs/method.md §10: all link masses and inertia tensors times
        ``1 + delta``.  Centres of mass, motor inertias and friction are unchanged, so
        ``g_actual = (1 + delta) g_model`` and ``h_actual = (1 + delta) h_model`` exactly."""
        if not isinstance(delta, int | float) or not math.isfinite(delta):
            raise InvalidParameterError("mass error", delta, "must be a finite number")
        return self.with_link_mass_scale(float(delta))

    # --- dynamics and kinematics, batched (..., n) ------------------------------------------
    def inverse_dynamics(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, *, gravity: bool = True,
                         motor_inertia: bool = True, friction: bool = True) -> FloatArray:
        """Joint torques (..., n) N·m for ``q`` rad, ``qd`` rad/s, ``qdd`` rad/s², each (..., n)."""
        return rigid_body.inverse_dynamics(self, q, qd, qdd, gravity=gravity, motor_inertia=motor_inertia,
                                           friction=friction)

    def prepared(self, *, gravity: bool = True, motor_inertia: bool = True, friction: bool = True) -> Prepared:
        """This robot's dynamics ready for calls in a loop (one state in about a microsecond,
        :class:`motorcap.dynamics.prepared.Prepared`); the first one made in a process loads numba."""
        from motorcap.dynamics.prepared import Prepared  # imports numba and its compiled entry points

        return Prepared(self, gravity, motor_inertia, friction)

    def mass_matrix(self, q: ArrayLike, *, motor_inertia: bool = True) -> FloatArray:
        """Joint-space inertia (..., n, n) kg·m² at ``q`` (..., n)."""
        return rigid_body.mass_matrix(self, q, motor_inertia=motor_inertia)

    def gravity_torques(self, q: ArrayLike) -> FloatArray:
        """Gravity torques g(q) (..., n) N·m."""
        return rigid_body.gravity_torques(self, q)

    def velocity_product_torques(self, q: ArrayLike, qd: ArrayLike) -> FloatArray:
        """Coriolis/centrifugal torques h(q, qd) (..., n) N·m."""
        return rigid_body.velocity_product_torques(self, q, qd)

    def friction_torques(self, qd: ArrayLike) -> FloatArray:
        """Joint friction torques F(qd) (..., n) N·m."""
        return rigid_body.friction_torques(self, qd)

    def forward_dynamics(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, *, gravity: bool = True,
                         motor_inertia: bool = True, friction: bool = True) -> FloatArray:
        """Joint accelerations (..., n) rad/s² under torques ``tau`` (..., n) N·m."""
        return rigid_body.forward_dynamics(self, q, qd, tau, gravity=gravity, motor_inertia=motor_inertia,
                                           friction=friction)

    def forward_kinematics(self, q: ArrayLike) -> Pose:
        """End-effector pose: position (..., 3) m and rotation (..., 3, 3) in the world."""
        return kinematics.forward_kinematics(self, q)

    def jacobian(self, q: ArrayLike) -> FloatArray:
        """World-aligned geometric Jacobian (..., 6, n): rows 0-2 linear (m/rad), 3-5 angular."""
        return kinematics.jacobian(self, q)

    def inverse_kinematics(self, position: ArrayLike, rotation: ArrayLike | None = None,
                           q0: ArrayLike | None = None) -> FloatArray:
        """Joint vector (n,) reaching ``position`` (3,) m [and ``rotation`` (3, 3)]; see
        :func:`motorcap.dynamics.kinematics.inverse_kinematics`."""
        return kinematics.inverse_kinematics(self, position, rotation, q0=q0)


def _robot_from_fields(fields: dict[str, object]) -> Robot:
    return Robot(**fields)  # type: ignore[arg-type]
