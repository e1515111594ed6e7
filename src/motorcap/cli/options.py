"""The ``motorcap`` argument parser: shared option groups, and converters that parse every value.

A converter turns option text into the value a handler uses (``--kp=1,2`` into an array,
``--tmt=0.18:1:0.01`` into three floats, ``--direction=-y`` into a checked direction), so an
impossible value fails while the command line is parsed, in one line, with exit status 2.
What depends on the robot (the number of joints, a named configuration) is checked by the
handler once the robot is loaded (:mod:`motorcap.cli.common`).

Each command names its handler as ``module:function`` under :mod:`motorcap.cli.commands`;
:mod:`motorcap.cli.run` imports that module only when the command runs.
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any, NoReturn

from motorcap import __version__
from motorcap.cli.output import EXIT_USAGE, one_line
from motorcap.exceptions import InvalidParameterError

if TYPE_CHECKING:
    import numpy as np

EE_HELP = ("end-effector link (default: the end of the arm: the deepest link before any gripper or hand joint, "
           "preferring a tool frame or flange; `motorcap info ROBOT` lists the candidates)")
CONTROLLERS = ("pd-feedforward", "computed-torque")


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line and exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, one_line(f"{self.prog}: error: {message} (see {self.prog} --help)") + "\n")


def parse_floats(text: str, name: str, count: int | None = None) -> np.ndarray:
    """Comma-separated numbers (``-0.3,1.1``); finite only; optionally exactly ``count``."""
    import numpy as np  # here, so that building the parser (``--help``) never loads numpy

    try:
        values = np.array([float(x) for x in text.split(",")], dtype=np.float64)
    except ValueError:
        raise InvalidParameterError(name, text, "expected comma-separated numbers, e.g. --q=-0.3,1.1") from None
    if not np.all(np.isfinite(values)):
        raise InvalidParameterError(name, text, "values must be finite (no nan or inf)")
    if count is not None and values.size != count:
        raise InvalidParameterError(name, text, f"expected {count} comma-separated numbers, got {values.size}")
    return values


def _converter(name: str, parse: Any) -> Any:
    """An argparse ``type`` from ``parse(text)``: its InvalidParameterError becomes argparse's
    one-line error."""
    def convert(text: str) -> Any:
        try:
            return parse(text)
        except InvalidParameterError as exc:
            raise argparse.ArgumentTypeError(f"{text!r}: {exc.reason}") from None

    convert.__name__ = name.lstrip("-").replace("-", "_")
    return convert


def floats(name: str, count: int | None = None) -> Any:
    return _converter(name, lambda text: parse_floats(text, name, count))


def relative_error(name: str) -> Any:
    """One relative mass error (> -1)."""
    def parse(text: str) -> float:
        from motorcap.arrays import relative_errors

        return float(relative_errors(name, parse_floats(text, name, 1), 1)[0])
    return _converter(name, parse)


def relative_error_list(name: str) -> Any:
    """Comma-separated relative mass errors, each > -1."""
    def parse(text: str) -> list[float]:
        from motorcap.arrays import relative_errors

        values = [float(v) for v in parse_floats(text, name)]
        relative_errors(name, values, len(values))
        return values
    return _converter(name, parse)


def _direction(text: str) -> Any:
    """``x``, ``-y``... (kept as text) or three numbers; checked to be a direction."""
    from motorcap.geometry import unit_direction

    value: Any = parse_floats(text, "--direction", 3) if "," in text else text
    unit_direction(value)
    return value


def _tmt(text: str) -> tuple[float, float, float]:
    parts = text.split(":")
    try:
        start, stop, step = (float(p) for p in parts)
    except ValueError:
        raise InvalidParameterError("--tmt", text, "expected START:STOP:STEP in seconds, e.g. 0.18:1.00:0.01") \
            from None
    return start, stop, step


def _controllers(text: str) -> list[str]:
    kinds = text.split(",")
    for kind in kinds:
        if kind not in CONTROLLERS:
            raise InvalidParameterError("--controllers", kind, "must be pd-feedforward or computed-torque")
    return kinds


direction = _converter("--direction", _direction)
tmt_range = _converter("--tmt", _tmt)
controller_list = _converter("--controllers", _controllers)


def report_args(s: argparse.ArgumentParser) -> None:
    s.add_argument("--out", default="motorcap-report", metavar="DIR", help="report folder")
    s.add_argument("--quick", action="store_true", help="reduced grid (T_mt every 0.1 s) for smoke tests")
    s.add_argument("--force", action="store_true", help="replace an existing report folder")
    s.add_argument("--json", action="store_true", help="machine-readable summary on stdout")
    s.add_argument("--svg", action="store_true",
                   help="every figure as SVG too (vector, its text as text: for papers)")


def robot_args(s: argparse.ArgumentParser, q_help: str, task: bool, many: bool = False) -> None:
    """The robot, its target, end-effector, controller, gains and direction (and distances for a task)."""
    if many:
        s.add_argument("robots", nargs="+", metavar="ROBOT", help="built-in names or robot files")
    else:
        s.add_argument("robot", help="built-in name or a .urdf / DH .toml path")
    s.add_argument("--q", required=not task, default=None, metavar="Q",
                   help=f"{q_help}: a named configuration (e.g. qn) or radians, --q=-0.3,1.1,..."
                   + (" (default: the robot's qg, else a well-conditioned target chosen and named)" if task else ""))
    s.add_argument("--ee", metavar="LINK", help=EE_HELP)
    if not many:
        s.add_argument("--controller", choices=CONTROLLERS, default="pd-feedforward",
                       help="controller whose compliance K turns torque errors into joint errors")
    s.add_argument("--kp", type=floats("--kp"), metavar="KP", help="per-joint Kp, --kp=k1,...,kn (default: ωn=30 "
                   "rad/s rule)")
    s.add_argument("--kv", type=floats("--kv"), metavar="KV", help="per-joint Kv, --kv=k1,...,kn")
    s.add_argument("--direction", type=direction, default=None, metavar="U",
                   help="x, y, z, -x... or --direction=ux,uy,uz" + (" (default: x at qg, else chosen)" if task else ""))
    if task:
        s.add_argument("--distances-in", type=floats("--distances-in"), default=None, metavar="D",
                       help="distances S to G in inches, --distances-in=2,4,8,16 (default: those of 2, 4, 8, 16 "
                            "that fit)")
    s.add_argument("--json", action="store_true", help="machine-readable output (SI units in key names)")


def human_args(s: argparse.ArgumentParser) -> None:
    s.add_argument("--human", metavar="CSV", help="human data (default: the dataset)")
    s.add_argument("--dataset", metavar="NAME", help="a built-in dataset (default fitts1954-1oz)")


def chunk_args(s: argparse.ArgumentParser, size: int) -> None:
    s.add_argument("--chunk-size", type=int, default=size, help=f"work unit (default {size})")
    s.add_argument("--workers", type=int, default=None, metavar="N", help="run on a local Dask cluster of N workers")
    s.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run on an existing Dask cluster")
    s.add_argument("--out", required=True, metavar="DIR", help="output folder; rerun to resume an interrupted run")
    s.add_argument("--force", action="store_true", help="discard chunks of a different earlier run in DIR")


def _mass_error(s: argparse.ArgumentParser, help_text: str = "relative mass error (default -0.01)") -> None:
    s.add_argument("--mass-error", type=relative_error("--mass-error"), default=-0.01, metavar="DELTA", help=help_text)


def _mass_errors(s: argparse.ArgumentParser, help_text: str) -> None:
    s.add_argument("--mass-errors", type=relative_error_list("--mass-errors"), default=[-0.01, -0.006, -0.002],
                   metavar="DELTAS", help=help_text)


def _study_commands(sub: Any) -> None:
    s = sub.add_parser("reproduce", help="reproduce the paper's study on the PUMA 560 and write the report")
    report_args(s)
    s.set_defaults(handler="study:cmd_reproduce", early="study")
    s = sub.add_parser("study", help="run a study file (TOML) and write the same report")
    s.add_argument("file", metavar="FILE.toml", help="the study (schema: motorcap.study)")
    report_args(s)
    s.set_defaults(handler="study:cmd_study", early="study")


def _robot_commands(sub: Any) -> None:
    s = sub.add_parser("robots", help="list the built-in robots and the published arms installed")
    s.add_argument("--json", action="store_true", help="machine-readable output")
    s.set_defaults(handler="robots:cmd_robots")
    s = sub.add_parser("cache", help="show or clear the compiled-kernel cache")
    s.add_argument("action", choices=["info", "clear"], help="info: where it is and what it holds; clear: remove it")
    s.add_argument("--json", action="store_true", help="machine-readable output")
    s.set_defaults(handler="robots:cmd_cache")
    s = sub.add_parser("info", help="joints, limits, masses and end-effector positions of a robot")
    s.add_argument("robot", help="built-in name (see `motorcap robots`) or a .urdf / DH .toml path")
    s.add_argument("--ee", metavar="LINK", help=EE_HELP)
    s.add_argument("--json", action="store_true", help="machine-readable output (SI units in key names)")
    s.set_defaults(handler="robots:cmd_info")


def _trial_commands(sub: Any) -> None:
    s = sub.add_parser("pip", help="speed-accuracy constraint terms and pI_p at one configuration")
    robot_args(s, "target configuration", task=False)
    s.add_argument("--qdot0", type=floats("--qdot0"), required=True, metavar="V",
                   help="reference joint velocity (rad/s), --qdot0=v1,...,vn")
    _mass_error(s, "relative mass error of the actual robot (default -0.01 = -1 %%)")
    s.add_argument("--allow-singular", action="store_true", help="compute even at a singular configuration")
    s.set_defaults(handler="pip:cmd_pip")

    s = sub.add_parser("trials", help="run the reaching-task trials and write the trials table (CSV)")
    robot_args(s, "target configuration G", task=True)
    s.add_argument("--mode", choices=["quasi-static", "closed-loop"], default="quasi-static",
                   help="quasi-static (the paper's simulation) or closed-loop (time-domain servo simulation)")
    s.add_argument("--servo-rate", type=float, default=None, metavar="HZ",
                   help="closed-loop servo rate (Hz; default 1000, more when the gains need it, said when chosen)")
    s.add_argument("--substeps", type=int, default=None,
                   help="closed-loop RK4 steps per servo tick (default: what the joints' own damping needs, or, "
                        "past 16, an L-stable Rosenbrock method on every tick)")
    s.add_argument("--accel", type=float, default=None, metavar="A",
                   help="closed-loop path acceleration (1/s²; default: reach cruise exactly at S)")
    s.add_argument("--quantization", type=float, default=0.0, metavar="RAD", help="encoder resolution (rad)")
    s.add_argument("--noise", type=float, default=0.0, metavar="RAD", help="position noise std (rad)")
    s.add_argument("--seed", type=int, default=0, help="noise seed (same seed, same table)")
    _mass_errors(s, "relative mass errors, --mass-errors=-0.01,-0.006")
    speeds = s.add_mutually_exclusive_group()
    speeds.add_argument("--tmt", type=tmt_range, default=(0.18, 1.00, 0.01), metavar="START:STOP:STEP",
                        help="movement-time sweep in s (default 0.18:1.00:0.01)")
    speeds.add_argument("--fitts-speeds", nargs="?", const="fitts1954-1oz", metavar="DATASET",
                        help="the human speeds D/MT of a Fitts dataset (default fitts1954-1oz)")
    s.add_argument("--out", required=True, metavar="FILE.csv", help="where to write the trials table")
    s.set_defaults(handler="trials:cmd_trials", early="servo_loop")

    s = sub.add_parser("convert-log", help="joint logs of a real robot to measured trials (errors at G)")
    s.add_argument("log", metavar="LOG.csv", help="t_s, q_des_1..n, q_meas_1..n (rad), trial, distance_*, t_mt_s")
    s.add_argument("robot", help="built-in name or a .urdf / DH .toml path")
    s.add_argument("--q", required=True, metavar="Q", help="the target configuration G (name or radians)")
    s.add_argument("--ee", metavar="FRAME", help="end-effector frame")
    s.add_argument("--out", required=True, metavar="FILE.csv", help="where to write the measured trials table")
    s.add_argument("--json", action="store_true", help="machine-readable output")
    s.set_defaults(handler="trials:cmd_convert_log")

    s = sub.add_parser("fit", help="fit d = a + c rho^2 per group and axis; pI_p next to the analytic one")
    s.add_argument("file", metavar="FILE.csv", help="a trials table (motorcap trials, or measured)")
    s.add_argument("--linear-term", action="store_true", help="fit d = a + b rho + c rho^2")
    s.add_argument("--keep-saturated", action="store_true",
                   help="fit closed-loop trials that saturated their torques too (left out by default)")
    s.add_argument("--json", action="store_true", help="machine-readable output")
    s.set_defaults(handler="fit:cmd_fit")


def _human_commands(sub: Any) -> None:
    s = sub.add_parser("fitts", help="Fitts' law analysis of human data (three ID forms, Eq. 7)")
    s.add_argument("csv", nargs="?", metavar="CSV", help="per-condition or per-trial human data")
    s.add_argument("--dataset", metavar="NAME", help="a built-in dataset (fitts1954-1oz)")
    s.add_argument("--json", action="store_true", help="machine-readable output")
    s.set_defaults(handler="fitts:cmd_fitts")

    s = sub.add_parser("feasibility", help="can the robot reproduce the human's movements? (paper Fig. 9)")
    robot_args(s, "target configuration G", task=True)
    human_args(s)
    _mass_error(s)
    s.add_argument("--mode", choices=["quasi-static", "closed-loop"], default="quasi-static")
    s.set_defaults(handler="human:cmd_feasibility", early="servo_loop")

    s = sub.add_parser("budget", help="the model accuracy a task needs: the largest mass, friction, kinematic and "
                                      "gain error that keeps the robot within the width")
    robot_args(s, "target configuration G", task=True)
    human_args(s)
    s.add_argument("--width-in", type=floats("--width-in", 1), default=None, metavar="W",
                   help="one target width (in) for every distance of the task, with --tmt-s")
    s.add_argument("--tmt-s", type=floats("--tmt-s", 1), default=None, metavar="T", help="its movement time (s)")
    _mass_error(s, "the mass error the gain budget is taken at (default -0.01)")
    s.add_argument("--mass-sd", type=float, default=None, metavar="SD",
                   help="also the probability of feasibility with random per-link mass errors of this relative SD "
                        "(as motorcap sweep --mass-sd draws them)")
    s.add_argument("--csv", metavar="PATH", help="also write the whole table as CSV")
    s.set_defaults(handler="human:cmd_budget")

    s = sub.add_parser("compare", help="rank robots, controllers and mass errors by pI_p (paper Fig. 3)")
    robot_args(s, "target configuration G, for every robot", task=True, many=True)
    _mass_errors(s, "mass errors to compare")
    s.add_argument("--controllers", type=controller_list, default=["pd-feedforward"], metavar="KINDS",
                   help="comma-separated: pd-feedforward,computed-torque (each with --kp/--kv if given)")
    s.set_defaults(handler="human:cmd_compare")


def _chunked_commands(sub: Any) -> None:
    s = sub.add_parser("map", help="pI_p, intercept and feasibility margin over a grid of configurations/targets")
    robot_args(s, "base configuration (fixed joints, IK start, orientation, gains)", task=True)
    s.add_argument("--joints", metavar="GRID", help="joint grid, --joints=j2=0.5:2.0:41,j3=-3:-1.5:41 (rad)")
    s.add_argument("--cartesian", metavar="GRID", help="target grid, --cartesian=x=0.3:0.8:41,z=0.8:1.4:41 (m)")
    _mass_error(s)
    s.add_argument("--task", type=floats("--task", 3), metavar="D,W,MT",
                   help="task for the feasibility margin: D in, W in, MT s")
    s.add_argument("--csv", action="store_true", help="also write map.csv (one row per point; large)")
    chunk_args(s, 10_000)
    s.set_defaults(handler="chunked:cmd_map")

    s = sub.add_parser("place", help="where in the workspace to put a task (target and direction) for the best pI_p")
    robot_args(s, "base configuration (IK start, orientation, gains; default: the robot's own target)", task=True)
    s.add_argument("--task", type=floats("--task", 3), required=True, metavar="D,W,MT",
                   help="the task: distance D in, width W in, movement time MT s")
    s.add_argument("--region", metavar="BOX", help="x=START:STOP,y=...,z=... (m; AXIS=VALUE holds it; default: "
                   "a box around the robot's own target)")
    s.add_argument("--directions", metavar="DIRS", default="any", help="any (±x, ±y, ±z) or e.g. x,-z")
    s.add_argument("--top", type=int, default=3, metavar="K", help="placements to report (default 3)")
    s.add_argument("--count", type=int, default=7, metavar="N", help="coarse grid points per axis (default 7)")
    s.add_argument("--objective", choices=["pip", "margin"], default="pip",
                   help="pip: 1/|c| of the whole error (default); margin: W - |u.d| at the task's speed")
    _mass_error(s)
    s.add_argument("--workers", type=int, default=None, metavar="N", help="coarse grid on a local Dask cluster")
    s.add_argument("--scheduler", default=None, metavar="ADDRESS", help="coarse grid on an existing Dask cluster")
    s.add_argument("--out", required=True, metavar="DIR", help="output folder (figure, summary.json)")
    s.add_argument("--force", action="store_true", help="discard chunks of a different earlier run in DIR")
    s.set_defaults(handler="chunked:cmd_place")

    s = sub.add_parser("sweep", help="Monte-Carlo model errors: distribution of pI_p and feasibility probability")
    robot_args(s, "target configuration G", task=True)
    s.add_argument("--mass-sd", type=float, default=0.01, help="per-link relative mass/inertia error SD")
    s.add_argument("--friction-sd", type=float, default=0.0, help="relative friction error SD")
    s.add_argument("--dh-sd-m", type=float, default=0.0, help="DH length (d, a) error SD, m")
    s.add_argument("--dh-sd-rad", type=float, default=0.0, help="DH angle (alpha, theta) error SD, rad")
    s.add_argument("--samples", type=int, default=1000, help="Monte-Carlo samples")
    s.add_argument("--seed", type=int, default=0, help="seed (same seed, same results however run)")
    human_args(s)
    chunk_args(s, 2000)
    s.set_defaults(handler="sweep:cmd_sweep")


def _experiment_commands(sub: Any) -> None:
    e = sub.add_parser("experiment", help="the paper's experiment on your own arm: plan, ingest the log, identify")
    esub = e.add_subparsers(dest="experiment_command", required=True, parser_class=Parser)
    s = esub.add_parser("plan", help="every trial of the reaching task as trajectories the arm's controller runs")
    robot_args(s, "target configuration G", task=True)
    speeds = s.add_mutually_exclusive_group()
    speeds.add_argument("--fitts-speeds", nargs="?", const="fitts1954-1oz", default=None, metavar="DATASET",
                        help="the human speeds D/MT of a Fitts dataset; asked for, every condition must fit the "
                             "arm's limits (the default: those of fitts1954-1oz that fit)")
    speeds.add_argument("--tmt", type=tmt_range, default=None, metavar="START:STOP:STEP",
                        help="a movement-time sweep in s instead, e.g. 0.3:1.0:0.1")
    s.add_argument("--rate", type=float, default=500.0, metavar="HZ", help="sampling rate of the trajectories "
                   "(default 500 Hz)")
    s.add_argument("--servo-rate", type=float, default=None, metavar="HZ",
                   help="the arm's servo rate (Hz; default 1000, more when the gains need it): the predictions and "
                        "the identification simulate it")
    s.add_argument("--dwell", type=float, default=1.0, metavar="S", help="rest before and after each trial (s, "
                   "default 1)")
    s.add_argument("--home", metavar="Q", help="where the arm starts (a named configuration or radians; default: the "
                   "first trial's pre-motion position)")
    s.add_argument("--repeats", type=int, default=1, metavar="N", help="run each condition N times in a row")
    s.add_argument("--limit-margin", type=float, default=0.9, metavar="F",
                   help="fraction of each velocity, acceleration and torque limit a trial may use (default 0.9)")
    s.add_argument("--accel-limits", type=floats("--accel-limits"), metavar="A",
                   help="per-joint acceleration limits (rad/s²), --accel-limits=a1,...,an, when known")
    _mass_error(s, "mass error of the predictions written in the plan (default -0.01)")
    s.add_argument("--mode", choices=["quasi-static", "closed-loop"], default="quasi-static",
                   help="predictions: quasi-static, or closed-loop too (at the servo rate)")
    s.add_argument("--out", required=True, metavar="DIR", help="the plan folder")
    s.add_argument("--force", action="store_true", help="replace a plan folder motorcap wrote")
    s.set_defaults(handler="experiment:cmd_plan", early="servo_loop")

    s = esub.add_parser("ingest", help="a robot's log (rosbag2 or CSV) against its plan: measured errors at G")
    s.add_argument("log", metavar="LOG", help="rosbag2 (.mcap, .db3, or the bag folder) or a joint-log .csv")
    s.add_argument("--plan", required=True, metavar="DIR", help="the folder `motorcap experiment plan` wrote")
    s.add_argument("--out", required=True, metavar="FILE.csv", help="where to write the measured trials")
    s.add_argument("--topic", action="append", metavar="NAME",
                   help="the JointState and/or controller-state topic to read, when the bag has several (repeatable)")
    s.add_argument("--time-offset", type=float, default=None, metavar="S",
                   help="log clock minus plan clock (s), instead of the alignment motorcap finds")
    s.add_argument("--robot", metavar="ROBOT", help="the robot, if not where the plan says (name or file)")
    s.add_argument("--json", action="store_true", help="machine-readable summary")
    s.set_defaults(handler="experiment:cmd_ingest")

    s = esub.add_parser("identify", help="the model error (mass scale, friction constant) that explains the "
                                         "measured trials")
    s.add_argument("file", metavar="TRIALS.csv", help="the measured trials `motorcap experiment ingest` wrote")
    s.add_argument("--plan", required=True, metavar="DIR", help="the plan folder")
    s.add_argument("--per-link", action="store_true", help="fit each link's mass scale instead of one for all")
    s.add_argument("--friction", choices=["coulomb", "viscous", "constant", "none"], default="coulomb",
                   help="how the arm's friction beyond the model's is fitted: a Coulomb coefficient per moving joint "
                        "(default), and a viscous one too (viscous), a constant error per axis, or none (the model's "
                        "friction is right)")
    s.add_argument("--robot", metavar="ROBOT", help="the robot, if not where the plan says (name or file)")
    s.add_argument("--json", action="store_true", help="machine-readable output")
    s.set_defaults(handler="experiment:cmd_identify", early="servo_loop")


class _Unbuilt:
    """A command this command line does not run: whatever is asked of it, nothing is built."""

    def __getattr__(self, name: str) -> Any:
        return lambda *args, **kwargs: self


class _Only:
    """Subcommands where only ``name`` is built (options of the others cost a tenth of the start-up)."""

    def __init__(self, sub: Any, name: str) -> None:
        self.sub, self.name, self.found = sub, name, False

    def add_parser(self, name: str, **kwargs: Any) -> Any:
        if name != self.name:
            return _Unbuilt()
        self.found = True
        return self.sub.add_parser(name, **kwargs)


def get_argument_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The ``motorcap`` argument parser: every command, or with ``command`` (the command line's
    first word) only that one, when it is one (any other word gets the full parser, and its
    message naming the commands)."""
    p = Parser(prog="motorcap", description="Robot motor capability: Lin & Lee's pseudo index of performance.")
    p.add_argument("--version", action="version", version=f"motorcap {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser)
    only = None if command is None else _Only(sub, command)
    for commands in (_study_commands, _robot_commands, _trial_commands, _human_commands, _chunked_commands,
                     _experiment_commands):
        commands(sub if only is None else only)
    if only is not None and not only.found:
        return get_argument_parser()
    return p


def first_word(argv: list[str]) -> str | None:
    """The command a command line names (its first word, when it comes first), or None."""
    return argv[0] if argv and not argv[0].startswith("-") else None


def join_negative_values(argv: list[str]) -> list[str]:
    """``--q -0.1,0.2`` as ``--q=-0.1,0.2``: argparse takes a value starting with ``-`` for an option."""
    out: list[str] = []
    it = iter(argv)
    for tok in it:
        if tok.startswith("--") and "=" not in tok and tok != "--":
            out.append(tok)
            nxt = next(it, None)
            if nxt is None:
                break
            if len(nxt) > 1 and nxt[0] == "-" and (nxt[1].isdigit() or nxt[1] == "." or nxt[1:] in ("x", "y", "z")):
                out[-1] = f"{tok}={nxt}"
            else:
                out.append(nxt)
        else:
            out.append(tok)
    return out
