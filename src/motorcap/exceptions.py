"""motorcap's exceptions: one root, specific subclasses carrying the failing values.

Every message says what was wrong and what would be valid; the CLI prints it as
one line and exits with status 2.  (A *model error* in motorcap's vocabulary is a
physical discrepancy between a robot and its model; these are *exceptions*.)
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path


class MotorcapError(Exception):
    """Root of every exception motorcap raises on purpose.  It pickles whole (its message and
    the values it carries), so that one raised in a worker process or on a Dask worker reaches
    the command as itself: a subclass's ``__init__`` takes other arguments than its message."""

    def __reduce__(self) -> tuple[object, ...]:
        return (_rebuilt, (type(self), self.args, dict(self.__dict__)))


def _rebuilt(cls: type[MotorcapError], args: tuple[object, ...], state: dict[str, object]) -> MotorcapError:
    """A pickled :class:`MotorcapError` as it was, without calling its ``__init__`` again."""
    error = cls.__new__(cls, *args)
    error.args = args
    error.__dict__.update(state)
    return error


class InvalidParameterError(MotorcapError, ValueError):
    """A parameter has an impossible value (NaN, out of range, wrong shape...)."""

    def __init__(self, name: str, value: object, reason: str) -> None:
        self.name = name
        self.value = value
        self.reason = reason
        super().__init__(f"{name} = {_short(value)}: {reason}")


class _PathError(MotorcapError):
    """Something wrong with a file or folder: ``path`` and ``reason``, said as ``PREFIX path: reason``."""

    prefix = ""

    def __init__(self, path: str | Path, reason: str) -> None:
        self.path = str(path)
        self.reason = reason
        super().__init__(f"{self.prefix}{self.path}: {reason}")


class RobotFileError(_PathError):
    """A robot description file (URDF, DH TOML, sidecar) is missing or malformed."""


class LogFileError(_PathError):
    """A robot's log (rosbag2, joint-log CSV) is unreadable, truncated or does not fit the plan."""


class StudyFileError(_PathError):
    """A study file (TOML) has an unknown key, a wrong type or an impossible value."""


class OutputExistsError(MotorcapError):
    """An output directory exists and would be mixed with old results."""

    def __init__(self, path: str | Path) -> None:
        self.path = str(path)
        super().__init__(f"output directory {self.path} already exists; choose another --out or pass --force "
                         "to replace it")


class OutputPathError(_PathError):
    """An output path cannot be written safely (not a regular file, a symlink, in use...)."""

    prefix = "--out "


class ResourceLimitError(MotorcapError):
    """The work asked for is too large to start (memory or time), with its estimated size."""

    def __init__(self, what: str, size: str, limit: str, fix: str) -> None:
        self.what = what
        super().__init__(f"{what} is too large: {size} (limit {limit}); {fix}")


class UnknownNameError(MotorcapError, KeyError):
    """A name (built-in robot, configuration, frame, dataset) is not known."""

    def __init__(self, kind: str, name: str, valid: Sequence[str]) -> None:
        self.kind = kind
        self.name = name
        self.valid = tuple(valid)
        listing = ", ".join(self.valid) if self.valid else "(none)"
        super().__init__(f"unknown {kind} {name!r}; valid: {listing}")

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


class UnreachableTargetError(MotorcapError):
    """Inverse kinematics could not reach a target within tolerance."""

    def __init__(self, target: object, residual_m: float, residual_rad: float, reason: str,
                 what: str = "target") -> None:
        self.target = target
        self.residual_m = residual_m
        self.residual_rad = residual_rad
        best = (f" (best residual {residual_m:.3g} m, {residual_rad:.3g} rad)"
                if residual_m == residual_m else "")  # NaN: no inverse kinematics was run
        super().__init__(f"{what} {_short(target)} m unreachable: {reason}{best}")


class SingularConfigurationError(MotorcapError):
    """A configuration is (numerically) singular for what was asked."""

    def __init__(self, q: object, condition_number: float, limit: float, hint: str = "") -> None:
        self.q = q
        self.condition_number = condition_number
        self.limit = limit
        msg = (
            f"configuration {_short(q)} is singular: position Jacobian condition number "
            f"{condition_number:.3g} exceeds {limit:.3g}"
        )
        super().__init__(msg + (f"; {hint}" if hint else "; choose another configuration or pass --allow-singular"))


class TableError(MotorcapError):
    """A trials or human-data table is malformed (missing columns, NaN, mixed units...)."""

    def __init__(self, source: str, reason: str) -> None:
        self.source = source
        self.reason = reason
        super().__init__(f"{source}: {reason}")


def brief(exc: BaseException, limit: int = 300) -> str:
    """Another library's exception as one line of at most ``limit`` characters (its type when it
    says nothing), for a message that quotes it."""
    text = " ".join(str(exc).split())
    return (text[:limit] + "...") if len(text) > limit else (text or type(exc).__name__)


def _short(value: object) -> str:
    """A compact, one-line rendering of a value for messages."""
    np = sys.modules.get("numpy")  # a value can be numpy's only once numpy is loaded (``--help`` never loads it)
    if np is not None and isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float):
        return f"{value:.6g}"
    if np is not None:
        if isinstance(value, list | tuple) and all(isinstance(v, int | float | np.generic) for v in value):
            value = np.asarray(value, dtype=float)
        if isinstance(value, np.ndarray) and value.ndim == 1 and value.size <= 12 and value.dtype.kind in "fiu":
            return "[" + ", ".join(f"{float(v):.6g}" for v in value) + "]"
        if isinstance(value, np.ndarray):
            return str(np.array2string(value, precision=4, separator=",", threshold=12)).replace("\n", "")
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."
