"""Capability maps and Monte-Carlo sweeps: values, execution backends, resume, bad input."""

from __future__ import annotations

import dataclasses
import errno
import json
import time

import numpy as np
import pytest

import motorcap
from motorcap.capability.maps import GridAxis, MapSpec, assemble_map, compute_map_chunk
from motorcap.cli import main
from motorcap.constraint.error import pseudo_index
from motorcap.control.controller import default_controller
from motorcap.distributed.chunks import ChunkStore, ChunkStoreError, run_chunks
from motorcap.montecarlo.sweep import SweepSpec, compute_sweep_chunk, summarize_sweep
from motorcap.units import INCH

pytestmark = [pytest.mark.slow]


def small_map(puma, **kw) -> MapSpec:
    return MapSpec("puma560", (GridAxis("j2", 0.8, 1.6, 7), GridAxis("j3", -2.8, -2.0, 6)),
                   tuple(puma.configuration("qg")), task=(4 * INCH, 0.25 * INCH, 0.484), chunk_size=10, **kw)


def test_map_values_equal_pip_at_sample_points(puma, tmp_path, capsys):
    spec = small_map(puma)
    store = ChunkStore(tmp_path / "m", spec)
    run_chunks(compute_map_chunk, spec, store)
    ds = assemble_map(spec, store)
    ctrl = default_controller(puma, puma.configuration("qg"))
    for i2, i3 in ((0, 0), (3, 2), (6, 5)):
        q = ds["q_rad"][i2, i3]
        J = puma.jacobian(q)[:3]
        qd0 = ds.attrs["distance_m"] * np.linalg.pinv(J) @ np.array([1.0, 0, 0])  # a move of D in T_mt = 1/ρ
        def opt(name, values):
            return f"--{name}={','.join(repr(float(x)) for x in values)}"

        argv = ["pip", "puma560", opt("q", q), opt("qdot0", qd0), opt("kp", ctrl.kp), opt("kv", ctrl.kv),
                "--direction", "x", "--json"]
        assert main(argv) == 0
        out = json.loads(capsys.readouterr().out)
        assert ds["pIp_along_per_m_s2"][i2, i3] == pytest.approx(out["direction"]["pIp_per_m"], rel=1e-12)
        assert ds["intercept_along_m"][i2, i3] == pytest.approx(out["direction"]["intercept_m"], rel=1e-12)
        ref = pseudo_index(puma, puma.with_mass_error(-0.01), ctrl, q, qd0)
        _, W, MT = spec.task
        margin = W - abs(ref.intercept[0] + ref.quadratic[0] / MT**2)
        assert ds["margin_m"][i2, i3] == pytest.approx(margin, rel=1e-12)


def test_cartesian_map_marks_unreachable(puma, tmp_path):
    spec = MapSpec("puma560", (GridAxis("x", 0.3, 1.5, 7), GridAxis("z", 0.9, 1.3, 3)), tuple(puma.configuration("qg")),
                   cartesian=True, chunk_size=8)
    store = ChunkStore(tmp_path / "c", spec)
    run_chunks(compute_map_chunk, spec, store)
    ds = assemble_map(spec, store)
    reach = ds["reachable"].astype(bool)
    assert ds["pIp_along_per_m_s2"].shape == (7, 3)  # unreachable points kept
    assert reach.any() and (~reach).any()
    assert np.isnan(ds["pIp_along_per_m_s2"][~reach]).all()
    assert np.isfinite(ds["pIp_along_per_m_s2"][reach & (ds["singular"] == 0)]).all()
    p = puma.forward_kinematics(ds["q_rad"][reach]).position
    xs = np.broadcast_to(ds["x"][:, None], (7, 3))[reach]
    np.testing.assert_allclose(p[:, 0], xs, atol=1e-8)


def test_resume_recomputes_only_missing_chunks(puma, tmp_path):
    spec = small_map(puma)
    store = ChunkStore(tmp_path / "m", spec)
    with pytest.raises(KeyboardInterrupt):
        run_chunks(compute_map_chunk, spec, store, stop_after=2)
    assert sorted(i for i in range(spec.chunks) if store.done(i)) == [0, 1]
    again = ChunkStore(tmp_path / "m", spec)
    computed = run_chunks(compute_map_chunk, spec, again)
    assert computed == list(range(2, spec.chunks))
    full = ChunkStore(tmp_path / "ref", spec)
    run_chunks(compute_map_chunk, spec, full)
    a, b = assemble_map(spec, again), assemble_map(spec, full)
    np.testing.assert_array_equal(a["pIp_along_per_m_s2"], b["pIp_along_per_m_s2"])


