"""The compiled-kernel cache: private folders only, version recorded, corrupt entries rebuilt,
`motorcap cache info|clear`."""

from __future__ import annotations

import json
import os
import warnings

import numpy as np
import pytest

from motorcap.cli import caches, main, output
from motorcap.cli import run as cli_run
from motorcap.dynamics import kernel_cache, lanes
from motorcap.dynamics.emit import FRICTION, VERSION

# Pinocchio's rnea of the PUMA 560 (tests.conftest.pin_puma) at q = qd = qdd = 0.3 rad (/s, /s²)
TAU_AT_03 = [0.7478412386335758, 31.707015992044347, -4.381592137657323, 0.05942523944729535,
             0.031091848322207412, 0.05824734477356941]


def _rnea(kernel, q):
    """The Newton-Euler kernel without friction (what Pinocchio's rnea computes) at q = qd = qdd."""
    return lanes.evaluate(kernel, [q, q, q], kernel.zeroed(*FRICTION))


@pytest.fixture
def fresh(tmp_path, monkeypatch):
    monkeypatch.setenv("MOTORCAP_CACHE", str(tmp_path / "c"))
    lanes.forget_kernels()
    yield tmp_path / "c" / "kernels"
    lanes.forget_kernels()


def test_cache_records_the_version_and_is_private(fresh, puma):
    k = lanes.lane_kernel(puma.chain, "rnea")
    assert k.source.parent == fresh
    assert k.source.read_text().splitlines()[0] == f"; motorcap {VERSION}"
    assert (os.stat(fresh).st_mode & 0o077) == 0  # created 700
    assert kernel_cache.unsafe_folder(fresh) is None


@pytest.mark.parametrize("how", ["world-writable", "another user"])
def test_an_unsafe_cache_folder_is_never_imported_from(tmp_path, monkeypatch, puma, how):
    folder = tmp_path / "shared" / "kernels"
    folder.mkdir(parents=True)
    if how == "world-writable":
        os.chmod(folder, 0o777)
    else:
        if os.getuid() != 0:
            pytest.skip("changing a folder's owner needs root")
        os.chown(folder, 12345, 12345)
    monkeypatch.setenv("MOTORCAP_CACHE", str(tmp_path / "shared"))
    lanes.forget_kernels()
    why = kernel_cache.unsafe_folder(folder)
    assert "writable by others" in why or "another user" in why
    k = lanes.lane_kernel(puma.chain, "rnea")
    assert k.source.parent != folder and not list(folder.glob("lanes_*"))
    q = np.full((1, 6), 0.3)
    np.testing.assert_allclose(_rnea(k, q), [TAU_AT_03], rtol=1e-12)
    lanes.forget_kernels()


