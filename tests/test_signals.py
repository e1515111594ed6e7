"""Interrupts at any moment, as a user sends them to the ``motorcap`` command: one line, exit
130 (Ctrl-C) or 143 (SIGTERM), nothing half-written, and within a second or two even while the
compiled servo loop runs."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.e2e, pytest.mark.slow]
ENV = {**os.environ, "CI": "1"}


def _start(args: list[str]) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, "-m", "motorcap.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=ENV)


@pytest.mark.parametrize("after_s", [0.3, 0.8, 1.2])
def test_ctrl_c_at_any_moment_is_one_line(after_s, tmp_path):
    """While the modules load, while the servo loop's warm-up starts, while the study runs."""
    out = tmp_path / "report"
    run = _start(["reproduce", "--quick", "--out", str(out)])
    time.sleep(after_s)
    run.send_signal(signal.SIGINT)
    _, err = run.communicate(timeout=60)
    if run.returncode == 0:
        pytest.skip("the run finished before the interrupt")
    assert run.returncode in (130, -signal.SIGINT), (run.returncode, err)  # -2: ended by the signal, as Python does
    assert err.strip().splitlines() == ["motorcap: interrupted; nothing half-written was left"], err
    assert not out.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".report")]


def test_sigterm_inside_the_compiled_loop_ends_the_run_within_two_seconds(tmp_path):
    out = tmp_path / "t.csv"
    # one compiled call of ten seconds or more: 24 trials (and their twins) of about 2 s at 400 kHz
    run = _start(["trials", "puma560", "--mode", "closed-loop", "--tmt", "0.9:1.0:0.1", "--servo-rate", "400000",
                  "--out", str(out)])
    time.sleep(4.0)
    assert run.poll() is None, run.communicate()[1]
    t0 = time.monotonic()
    run.send_signal(signal.SIGTERM)
    _, err = run.communicate(timeout=30)
    assert time.monotonic() - t0 < 2.0
    assert run.returncode == 143 and err.strip().splitlines()[-1] == "motorcap: terminated; nothing half-written " \
        "was left", err
    assert "Traceback" not in err and not out.exists() and not list(Path(tmp_path).glob(".t.csv*"))


def test_a_piece_still_running_after_an_interrupt_writes_into_live_arrays_only(tmp_path):
    """The servo loop's threads finish their piece after Ctrl-C (the command does not wait for
    them): the arrays their words point to must outlive the call.  In-process, memory freed by
    the interrupted call is allocated again at once and filled; a piece writing into freed
    memory overwrites it (or crashes the process), which the fill shows.  Failed 3 runs in 50
    before the pieces held their arrays (SIGSEGV; glibc's "free(): corrupted unsorted chunks")."""
    code = f"""
import os, signal, threading
import numpy as np
from motorcap.cli.run import main
from motorcap.dynamics import threads
threading.Timer(3.0, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
code = main(["trials", "puma560", "--mode", "closed-loop", "--tmt", "0.9:1.0:0.1", "--servo-rate", "400000",
             "--out", {str(tmp_path / "t.csv")!r}])
running = [t.name for t in threading.enumerate() if t.name.startswith("motorcap")]
fills = [np.full(int(s), 7.0) for s in np.geomspace(1, 2**18, 400)]  # memory the call freed, taken again
threads._pool().shutdown(wait=True)  # the pieces still running finish
print(code, all(bool((f == 7.0).all()) for f in fills), len(running) > 0)
"""
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=ENV, timeout=120)
    assert run.returncode == 0, (run.returncode, run.stderr)
    assert run.stdout.split() == ["130", "True", "True"], (run.stdout, run.stderr)