def test_disk_full_keeps_completed_chunks(puma, tmp_path, monkeypatch):
    import motorcap.distributed.chunks as sw

    spec = small_map(puma)
    store = ChunkStore(tmp_path / "m", spec)
    real = sw.atomic_write_bytes
    calls = {"n": 0}

    def flaky(path, data):
        calls["n"] += 1
        if calls["n"] == 3:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(path, data)

    monkeypatch.setattr(sw, "atomic_write_bytes", flaky)
    with pytest.raises(ChunkStoreError, match=r"disk full.*completed chunks are kept"):
        run_chunks(compute_map_chunk, spec, store)
    assert store.done(0) and store.done(1) and not store.done(2)
    assert not list((tmp_path / "m" / "chunks").glob(".*part"))
    monkeypatch.setattr(sw, "atomic_write_bytes", real)
    assert run_chunks(compute_map_chunk, spec, ChunkStore(tmp_path / "m", spec)) == list(range(2, spec.chunks))


def sweep_spec(puma, **kw) -> SweepSpec:
    return SweepSpec("puma560", tuple(puma.configuration("qg")), (2 * INCH, 16 * INCH),
                     ((2 * INCH, 0.25 * INCH, 0.392), (16 * INCH, 0.25 * INCH, 0.731)), samples=24, seed=3,
                     friction_sd=0.05, dh_sd_m=1e-4, chunk_size=8, **kw)


def test_sweep_distribution_and_probability(puma, tmp_path):
    spec = sweep_spec(puma)
    store = ChunkStore(tmp_path / "s", spec)
    run_chunks(compute_sweep_chunk, spec, store)
    ds, summary = summarize_sweep(spec, store)
    x = ds["pIp_along_per_m_s2"]
    assert x.shape == (24, 2) and np.all(x > 0) and np.unique(x[:, 0]).size == 24
    row = summary["per_distance"][0]["pIp_along_per_m_s2"]
    assert row["p2_5"] <= row["median"] <= row["p97_5"]
    assert summary["feasibility"][0]["probability"] == 1.0 and summary["feasibility"][0]["ci95"][1] == pytest.approx(1)
    # zero spread: every sample would be the nominal robot (pI_p infinite): refused, not "median nan"
    with pytest.raises(motorcap.InvalidParameterError, match="all are 0"):
        SweepSpec("puma560", spec.target, spec.distances_m, spec.conditions, samples=3, mass_sd=0.0)


def test_sweep_samples_do_not_depend_on_chunking(puma, tmp_path):
    """The same seed gives the same samples whatever the chunk size (README's promise)."""
    out = {}
    for size in (5, 7, 24):
        spec = dataclasses.replace(sweep_spec(puma), chunk_size=size)
        store = ChunkStore(tmp_path / f"c{size}", spec)
        run_chunks(compute_sweep_chunk, spec, store)
        out[size] = summarize_sweep(spec, store)[0]["pIp_along_per_m_s2"]
    np.testing.assert_array_equal(out[5], out[24])
    np.testing.assert_array_equal(out[7], out[24])


