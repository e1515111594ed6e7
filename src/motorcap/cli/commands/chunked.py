"""``motorcap map`` and ``sweep``: chunked work, resumable, in this process or on Dask."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from motorcap._io import atomic_write_text, claim
from motorcap.capability.maps import MapSpec, assemble_map, compute_map_chunk, map_summary, map_table, parse_axes
from motorcap.cli.common import configuration, direction3, gains, load, robot_spec_name, task_choice
from motorcap.cli.output import json_text, print_json, progress_bar
from motorcap.distributed.chunks import ChunkedSpec, ChunkStore, connect, run_chunks
from motorcap.exceptions import InvalidParameterError
from motorcap.human.datasets import human_conditions
from motorcap.labelled import write_netcdf
from motorcap.montecarlo.sweep import SweepSpec, compute_sweep_chunk, summarize_sweep
from motorcap.report.maps import map_figures, sweep_figure
from motorcap.units import INCH


def chunked(args: argparse.Namespace, fn: Any, spec: ChunkedSpec, out: Path) -> tuple[ChunkStore, list[int]]:
    """Compute the chunks of ``spec`` that ``out`` lacks (``--workers``/``--scheduler``: on Dask)."""
    if args.workers is not None and args.workers < 1:
        raise InvalidParameterError("--workers", args.workers, "must be >= 1 (omit it to run in this process)")
    if args.workers is not None and args.scheduler:
        raise InvalidParameterError("--workers/--scheduler", (args.workers, args.scheduler), "give one of them")
    client = connect(args.workers, args.scheduler) if (args.workers or args.scheduler) else None  # before --out
    try:
        with claim(out):
            store = ChunkStore(out, spec, force=args.force)
            with progress_bar("chunks", "chunk") as progress:
                return store, run_chunks(fn, spec, store, client=client, progress=progress)
    finally:
        if client is not None:
            client.close()


def _map_spec(args: argparse.Namespace) -> MapSpec:
    robot = load(args)
    if bool(args.joints) == bool(args.cartesian):
        raise InvalidParameterError("--joints/--cartesian", (args.joints, args.cartesian), "give exactly one grid")
    axes = parse_axes(args.joints or args.cartesian, bool(args.cartesian), robot)
    if args.distances_in is not None:
        raise InvalidParameterError("--distances-in", args.distances_in, "a map has no distances; its task is --task")
    if args.q or "qg" in robot.configurations:
        base_q, direction = configuration(robot, args.q or "qg"), args.direction if args.direction is not None else "x"
    else:  # the target and direction of the reaching task motorcap chooses
        chosen = task_choice(args, robot).task
        base_q, direction = chosen.q_goal, chosen.direction
    kp, kv = gains(args, robot)
    task = None if args.task is None else (args.task[0] * INCH, args.task[1] * INCH, float(args.task[2]))
    return MapSpec(robot_spec_name(args.robot), axes, tuple(float(x) for x in base_q), bool(args.cartesian),
                   args.ee, args.mass_error, args.controller, direction3(direction), task, args.chunk_size, kp, kv)


def cmd_map(args: argparse.Namespace) -> None:
    spec = _map_spec(args)
    out = Path(args.out)
    store, computed = chunked(args, compute_map_chunk, spec, out)
    grid = assemble_map(spec, store)
    write_netcdf(grid, out / "map.nc")
    files = ["map.nc"]
    if args.csv:  # opt-in: 10^5 points are 25 MB of text and most of the run's time
        atomic_write_text(out / "map.csv", map_table(grid).to_csv(index=False, float_format="%.17g"))
        files.append("map.csv")
    files += map_figures(grid, out)
    counts = map_summary(spec, grid)
    feasible = counts.pop("feasible_points", None)
    summary = {"out": str(out), "points": counts.pop("points"), "chunks": counts.pop("chunks"),
               "computed_chunks": len(computed), **counts, "files": files}
    if feasible is not None:
        summary["feasible_points"] = feasible
    atomic_write_text(out / "summary.json", json_text(summary) + "\n")
    if args.json:
        print_json(summary)
    else:
        print(f"map of {spec.points} points ({summary['reachable_points']} reachable, {summary['singular_points']} "
              f"singular) written to {out}/{', '.join(files)}; {len(computed)} of {spec.chunks} "
              "chunks computed in this run")


def _sweep_spec(args: argparse.Namespace) -> SweepSpec:
    robot = load(args)
    if (args.dh_sd_m or args.dh_sd_rad) and robot.dh is None:
        raise InvalidParameterError("--dh-sd-m/--dh-sd-rad", (args.dh_sd_m, args.dh_sd_rad),
                                    f"{robot.name} is not a DH-table robot; DH errors need a DH .toml robot")
    conditions, _ = human_conditions(args.human, args.dataset)
    task = task_choice(args, robot).task
    distances = task.distances_m
    rows = conditions[["distance_m", "width_m", "mt_s"]].to_numpy(dtype=np.float64)
    cond = tuple((float(D), float(W), float(MT)) for D, W, MT in rows if np.isclose(distances, D).any())
    kp, kv = gains(args, robot)
    return SweepSpec(robot_spec_name(args.robot), tuple(float(x) for x in task.q_goal),
                     tuple(float(d) for d in distances), cond, args.samples, args.seed, args.ee, args.mass_sd,
                     args.friction_sd, args.dh_sd_m, args.dh_sd_rad, args.controller,
                     (float(task.direction[0]), float(task.direction[1]), float(task.direction[2])),
                     args.chunk_size, kp, kv)


def cmd_sweep(args: argparse.Namespace) -> None:
    spec = _sweep_spec(args)
    out = Path(args.out)
    store, computed = chunked(args, compute_sweep_chunk, spec, out)
    samples, summary = summarize_sweep(spec, store)
    write_netcdf(samples, out / "sweep.nc")
    figs = sweep_figure(samples, out)
    summary.update(out=str(out), computed_chunks=len(computed), chunks=spec.chunks, files=["sweep.nc", *figs])
    atomic_write_text(out / "summary.json", json_text(summary) + "\n")
    if args.json:
        print_json(summary)
        return
    for row in summary["per_distance"]:
        p = row["pIp_along_per_m_s2"]
        print(f"D = {row['distance_m'] / INCH:g} in: pI_p median {p['median']:.4g} 1/(m·s²), 95 % of samples in "
              f"[{p['p2_5']:.4g}, {p['p97_5']:.4g}]")
    if "all_conditions_feasible" in summary:
        a = summary["all_conditions_feasible"]
        print(f"P(all human conditions feasible) = {a['probability']:.3f} (95 % CI {a['ci95'][0]:.3f}-"
              f"{a['ci95'][1]:.3f})")
