"""The servo loop as motorcap's own machine code (motorcap.trials.servo_code): linked from the
kernel cache without numba, needing nothing but the C library at run time, and refusing words
that do not describe the experiment it was compiled for."""

from __future__ import annotations

import shutil
import subprocess
import sys
import warnings

import llvmlite.binding as llvm
import numpy as np
import pytest

from motorcap.control.controller import Controller
from motorcap.dynamics import kernel_cache
from motorcap.exceptions import MotorcapError
from motorcap.trials import _warmup_child, servo_code, servo_words
from motorcap.trials.closed_loop import simulate
from motorcap.trials.servo import ServoSettings


@pytest.fixture(scope="module")
def cached():
    """The servo loop's cache entry: its module (LLVM IR), with the loop built first if needed."""
    servo_code.servo_loop()
    found = kernel_cache.read_index(servo_code.key())
    assert found is not None and found[1]["symbol"] == servo_code.SYMBOL
    return found[0]


@pytest.fixture
def described(cached, monkeypatch):
    """A pendulum's closed-loop trial, run, and the words that described it to the loop (with
    what they were made of)."""
    seen = {}

    def describe(*args):
        seen["args"] = args
        seen["words"] = real(*args)
        return seen["words"]

    real = servo_words.describe
    monkeypatch.setattr(servo_words, "describe", describe)
    robot = _warmup_child.pendulum()
    one = np.ones(1)
    out = simulate(robot, robot, Controller("pd-feedforward", np.full(1, 100.0), np.full(1, 10.0)), np.zeros((1, 1)),
                   np.full((1, 1), 0.1), one, one, 0.002 * one, 0.003 * one, ServoSettings(rate_hz=1000.0, substeps=1))
    assert out["ticks"][0] == 3 and out["failed"][0] == 0  # the trial ran its 3 ticks of 1 ms
    return seen


def test_the_cached_loop_needs_nothing_of_numba_at_run_time(cached):
    module = llvm.parse_assembly(cached.read_text())
    needs = {f.name for f in module.functions if f.is_declaration and not f.name.startswith("llvm.")}
    assert needs <= {"malloc", "free", "tanh", "sqrt"}, needs
    assert not [g.name for g in module.global_variables if g.is_declaration]
    assert [f.name for f in module.functions if f.linkage == llvm.Linkage.external and not f.is_declaration] \
        == [cached.stem]  # one entry point; everything else internal to the module


def test_a_warm_closed_loop_never_imports_numba(cached, tmp_path):
    code = ("import sys; from motorcap.cli.run import main; "
            "code = main(['trials', 'puma560', '--mode', 'closed-loop', '--distances-in', '2', "
            f"'--tmt', '0.5:1.0:0.5', '--mass-errors=-0.01', '--out', {str(tmp_path / 'cl.csv')!r}]); "
            "print(code, 'numba' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip().splitlines()[-1] == "0 False"
    assert (tmp_path / "cl.csv").read_text().count("\n") == 3  # the header and the two speeds


def test_words_that_do_not_describe_the_experiment_are_refused(described):
    loop, words = servo_code.servo_loop(), described["words"]
    loop(words, 0, 1)  # the words as written run
    dropped = np.concatenate([words[:-2], []]).astype(np.int64)  # the last number left out
    dropped[0] = dropped.size
    with pytest.raises(MotorcapError, match="refused its experiment"):
        loop(dropped, 0, 1)
    for at in (1, 7, words.size - 2):  # a code changed: the lane count's, the first array's, the last number's
        wrong = words.copy()
        wrong[at] += 1
        with pytest.raises(MotorcapError, match="refused its experiment"):
            loop(wrong, 0, 1)


def test_an_array_of_another_type_or_layout_is_refused(described):
    lanes, aba, rnea, plant, model, servo, trials, results = described["args"]
    as_floats = results._replace(saturated=results.saturated.astype(np.float64))  # int64 expected
    words = servo_words.describe(lanes, aba, rnea, plant, model, servo, trials, as_floats)
    with pytest.raises(MotorcapError, match="refused its experiment"):
        servo_code.servo_loop()(words, 0, 1)
    strided = np.zeros((2, 2 * trials.q_pre.shape[1]))[:, ::2]
    with pytest.raises(MotorcapError, match="C-contiguous float64 or int64"):
        servo_words.describe(lanes, aba, rnea, plant, model, servo, trials._replace(q_pre=strided), results)
    with pytest.raises(MotorcapError, match="C-contiguous float64 or int64"):
        servo_words.describe(lanes, aba, rnea, plant, model, servo, trials._replace(rho=trials.rho.astype(np.float32)),
                            results)


@pytest.mark.parametrize("damage", ["object", "index"])
def test_a_damaged_cache_entry_is_not_linked(cached, tmp_path, monkeypatch, damage):
    """A copy of the entry in a cache of its own links; with its object code corrupted it is not
    linked (a warning; the caller then builds the loop again), nor with its index naming no module."""
    folder = tmp_path / "c" / "kernels"
    folder.mkdir(parents=True, mode=0o700)
    (tmp_path / "c").chmod(0o700)
    for f in cached.parent.glob(f"{cached.stem}.*"):
        shutil.copy(f, folder / f.name)
    index = f"index_{servo_code.key()}.json"
    shutil.copy(cached.parent / index, folder / index)
    monkeypatch.setenv("MOTORCAP_CACHE", str(tmp_path / "c"))
    monkeypatch.setattr(servo_code, "_LOADED", [])
    assert servo_code.cached_servo_loop() is not None
    monkeypatch.setattr(servo_code, "_LOADED", [])
    if damage == "object":
        obj = next(folder.glob(f"{cached.stem}.*.o"))
        data = bytearray(obj.read_bytes())
        data[-100] ^= 0xFF
        obj.write_bytes(bytes(data))
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            assert servo_code.cached_servo_loop() is None
        assert any(issubclass(w.category, kernel_cache.CacheWarning) for w in caught)
    else:
        (folder / index).write_text('{"module": "lanes_0123456789abcdef0123.ll", "symbol": "motorcap_servo"}')
        assert servo_code.cached_servo_loop() is None
