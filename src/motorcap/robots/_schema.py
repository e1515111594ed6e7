"""Reading TOML tables strictly: every key known, typed, with its unit in its name.

Errors name the file and the offending key (``joints[2].mass_kg``) and say what
is valid.  Nothing here builds a robot; the loaders do.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, NoReturn

from motorcap._io import input_problem
from motorcap.exceptions import MotorcapError, RobotFileError

_MAX_BYTES = 16 * 1024 * 1024


def read_toml(path: Path, error: type[MotorcapError] = RobotFileError) -> dict[str, Any]:
    """Parse a TOML file, turning every failure into ``error`` (a :class:`RobotFileError`)."""
    try:
        return _read_toml(path)
    except RobotFileError as exc:
        if error is RobotFileError:
            raise
        raise error(path, exc.reason) from None  # type: ignore[call-arg]


def _read_toml(path: Path) -> dict[str, Any]:
    problem = input_problem(path, _MAX_BYTES)
    if problem:
        raise RobotFileError(path, problem)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise RobotFileError(path, "not UTF-8 text") from None
    except OSError as exc:
        raise RobotFileError(path, f"cannot read: {exc.strerror}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise RobotFileError(path, f"invalid TOML: {exc}") from None


def _finite_float(value: int | float) -> float | None:
    """``value`` as a float, or None when it does not fit one (an integer of 400 digits)."""
    try:
        return float(value)
    except OverflowError:
        return None


def _short(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


class Fields:
    """Typed access to one TOML table; :meth:`done` rejects keys nobody asked for."""

    def __init__(self, path: Path, where: str, table: object, error: type[MotorcapError] = RobotFileError) -> None:
        self.path = path
        self.where = where
        self.error = error
        if not isinstance(table, Mapping):
            self.fail(where, f"must be a table, got {type(table).__name__}")
        self.table: Mapping[str, Any] = table  # type: ignore[assignment]
        self.used: set[str] = set()

    def fail(self, key: str, reason: str) -> NoReturn:
        raise self.error(self.path, f"{key}: {reason}")  # type: ignore[call-arg]

    def key(self, name: str) -> str:
        return f"{self.where}.{name}" if self.where else name

    def has(self, name: str) -> bool:
        return name in self.table

    def raw(self, name: str, default: Any = None) -> Any:
        self.used.add(name)
        return self.table.get(name, default)

    def string(self, name: str, default: str | None = None) -> str:
        value = self.raw(name, default)
        if not isinstance(value, str):
            self.fail(self.key(name), "must be a string" if name in self.table else "is required")
        return str(value)

    def number(self, name: str, default: float | None = None, *, minimum: float | None = None,
               positive: bool = False) -> float:
        value = self.raw(name, default)
        if value is None:
            self.fail(self.key(name), "is required")
        if isinstance(value, bool) or not isinstance(value, int | float):
            self.fail(self.key(name), f"must be a number, got {_short(value)}")
        x = _finite_float(value)
        if x is None or not math.isfinite(x):
            self.fail(self.key(name), f"must be finite, got {_short(value)}")
        if minimum is not None and x < minimum:
            self.fail(self.key(name), f"must be >= {minimum:g}, got {x:g}")
        if positive and x <= 0:
            self.fail(self.key(name), f"must be > 0, got {x:g}")
        return x

    def vector(self, name: str, length: int, default: Iterable[float] | None = None) -> list[float]:
        value = self.raw(name, None if default is None else list(default))
        if value is None:
            self.fail(self.key(name), "is required")
        if not isinstance(value, list) or (length >= 0 and len(value) != length) or (length < 0 and not value):
            what = f"{length} numbers" if length >= 0 else "numbers (at least one)"
            self.fail(self.key(name), f"must be a list of {what}, got {value!r}")
        out = []
        for v in value:
            x = None if isinstance(v, bool) or not isinstance(v, int | float) else _finite_float(v)
            if x is None or not math.isfinite(x):
                self.fail(self.key(name), f"must hold finite numbers only, got {_short(value)}")
            out.append(x)
        return out

    def one_of(self, *names: str) -> str | None:
        """The single key among ``names`` that is present (None if none); two present is an error."""
        self.used.update(names)
        present = [n for n in names if n in self.table]
        if len(present) > 1:
            self.fail(self.key(present[0]), f"give only one of {', '.join(names)}")
        return present[0] if present else None

    def done(self) -> None:
        unknown = sorted(set(self.table) - self.used)
        if unknown:
            self.fail(self.key(unknown[0]), f"unknown key; valid keys here: {', '.join(sorted(self.used))}")
