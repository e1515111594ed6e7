"""What the command line prints: JSON, what motorcap chose, progress bars."""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import sys
from collections.abc import Callable, Iterator
from typing import Any

EXIT_USAGE = 2
SAID: list[str] = []  # lines for stderr once the command has succeeded


def finite_json(obj: Any) -> Any:
    """JSON-ready copy: numpy to lists, non-finite floats to None."""
    np = sys.modules.get("numpy")  # numpy's values exist only once it is loaded
    if isinstance(obj, dict):
        return {str(k): finite_json(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [finite_json(v) for v in obj]
    if np is not None and isinstance(obj, np.ndarray):
        return finite_json(obj.tolist())
    if np is not None and isinstance(obj, np.generic):
        return finite_json(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def json_text(obj: Any) -> str:
    return json.dumps(finite_json(obj), indent=2, allow_nan=False)


def print_json(obj: Any) -> None:
    print(json_text(obj))


def one_line(text: str) -> str:
    """``text`` with control characters (a newline in a link name or a path) escaped, so that a
    message that quotes user text stays one line."""
    return re.sub(r"[\x00-\x1f\x7f]", lambda m: f"\\x{ord(m.group()):02x}", text)


def say(text: str) -> None:
    """Tell the user what motorcap chose: a line on stderr once the command succeeds (stdout
    stays results only; a failing command prints its one error line and nothing else)."""
    SAID.append(f"motorcap: {text}")


def announce(text: str) -> None:
    """Tell the user now, before long work starts (how long it will take, and why): one line on
    stderr at once, not with the lines :func:`say` keeps for the end (above a progress bar, if
    one is drawn: tqdm clears and redraws it)."""
    line = one_line(f"motorcap: {text}")
    tqdm = sys.modules.get("tqdm")
    if tqdm is not None:
        tqdm.tqdm.write(line, file=sys.stderr)
        sys.stderr.flush()
    else:
        print(line, file=sys.stderr, flush=True)


def quiet() -> bool:
    """No progress bars: stderr is not a terminal, or this is CI."""
    return not sys.stderr.isatty() or bool(os.environ.get("CI"))


class _Quiet:
    """A progress bar that shows nothing (stderr is not a terminal)."""

    total = 0

    def set_postfix_str(self, text: str) -> None:
        pass

    def update(self, n: int = 1) -> None:
        pass


@contextlib.contextmanager
def steps_bar(desc: str, total: int) -> Iterator[Any]:
    """tqdm's bar of ``total`` named steps on a terminal (``set_postfix_str``, ``update``, a
    ``total`` that may be set), a silent stand-in in CI and pipes (tqdm, 0.04 s, not loaded)."""
    if quiet():
        yield _Quiet()
        return
    from tqdm import tqdm

    with tqdm(total=total, desc=desc, unit="step", file=sys.stderr) as bar:
        yield bar


@contextlib.contextmanager
def progress_bar(desc: str, unit: str) -> Iterator[Callable[[int, int], None]]:
    """A ``progress(done, total)`` callback drawing a bar on a terminal (quiet in CI and pipes,
    where tqdm, 0.04 s to import, is not loaded)."""
    if quiet():
        yield lambda done, total: None
        return
    from tqdm import tqdm

    with tqdm(desc=desc, unit=unit, file=sys.stderr) as bar:
        def progress(done: int, total: int) -> None:
            bar.total = total
            bar.n = done
            bar.refresh()

        yield progress
