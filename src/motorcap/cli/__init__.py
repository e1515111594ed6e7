"""The ``motorcap`` command line.

:mod:`.options` builds the parser (shared option groups whose converters parse every value);
:mod:`.run` runs a command and turns every failure into one line and exit status 2; each
command's handler lives in :mod:`.commands`, imported only when that command runs, so
``motorcap --help`` never loads the numerical code.
"""

import signal
import sys
import threading
from types import TracebackType


def _one_line_interrupt(kind: type[BaseException], exc: BaseException, tb: TracebackType | None) -> None:
    """Ctrl-C before :func:`~motorcap.cli.run.main` takes over (while the command's modules load):
    one line, not a traceback; Python then ends the process as interrupted (status 130)."""
    if issubclass(kind, KeyboardInterrupt):
        sys.stderr.write("motorcap: interrupted; nothing half-written was left\n")
        return
    sys.__excepthook__(kind, exc, tb)


sys.excepthook = _one_line_interrupt  # set before anything heavy is imported
INTERRUPTED: list[int] = []  # the signals received (an import interrupted by one may fail as ImportError)


def _remember(signum: int, frame: object) -> None:
    INTERRUPTED.append(signum)
    raise KeyboardInterrupt


if threading.current_thread() is threading.main_thread():
    signal.signal(signal.SIGINT, _remember)

from motorcap.cli.run import console_main, main  # noqa: E402

__all__ = ["console_main", "main"]
