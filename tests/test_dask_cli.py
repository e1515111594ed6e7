"""Scale-out the way a user runs it: the ``motorcap`` command in its own process, with
``--workers N`` (a local cluster it starts) or ``--scheduler`` against a ``dask scheduler`` and
``dask worker`` processes started apart; the numbers must equal the in-process run's, also when
a worker is killed mid-run."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytestmark = [pytest.mark.e2e, pytest.mark.slow]
distributed = pytest.importorskip("distributed")
xr = pytest.importorskip("xarray")

MAP = ["map", "puma560", "--joints=j2=0.8:1.6:7,j3=-2.8:-2.0:6", "--task", "4,0.25,0.484", "--chunk-size", "8"]
SWEEP = ["sweep", "puma560", "--samples", "3000", "--chunk-size", "250", "--seed", "7"]
ENV = {**os.environ, "CI": "1"}  # no progress bars


def motorcap(*args: str, check: bool = True) -> subprocess.CompletedProcess[str]:
    done = subprocess.run([sys.executable, "-m", "motorcap.cli", *args], capture_output=True, text=True, env=ENV,
                          timeout=300)
    if check:
        assert done.returncode == 0, done.stderr
    return done


def arrays(path: Path, names: tuple[str, ...]) -> dict[str, np.ndarray]:
    with xr.open_dataset(path, engine="scipy") as ds:
        return {n: ds[n].values.copy() for n in names}


MAP_VARS = ("pIp_along_per_m_s2", "intercept_along_m", "margin_m", "q_rad")
SWEEP_VARS = ("pIp_along_per_m_s2", "intercept_along_m")


@pytest.fixture(scope="module")
def in_process(tmp_path_factory) -> dict[str, Path]:
    base = tmp_path_factory.mktemp("local")
    motorcap(*MAP, "--out", str(base / "map"))
    motorcap(*SWEEP, "--out", str(base / "sweep"))
    return {"map": base / "map" / "map.nc", "sweep": base / "sweep" / "sweep.nc"}


def assert_same(a: Path, b: Path, names: tuple[str, ...]) -> None:
    x, y = arrays(a, names), arrays(b, names)
    for n in names:
        np.testing.assert_array_equal(x[n], y[n], err_msg=n)


def test_workers_through_the_cli_give_the_in_process_numbers(in_process, tmp_path):
    motorcap(*MAP, "--workers", "2", "--out", str(tmp_path / "map"))
    assert_same(in_process["map"], tmp_path / "map" / "map.nc", MAP_VARS)
    done = motorcap(*SWEEP, "--workers", "2", "--out", str(tmp_path / "sweep"), "--json")
    assert_same(in_process["sweep"], tmp_path / "sweep" / "sweep.nc", SWEEP_VARS)
    summary = json.loads(done.stdout)
    assert summary["ran"] == {"samples": 3000, "seed": 7, "mass_sd": 0.01, "friction_sd": 0.0, "dh_sd_m": 0.0,
                              "dh_sd_rad": 0.0}
    assert json.loads((tmp_path / "sweep" / "summary.json").read_text())["ran"]["samples"] == 3000


@pytest.fixture()
def cluster(tmp_path):
    """A ``dask scheduler`` and two ``dask worker`` processes, started apart from motorcap."""
    sched_file = tmp_path / "scheduler.json"
    procs = [subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", str(sched_file)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ENV)]
    deadline = time.monotonic() + 60
    while not sched_file.exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    assert sched_file.exists(), "the scheduler did not start"
    time.sleep(0.2)
    address = json.loads(sched_file.read_text())["address"]
    for _ in range(2):
        procs.append(subprocess.Popen([sys.executable, "-m", "dask", "worker", address, "--nthreads", "1",
                                       "--nworkers", "1", "--no-dashboard", "--no-nanny"],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ENV))
    with distributed.Client(address, timeout="30s", set_as_default=False) as c:
        c.wait_for_workers(2, timeout=60)
    yield address, procs
    for p in procs:  # test servers: nothing of theirs to keep
        p.kill()
    for p in procs:
        p.wait(timeout=30)


def test_scheduler_started_apart_gives_the_in_process_numbers(in_process, cluster, tmp_path):
    address, _ = cluster
    motorcap(*MAP, "--scheduler", address, "--out", str(tmp_path / "map"))
    assert_same(in_process["map"], tmp_path / "map" / "map.nc", MAP_VARS)
    motorcap(*SWEEP, "--scheduler", address, "--out", str(tmp_path / "sweep"))
    assert_same(in_process["sweep"], tmp_path / "sweep" / "sweep.nc", SWEEP_VARS)


def test_place_on_the_cluster_computes_the_in_process_grid(cluster, tmp_path):
    """The placement search's coarse grid, chunks on the scheduler started apart, equals the same
    chunks computed in this process, to the bit (the local search that follows runs here)."""
    import numpy as np

    from motorcap.capability.placement import PlaceSpec, compute_place_chunk

    address, _ = cluster
    out = tmp_path / "cluster"
    motorcap("place", "puma560", "--task", "4,0.25,0.5", "--count", "3", "--directions", "y,-z", "--top", "1",
             "--region", "z=1.07", "--scheduler", address, "--out", str(out))
    fields = json.loads((out / "chunks" / "spec.json").read_text())["spec"]
    spec = PlaceSpec(**{k: tuple(map(tuple, v)) if k in ("region", "directions") else
                        tuple(v) if isinstance(v, list) else v for k, v in fields.items()})
    for i in range(spec.chunks):
        with np.load(out / "chunks" / f"chunk_{i:05d}.npz") as remote:
            local = compute_place_chunk(spec, i)
            for key in ("objective", "q", "position_m"):
                np.testing.assert_array_equal(remote[key], local[key])
    assert json.loads((out / "summary.json").read_text())["placements"]


def test_a_worker_killed_mid_run_changes_nothing(cluster, tmp_path):
    address, procs = cluster
    big = ["sweep", "puma560", "--samples", "16000", "--chunk-size", "400", "--seed", "3"]
    motorcap(*big, "--out", str(tmp_path / "local"))
    out = tmp_path / "sweep"
    run = subprocess.Popen([sys.executable, "-m", "motorcap.cli", *big, "--scheduler", address, "--out", str(out)],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and run.poll() is None:
        if len(list((out / "chunks").glob("chunk_*.npz"))) >= 2:
            break
        time.sleep(0.01)
    assert run.poll() is None, "the run ended before a worker could be killed"
    procs[1].send_signal(signal.SIGKILL)  # a worker dies with chunks in flight
    _, stderr = run.communicate(timeout=300)
    if run.returncode != 0:  # the run may fail with the worker; then it resumes from its saved chunks
        assert stderr.count("\n") == 1 and "Traceback" not in stderr, stderr
        motorcap(*big, "--scheduler", address, "--out", str(out))
    assert_same(tmp_path / "local" / "sweep.nc", out / "sweep.nc", SWEEP_VARS)


def test_a_failure_before_any_chunk_leaves_nothing(tmp_path):
    out = tmp_path / "m"
    done = motorcap("map", "puma560", "--joints=j2=0.8:1.6:3", "--kp=0,1,1,1,1,1", "--out", str(out), check=False)
    assert done.returncode == 2 and done.stderr.count("\n") == 1
    assert not out.exists(), list(out.rglob("*"))
    done = motorcap("map", "puma560", "--joints=j2=0:1:3,j2=0:1:3", "--out", str(out), check=False)
    assert done.returncode == 2 and "j2" in done.stderr and not out.exists()
