"""The ``motorcap`` command line: argument parsing and dispatch only.

Every failure the user can fix prints one line on stderr and exits with status 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Sequence
from typing import Any, NoReturn

import numpy as np

from motorcap.exceptions import InvalidParameterError, MotorcapError

EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line and exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def parse_floats(text: str, name: str, count: int | None = None) -> np.ndarray:
    """Comma-separated numbers (``-0.3,1.1``); finite only; optionally exactly ``count``."""
    try:
        values = np.array([float(x) for x in text.split(",")], dtype=np.float64)
    except ValueError:
        raise InvalidParameterError(name, text, "expected comma-separated numbers, e.g. --q=-0.3,1.1") from None
    if not np.all(np.isfinite(values)):
        raise InvalidParameterError(name, text, "values must be finite (no nan or inf)")
    if count is not None and values.size != count:
        raise InvalidParameterError(name, text, f"expected {count} comma-separated numbers, got {values.size}")
    return values


def _finite_json(obj: Any) -> Any:
    """JSON-ready copy: numpy to lists, non-finite floats to None."""
    if isinstance(obj, dict):
        return {str(k): _finite_json(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite_json(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _finite_json(obj.tolist())
    if isinstance(obj, np.generic):
        return _finite_json(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def print_json(obj: Any) -> None:
    print(json.dumps(_finite_json(obj), indent=2, allow_nan=False))


# --- commands ----------------------------------------------------------------------------------
def cmd_robots(args: argparse.Namespace) -> None:
    from motorcap.robots import builtin_robots

    names = builtin_robots()
    if args.json:
        print_json({"robots": [{"name": k, "description": v} for k, v in names.items()]})
    else:
        for k, v in names.items():
            print(f"{k:12s} {v}")


def cmd_info(args: argparse.Namespace) -> None:
    from motorcap.report.info import format_info, robot_info
    from motorcap.robots import load_robot

    robot = load_robot(args.robot, end_effector=args.ee)
    info = robot_info(robot)
    if args.json:
        print_json(info)
    else:
        print(format_info(info))


def get_argument_parser() -> argparse.ArgumentParser:
    """The full ``motorcap`` argument parser."""
    from motorcap import __version__

    p = _Parser(prog="motorcap", description="Robot motor capability: Lin & Lee's pseudo index of performance.")
    p.add_argument("--version", action="version", version=f"motorcap {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    s = sub.add_parser("robots", help="list the built-in robots")
    s.add_argument("--json", action="store_true", help="machine-readable output")
    s.set_defaults(func=cmd_robots)

    s = sub.add_parser("info", help="joints, limits, masses and end-effector positions of a robot")
    s.add_argument("robot", help="built-in name (see `motorcap robots`) or a .urdf / DH .toml path")
    s.add_argument("--ee", metavar="FRAME", help="end-effector frame name (default: last frame of the chain)")
    s.add_argument("--json", action="store_true", help="machine-readable output (SI units in key names)")
    s.set_defaults(func=cmd_info)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit status (0 on success, 2 for errors the user can fix)."""
    parser = get_argument_parser()
    args = parser.parse_args(argv)
    func: Callable[[argparse.Namespace], None] = args.func
    try:
        func(args)
    except MotorcapError as exc:
        print(f"motorcap: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as exc:
        where = f" {exc.filename}" if exc.filename else ""
        print(f"motorcap: error: cannot write or read{where}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("motorcap: interrupted; nothing half-written was left", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
