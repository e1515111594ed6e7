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
