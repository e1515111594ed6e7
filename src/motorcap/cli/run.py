"""Run one ``motorcap`` command: parse, dispatch to its handler, and turn every failure into
one line on stderr with exit status 2 (never a traceback; ``MOTORCAP_DEBUG=1`` shows one)."""

from __future__ import annotations

import argparse
import atexit
import contextlib
import importlib
import os
import signal
import sys
import threading
import warnings
from collections.abc import Callable, Sequence
from typing import Any

from motorcap.cli.caches import clear_caches, from_numba_cache
from motorcap.cli.options import first_word, get_argument_parser, join_negative_values
from motorcap.cli.output import EXIT_USAGE, SAID, one_line, say
from motorcap.exceptions import MotorcapError, brief

Handler = Callable[[argparse.Namespace], None]


def handler(name: str) -> Handler:
    """The function ``module:function`` of :mod:`motorcap.cli.commands` (imported on demand, so
    that the parser and ``--help`` never load the numerical code)."""
    module, _, function = name.partition(":")
    func: Handler = getattr(importlib.import_module(f"motorcap.cli.commands.{module}"), function)
    return func


def start_early(args: argparse.Namespace) -> Any:
    """Start what a command's ``early`` default names (a function of :mod:`motorcap.cli.early`,
    called with ``args``) before the command's own code loads: the closed-loop commands start
    compiling the servo loop in a child process.  Returns what it returned (a process, or None)."""
    name = getattr(args, "early", None)
    if not name:
        return None
    return getattr(importlib.import_module("motorcap.cli.early"), name)(args)


def run_rebuilding_caches(func: Handler, args: argparse.Namespace) -> None:
    """Run the command; if numba's on-disk cache of a kernel is unreadable, clear that cache,
    say so, and run it once more (outputs are atomic, so nothing was half-written)."""
    try:
        func(args)
    except Exception as exc:
        if not from_numba_cache(exc):
            raise
        clear_caches()
        say(f"warning: a compiled-kernel cache file was unreadable ({type(exc).__name__}); the cache was cleared "
            "and the kernels rebuilt")
        func(args)


def interrupted_imports() -> bool:
    """Whether Ctrl-C arrived (:data:`motorcap.cli.INTERRUPTED`)."""
    return bool(importlib.import_module("motorcap.cli").INTERRUPTED)


def _say_warning(message: Warning | str, category: type[Warning], filename: str, lineno: int,
                 file: Any = None, line: str | None = None) -> None:
    say(f"warning: {' '.join(str(message).split())}")


class Terminated(KeyboardInterrupt):
    """SIGTERM, handled like Ctrl-C: what is half-written is removed on the way out."""


def _on_sigterm(signum: int, frame: object) -> None:
    raise Terminated()


def _unexpected(exc: Exception) -> int:
    """A bug: still one line, never a traceback."""
    if os.environ.get("MOTORCAP_DEBUG"):
        raise exc
    if from_numba_cache(exc):
        print(f"motorcap: error: a compiled-kernel cache file is unreadable ({type(exc).__name__}); run "
              "`motorcap cache clear` and try again", file=sys.stderr)
        return EXIT_USAGE
    text = brief(exc)
    print(f"motorcap: error: unexpected {type(exc).__name__}: {text} (a motorcap bug: please report it with "
          "the command; MOTORCAP_DEBUG=1 shows the traceback)", file=sys.stderr)
    return EXIT_USAGE


def _run(func: Handler, args: argparse.Namespace) -> int:
    """Run the handler; the exit status and the one line of each way it can fail."""
    try:
        run_rebuilding_caches(func, args)
        sys.stdout.flush()
        for line in dict.fromkeys(SAID):
            print(one_line(line), file=sys.stderr)
    except MotorcapError as exc:
        print(f"motorcap: error: {one_line(str(exc))}", file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:  # the reader went away (| head): not an error
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except OSError as exc:
        where = f" {exc.filename}" if exc.filename else ""
        print(one_line(f"motorcap: error: cannot write or read{where}: {exc.strerror or exc}"), file=sys.stderr)
        return EXIT_USAGE
    except MemoryError:
        print("motorcap: error: out of memory; make the work smaller (fewer points, samples or trials)",
              file=sys.stderr)
        return EXIT_USAGE
    except Terminated:
        print("motorcap: terminated; nothing half-written was left", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print("motorcap: interrupted; nothing half-written was left", file=sys.stderr)
        return 130
    except Exception as exc:
        if interrupted_imports():  # Ctrl-C inside a lazily imported compiled module's initialisation
            print("motorcap: interrupted; nothing half-written was left", file=sys.stderr)
            return 130
        return _unexpected(exc)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit status (0 on success, 2 for errors the user can fix,
    130/143 when interrupted by SIGINT/SIGTERM)."""
    try:
        words = join_negative_values(list(sys.argv[1:] if argv is None else argv))
        args = get_argument_parser(first_word(words)).parse_args(words)
    except SystemExit as exc:  # --help, --version, or a value the parser refused (one line said)
        return exc.code if isinstance(exc.code, int) else EXIT_USAGE
    SAID.clear()
    warnings.simplefilter("ignore", RuntimeWarning)  # inputs are validated; numpy's warnings are not one line
    warnings.showwarning = _say_warning
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _on_sigterm) if main_thread else None
    args.started = None
    try:
        try:
            args.started = start_early(args)
            func = handler(args.handler)
        except Terminated:
            print("motorcap: terminated; nothing half-written was left", file=sys.stderr)
            return 143
        except KeyboardInterrupt:  # while the command's modules load
            print("motorcap: interrupted; nothing half-written was left", file=sys.stderr)
            return 130
        except Exception as exc:  # importing the handler's code failed: a broken install, or Ctrl-C inside
            if interrupted_imports():  # a compiled module's initialisation (it then fails as ImportError)
                print("motorcap: interrupted; nothing half-written was left", file=sys.stderr)
                return 130
            return _unexpected(exc)
        return _run(func, args)
    finally:
        if args.started is not None:  # ended if the command failed before using it
            importlib.import_module("motorcap.trials.warmup").stop(args.started)
        if getattr(args, "aside", None) is not None:  # a study's early model budget
            args.aside.close()
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def console_main() -> None:
    """The ``motorcap`` command: :func:`main`, then the process ends at once, its output flushed
    and its exit handlers run but its modules not torn down one by one (a quarter of a second
    after a computation; every file was already written whole and closed)."""
    code = main()
    with contextlib.suppress(OSError, ValueError):  # a closed pipe: nothing left to flush
        sys.stdout.flush()
        sys.stderr.flush()
    atexit._run_exitfuncs()
    os._exit(code)


if __name__ == "__main__":  # pragma: no cover
    console_main()
