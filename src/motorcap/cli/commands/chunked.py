"""``motorcap map``, and the chunked work it shares with ``sweep``: resumable, in this process or on Dask."""

from __future__ import annotations

import argparse
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np

from motorcap._io import atomic_write_text, claim
from motorcap.capability.maps import MapSpec, assemble_map, compute_map_chunk, map_summary, map_table, parse_axes
from motorcap.capability.placement import (
    PlaceSpec,
    at_default,
    compute_place_chunk,
    parse_directions,
    parse_region,
    refine,
    slice_through,
)
from motorcap.cli.common import configuration, direction3, gains, load, robot_spec_name, task_choice
from motorcap.cli.output import json_text, print_json, progress_bar
from motorcap.distributed.chunks import ChunkedSpec, ChunkStore, connect, run_chunks
from motorcap.dynamics.threads import PARALLEL_MIN_WORK_S, in_pieces, on_threads, threads_deserved
from motorcap.exceptions import InvalidParameterError
from motorcap.labelled import write_netcdf
from motorcap.report.maps import map_figures
from motorcap.report.placement import format_place, place_figure, place_summary
from motorcap.units import INCH


def on_cores(work: Any, chunks: list[int]) -> None:
    """Chunks handed out to threads as they free up (a chunk is milliseconds of numpy and kernel
    work, most of it without the GIL), on every allowed core: a core another process holds only
    computes fewer chunks."""
    in_pieces(work, chunks, threads_deserved(len(chunks), PARALLEL_MIN_WORK_S, pieces=True))


def chunked(args: argparse.Namespace, fn: Any, spec: ChunkedSpec, out: Path) -> tuple[ChunkStore, list[int]]:
    """Compute the chunks of ``spec`` that ``out`` lacks (``--workers``/``--scheduler``: on Dask)."""
    if args.workers is not None and args.workers < 1:
        raise InvalidParameterError("--workers", args.workers, "must be >= 1 (omit it to run in this process)")
    if args.workers is not None and args.scheduler:
        raise InvalidParameterError("--workers/--scheduler", (args.workers, args.scheduler), "give one of them")
    client = connect(args.workers, args.scheduler) if (args.workers or args.scheduler) else None  # before --out
    new = not out.exists()
    try:
        with claim(out):
            store = ChunkStore(out, spec, force=args.force)
            try:
                with progress_bar("chunks", "chunk") as progress:
                    return store, run_chunks(fn, spec, store, client=client, progress=progress, runner=on_cores)
            except BaseException:
                if new and not any(store.done(i) for i in range(spec.chunks)):
                    shutil.rmtree(out, ignore_errors=True)  # nothing computed: leave nothing
                raise
    finally:
        if client is not None:
            client.close()


def _map_spec(args: argparse.Namespace) -> MapSpec:
    robot = load(args)
    if bool(args.joints) == bool(args.cartesian):
        raise InvalidParameterError("--joints/--cartesian", (args.joints, args.cartesian),
                                    "give exactly one grid: --joints=NAME=START:STOP:COUNT,... (rad; joints "
                                    f"{', '.join(robot.joint_names)}) or --cartesian=x=START:STOP:COUNT,... (m)")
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
    with claim(out):  # held until every file is written: a concurrent run to the folder is refused
        _write_map(args, spec, out)


def _write_map(args: argparse.Namespace, spec: MapSpec, out: Path) -> None:
    store, computed = chunked(args, compute_map_chunk, spec, out)
    grid = assemble_map(spec, store)
    # the heat map drawn here while map.nc is written on a pool thread (both mostly outside the GIL)
    figures, _ = on_threads(lambda job: job(), [lambda: map_figures(grid, out),
                                                lambda: write_netcdf(grid, out / "map.nc")])
    files = ["map.nc"]
    if args.csv:  # opt-in: 10^5 points are 25 MB of text and most of the run's time
        atomic_write_text(out / "map.csv", map_table(grid).to_csv(index=False, float_format="%.17g"))
        files.append("map.csv")
    counts = map_summary(spec, grid)
    files += figures
    feasible = counts.pop("feasible_points", None)
    summary = {"out": str(out), "points": counts.pop("points"), "chunks": counts.pop("chunks"),
               "ran": {"points": spec.points, "mass_error": spec.mass_error, "controller": spec.controller,
                       "task": None if spec.task is None else {"distance_m": spec.task[0], "width_m": spec.task[1],
                                                               "mt_s": spec.task[2]}},
               "computed_chunks": len(computed), **counts, "files": files}
    if feasible is not None:
        summary["feasible_points"] = feasible
    atomic_write_text(out / "summary.json", json_text(summary) + "\n")
    if args.json:
        print_json(summary)
    else:
        print(f"map of {spec.points} points ({summary['reachable_points']} reachable, {summary['singular_points']} "
              f"singular) at mass error {spec.mass_error:+g} written to {out}/{', '.join(files)}; {len(computed)} of "
              f"{spec.chunks} chunks computed in this run")


def cmd_place(args: argparse.Namespace) -> None:
    started = time.perf_counter()
    robot = load(args)
    if args.distances_in is not None or args.direction is not None:
        raise InvalidParameterError("--distances-in/--direction", (args.distances_in, args.direction),
                                    "a placement search takes its distance from --task and its directions from "
                                    "--directions")
    own = task_choice(args, robot).task  # the robot's own target and direction: the base and the comparison
    D, W, MT = float(args.task[0]) * INCH, float(args.task[1]) * INCH, float(args.task[2])
    p_goal = robot.forward_kinematics(own.q_goal).position
    half = 0.3 * max(float(np.linalg.norm(p_goal - robot.base[:3, 3])), D)
    kp, kv = gains(args, robot)
    spec = PlaceSpec(robot_spec_name(args.robot), tuple(float(x) for x in own.q_goal), (D, W, MT),
                     parse_region(args.region, p_goal, half), parse_directions(args.directions), args.count,
                     args.objective, args.ee, args.mass_error, args.controller, kp, kv)
    if not (isinstance(args.top, int) and args.top >= 1):
        raise InvalidParameterError("--top", args.top, "must be a whole number >= 1")
    out = Path(args.out)
    with claim(out):
        store, _ = chunked(args, compute_place_chunk, spec, out)
        top = refine(spec, [store.load(i) for i in range(spec.chunks)], args.top)
        default = at_default(spec, own.q_goal, own.direction)
        files = []
        if top:
            files.append(place_figure(slice_through(spec, top[0]), top, default, out))
        summary = place_summary(robot.name, spec, top, default, time.perf_counter() - started)
        summary["files"] = [*files, "summary.json"]
        atomic_write_text(out / "summary.json", json_text(summary) + "\n")
    if args.json:
        print_json(summary)
    else:
        print(format_place(summary))