def test_cli_map_and_sweep(tmp_path, capsys):
    out = tmp_path / "map"
    assert main(["map", "puma560", "--joints=j2=0.8:1.6:5,j3=-2.8:-2.0:4", "--task", "4,0.25,0.484", "--chunk-size",
                 "6", "--out", str(out), "--json", "--csv"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["points"] == 20 and s["computed_chunks"] == 4
    import xarray as xr

    with xr.open_dataset(out / "map.nc", engine="scipy") as ds:
        assert ds["pIp_along_per_m_s2"].shape == (5, 4)
    assert (out / "map_heatmaps.png").stat().st_size > 1000 and (out / "map.csv").exists()
    assert main(["map", "puma560", "--joints=j2=0.8:1.6:5,j3=-2.8:-2.0:4", "--task", "4,0.25,0.484", "--chunk-size",
                 "6", "--out", str(out), "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["computed_chunks"] == 0  # all chunks there: resumed, nothing redone
    assert "map.csv" in s["files"] and "map.csv" not in again["files"]  # the CSV only when asked
    assert main(["sweep", "puma560", "--samples", "10", "--chunk-size", "5", "--out", str(tmp_path / "sw"),
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["samples"] == 10
    assert main(["sweep", "puma560", "--samples", "10", "--chunk-size", "5", "--seed", "4", "--out",
                 str(tmp_path / "sw2")]) == 0
    assert capsys.readouterr().out.startswith("10 samples (seed 4) of model errors with SDs: mass and inertia 0.01")


BAD = {
    "zero_points": (["map", "puma560", "--joints=j2=0:1:0", "--out", "{out}"], "zero points"),
    "bad_axis": (["map", "puma560", "--joints=j9=0:1:3", "--out", "{out}"], "must be one of j1"),
    "no_grid": (["map", "puma560", "--out", "{out}"], "give exactly one grid"),
    "negative_sd": (["sweep", "puma560", "--mass-sd=-0.1", "--samples", "3", "--out", "{out}"], "standard deviation"),
    "no_samples": (["sweep", "puma560", "--samples", "0", "--out", "{out}"], "samples"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input(case, tmp_path, capsys):
    argv, expected = BAD[case]
    assert main([a.replace("{out}", str(tmp_path / "o")) for a in argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and expected in err, err


def test_unreachable_scheduler_fails_fast(tmp_path, capsys):
    pytest.importorskip("distributed")
    t0 = time.perf_counter()
    code = main(["map", "puma560", "--joints=j2=0.8:1.6:3", "--scheduler", "tcp://127.0.0.1:9", "--out",
                 str(tmp_path / "o")])
    assert code == 2 and time.perf_counter() - t0 < 15
    err = capsys.readouterr().err
    assert "cannot reach the Dask scheduler at 'tcp://127.0.0.1:9'" in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()  # refused before the output folder exists


def test_different_spec_is_not_mixed(puma, tmp_path):
    ChunkStore(tmp_path / "m", small_map(puma))
    with pytest.raises(motorcap.MotorcapError, match="different run"):
        ChunkStore(tmp_path / "m", small_map(puma, mass_error=-0.02))


@pytest.mark.parametrize("name", ["puma560", "gripper_arm"])
def test_batched_sweep_equals_a_robot_per_sample(name):
    """Mass and friction errors as one product over per-link and per-joint contributions give the
    numbers of building an actual robot per sample (to 1e-12 of the samples' scale), and 10^4
    PUMA samples take a fraction of a second (benchmarked in the closing note, not asserted)."""
    from motorcap.control.controller import controller_with_gains
    from motorcap.montecarlo.sweep import _draw, _linear_samples, _robot_per_sample
    from motorcap.task import choose_task
    from tests.conftest import DATA

    robot = motorcap.load_robot(name if name == "puma560" else DATA / f"{name}.urdf")
    task = choose_task(robot).task
    spec = SweepSpec(name, tuple(task.q_goal), tuple(task.distances_m), (), samples=60, friction_sd=0.1)
    ctrl = controller_with_gains(robot, task.q_goal, "pd-feedforward", None, None)
    draws = [_draw(spec, robot, s) for s in range(60)]
    a1, c1 = _robot_per_sample(robot, task, ctrl, draws)
    a2, c2 = _linear_samples(robot, task, ctrl, draws)
    assert np.abs(a1 - a2).max() <= 1e-12 * np.abs(a1).max()
    assert np.abs(c1 - c2).max() <= 1e-12 * np.abs(c1).max()


def test_force_replaces_another_runs_folder_whole_and_a_killed_runs_parts_go(tmp_path, capsys):
    """`--force` into a folder of another run (another grid, or a sweep's) leaves nothing of it;
    a rerun removes the half-written files a killed run left."""
    out = tmp_path / "m"
    grid = ["map", "puma560", "--task", "4,0.25,0.484", "--chunk-size", "6", "--out", str(out)]
    assert main([*grid, "--joints=j2=0.8:1.6:3,j3=-2.8:-2.0:3", "--csv"]) == 0
    assert (out / "map.csv").exists()
    assert main([*grid, "--joints=j2=0.8:1.6:4,j3=-2.8:-2.0:3"]) == 2  # another grid: refused without --force
    assert main([*grid, "--joints=j2=0.8:1.6:4,j3=-2.8:-2.0:3", "--force"]) == 0
    assert not (out / "map.csv").exists()  # the earlier run's CSV did not survive into this one
    (out / ".map.nc.abc123.part").write_bytes(b"half")
    (out / "chunks" / ".chunk_00001.npz.x.part").write_bytes(b"half")
    assert main([*grid, "--joints=j2=0.8:1.6:4,j3=-2.8:-2.0:3"]) == 0
    assert not list(out.rglob("*.part"))
    assert main(["sweep", "puma560", "--samples", "10", "--chunk-size", "5", "--out", str(out), "--force"]) == 0
    assert not (out / "map.nc").exists() and (out / "sweep.nc").exists()
    capsys.readouterr()