@pytest.mark.parametrize("damage", ["garbage", "truncated", "flipped"])
def test_a_corrupt_compiled_entry_is_rebuilt_with_a_warning(fresh, puma, damage):
    k = lanes.lane_kernel(puma.chain, "rnea")
    objects = list(fresh.glob(f"{k.source.stem}.*.o"))
    assert len(objects) == 1
    data = objects[0].read_bytes()
    broken = {"garbage": b"garbage", "truncated": data[: len(data) // 2],
              "flipped": data[:-100] + bytes([data[-100] ^ 1]) + data[-99:]}[damage]
    objects[0].write_bytes(broken)
    lanes.forget_kernels()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        k2 = lanes.lane_kernel(puma.chain, "rnea")
    assert any(issubclass(w.category, kernel_cache.CacheWarning) and "checksum" in str(w.message) for w in caught)
    assert objects[0].read_bytes() == data  # rebuilt: the same code
    q = np.ones((2, 6)) * 0.3
    np.testing.assert_allclose(_rnea(k2, q), [TAU_AT_03] * 2, rtol=1e-12)
    assert k2.source == k.source


def test_a_cache_that_cannot_take_the_object_code_still_runs(fresh, puma, monkeypatch):
    k = lanes.lane_kernel(puma.chain, "rnea")
    for f in fresh.glob("*.o"):
        f.unlink()

    def refuse(path, data):
        raise PermissionError(13, "Permission denied", str(path))

    monkeypatch.setattr(kernel_cache, "atomic_write_bytes", refuse)
    lanes.forget_kernels()
    k2 = lanes.lane_kernel(puma.chain, "rnea")
    q = np.full((1, 6), 0.3)
    np.testing.assert_allclose(_rnea(k2, q), [TAU_AT_03], rtol=1e-12)
    assert k2.source == k.source and not list(fresh.glob("*.o"))


def test_cache_info_and_clear(fresh, puma, capsys):
    lanes.lane_kernel(puma.chain, "rnea")
    assert main(["cache", "info", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["modules"] >= 1 and info["safe"] is True and VERSION in info["versions"]
    with pytest.MonkeyPatch.context() as mp:  # do not drop the package's own compiled kernels here
        mp.setattr(caches, "package_numba_caches", lambda: [])
        assert main(["cache", "clear", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["removed_modules"] >= 1
    assert not list(fresh.glob("lanes_*")) and not list(fresh.glob("index_*"))


class _NoTracing(dict):
    def __getitem__(self, name):
        raise AssertionError(f"the {name} kernel was traced again")


def test_a_warm_start_links_the_cached_kernel_without_tracing(fresh, puma, monkeypatch):
    k = lanes.lane_kernel(puma.chain, "rnea")
    assert len(list(fresh.glob("index_*.json"))) == 1
    lanes.forget_kernels()
    monkeypatch.setattr(lanes, "TRACERS", _NoTracing())
    k2 = lanes.lane_kernel(puma.chain, "rnea")
    assert k2.source == k.source and k2.slots == k.slots and k2.outputs == k.outputs
    np.testing.assert_array_equal(k2.params, k.params)
    np.testing.assert_allclose(_rnea(k2, np.full((3, 6), 0.3)), [TAU_AT_03] * 3, rtol=1e-12)


@pytest.mark.parametrize("damage", ["garbage", "a list", "module outside", "module missing", "unknown slot",
                                    "slot out of range", "no outputs", "a fifo"])
def test_an_index_entry_that_does_not_fit_is_traced_again_and_rewritten(fresh, puma, damage):
    k = lanes.lane_kernel(puma.chain, "rnea")
    index = next(fresh.glob("index_*.json"))
    good = json.loads(index.read_text())
    bad = {"garbage": "{not json", "a list": "[1, 2]",
           "module outside": json.dumps({**good, "module": "../lanes_0123456789abcdef0123.ll"}),
           "module missing": json.dumps({**good, "module": "lanes_0123456789abcdef0123.ll"}),
           "unknown slot": json.dumps({**good, "slots": [["nonsense", [0]], *good["slots"][1:]]}),
           "slot out of range": json.dumps({**good, "slots": [["m", [99]], *good["slots"][1:]]}),
           "no outputs": json.dumps({**good, "outputs": 0}), "a fifo": None}[damage]
    index.unlink()
    if bad is None:
        os.mkfifo(index)
    else:
        index.write_text(bad)
    lanes.forget_kernels()
    traced = []
    real = lanes.TRACERS["rnea"]
    with pytest.MonkeyPatch.context() as mp:
        mp.setitem(lanes.TRACERS, "rnea", lambda *a: traced.append(1) or real(*a))
        k2 = lanes.lane_kernel(puma.chain, "rnea")
    assert traced == [1] and k2.source == k.source
    np.testing.assert_allclose(_rnea(k2, np.full((1, 6), 0.3)), [TAU_AT_03], rtol=1e-12)
    assert json.loads(index.read_text()) == good  # rewritten whole


def test_an_index_written_by_other_kernel_code_is_not_used(fresh, puma, monkeypatch):
    """A change to the code generator (a new motorcap, or a developer's edit) is never served
    the kernels indexed by the old one."""
    lanes.lane_kernel(puma.chain, "rnea")
    lanes.forget_kernels()
    monkeypatch.setattr(lanes, "_generator", lambda: "another generator")
    monkeypatch.setattr(lanes, "TRACERS", _NoTracing())
    with pytest.raises(AssertionError, match="traced again"):
        lanes.lane_kernel(puma.chain, "rnea")


def test_stale_numba_modules_of_an_earlier_motorcap_are_listed_and_cleared(fresh, puma, capsys):
    lanes.lane_kernel(puma.chain, "rnea")
    (fresh / "lanes_0123456789abcdef0123.py").write_text("# motorcap 0.1.0\n")
    (fresh / "__pycache__").mkdir()
    (fresh / "__pycache__" / "lanes_0123456789abcdef0123.rnea-9.py311.nbi").write_bytes(b"x")
    assert main(["cache", "info"]) == 0
    assert "1 of them stale" in capsys.readouterr().out
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(caches, "package_numba_caches", lambda: [])
        assert main(["cache", "clear", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["removed_modules"] == 2
    assert not list(fresh.glob("lanes_*")) and not list(fresh.glob("__pycache__/*"))


def test_unreadable_numba_cache_is_cleared_and_the_command_rerun(monkeypatch, capsys):
    calls = []
    boom = compile("def fail():\n    raise ValueError('invalid literal')\n", "/x/numba/core/caching.py", "exec")
    scope: dict = {}
    exec(boom, scope)

    def command(args):
        calls.append(1)
        if len(calls) == 1:
            scope["fail"]()
        print("ran")

    monkeypatch.setattr(caches, "package_numba_caches", lambda: [])
    monkeypatch.setattr(kernel_cache, "clear_cache", lambda: calls.append("cleared") or 0)
    output.SAID.clear()
    cli_run.run_rebuilding_caches(command, None)
    assert calls == [1, "cleared", 1]
    assert "cache was cleared" in output.SAID[-1]
    assert capsys.readouterr().out == "ran\n"


def test_object_code_is_kept_per_cpu_and_generic_code_agrees(fresh, puma):
    """A cache shared by unlike machines: code built for another CPU (here numba's ``generic``,
    no vector extensions assumed) is a file of its own, and gives the same torques."""
    import subprocess
    import sys

    q = np.full((1, 6), 0.3)
    want = _rnea(lanes.lane_kernel(puma.chain, "rnea"), q)
    code = ("import numpy as np, motorcap; q = np.full((1, 6), 0.3); "
            "print(repr(motorcap.load_robot('puma560').inverse_dynamics(q, q, q, friction=False).tolist()))")
    env = dict(os.environ, MOTORCAP_CACHE=str(fresh.parent), NUMBA_CPU_NAME="generic")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout
    np.testing.assert_allclose(eval(out), want, rtol=1e-13)
    stem = lanes.lane_kernel(puma.chain, "rnea").source.stem
    assert len(list(fresh.glob(f"{stem}.*.o"))) == 2


def test_a_fifo_in_place_of_a_module_is_never_opened(fresh, puma):
    """A FIFO (or a folder) where a cached module belongs would block a reader forever: it is
    replaced without being opened, and the kernel is the right one."""
    k = lanes.lane_kernel(puma.chain, "rnea")
    path = k.source
    path.unlink()
    os.mkfifo(path)
    lanes.forget_kernels()
    k2 = lanes.lane_kernel(puma.chain, "rnea")
    assert k2.source == path and path.is_file()
    np.testing.assert_allclose(_rnea(k2, np.full((1, 6), 0.3)), [TAU_AT_03], rtol=1e-12)
    assert any(e["path"] == str(path) for e in kernel_cache.cache_entries())


def test_an_object_path_that_is_a_folder_is_rebuilt_without_naming_an_option(fresh, puma, capsys):
    k = lanes.lane_kernel(puma.chain, "rnea")
    (obj,) = fresh.glob(f"{k.source.stem}.*.o")
    obj.unlink()
    obj.mkdir()
    lanes.forget_kernels()
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        k2 = lanes.lane_kernel(puma.chain, "rnea")
    np.testing.assert_allclose(_rnea(k2, np.full((1, 6), 0.3)), [TAU_AT_03], rtol=1e-12)
    assert main(["pip", "puma560", "--q", "qg", "--qdot0=1,1,1,1,1,1"]) == 0
    assert "--out" not in capsys.readouterr().err


def test_object_code_with_a_valid_checksum_of_its_own_is_not_linked(fresh, puma):
    """Garbage with a SHA-256 over itself (the old format's check), or another module's object,
    is not one this build wrote for this module: rebuilt with a warning, never handed to the
    linker (which could crash the process)."""
    import hashlib

    k = lanes.lane_kernel(puma.chain, "rnea")
    (obj,) = fresh.glob(f"{k.source.stem}.*.o")
    good = obj.read_bytes()
    garbage = b"\x7fELF" + bytes(range(256)) * 8
    magic = good[:good.index(b"\n") + 1]
    obj.write_bytes(magic + hashlib.sha256(garbage).digest() + garbage)
    lanes.forget_kernels()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        k2 = lanes.lane_kernel(puma.chain, "rnea")
    assert any(issubclass(w.category, kernel_cache.CacheWarning) for w in caught)
    assert obj.read_bytes() == good
    np.testing.assert_allclose(_rnea(k2, np.full((1, 6), 0.3)), [TAU_AT_03], rtol=1e-12)
    # another module's valid object under this module's name
    other = lanes.lane_kernel(puma.chain, "crba")
    (other_obj,) = fresh.glob(f"{other.source.stem}.*.o")
    obj.write_bytes(other_obj.read_bytes())
    lanes.forget_kernels()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        k3 = lanes.lane_kernel(puma.chain, "rnea")
    assert any(issubclass(w.category, kernel_cache.CacheWarning) for w in caught)
    np.testing.assert_allclose(_rnea(k3, np.full((1, 6), 0.3)), [TAU_AT_03], rtol=1e-12)


def test_cache_clear_refuses_another_users_folder(tmp_path, monkeypatch, capsys):
    if os.getuid() != 0:
        pytest.skip("changing a folder's owner needs root")
    folder = tmp_path / "theirs" / "kernels"
    folder.mkdir(parents=True)
    victim = folder / "lanes_0123456789abcdef0123.ll"
    victim.write_text("; motorcap 0\n")
    os.chown(folder, 12345, 12345)
    os.chown(victim, 12345, 12345)
    monkeypatch.setenv("MOTORCAP_CACHE", str(tmp_path / "theirs"))
    removed = []
    monkeypatch.setattr(caches, "package_numba_caches", lambda: removed.append(1) or [])
    assert main(["cache", "clear"]) == 2
    err = capsys.readouterr().err
    assert "another user" in err and len(err.strip().splitlines()) == 1
    assert victim.exists() and not removed  # refused before anything was removed


def test_cached_object_code_that_does_not_load_is_rebuilt_once(fresh, puma, monkeypatch):
    """Object code that passes its checksum but that the JIT refuses: one warning, the object
    discarded and rebuilt, the right numbers (the same on the index's path and the tracing one)."""
    from motorcap.dynamics import native

    k = lanes.lane_kernel(puma.chain, "rnea")
    lanes.forget_kernels()
    real, refused = native.load, []

    def refuse_once(code, name):
        if not refused:
            refused.append(name)
            raise RuntimeError("the JIT refused it")
        return real(code, name)

    monkeypatch.setattr(native, "load", refuse_once)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        k2 = lanes.lane_kernel(puma.chain, "rnea")
    said = [str(w.message) for w in caught if issubclass(w.category, kernel_cache.CacheWarning)]
    assert len(said) == 1 and "could not be loaded" in said[0] and refused == [k.source.stem]
    assert k2.source == k.source and len(list(fresh.glob(f"{k.source.stem}.*.o"))) == 1
    np.testing.assert_allclose(_rnea(k2, np.full((1, 6), 0.3)), [TAU_AT_03], rtol=1e-12)

