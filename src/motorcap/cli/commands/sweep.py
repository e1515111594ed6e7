"""``motorcap sweep``: Monte-Carlo model errors, chunked like a map (:mod:`.chunked`)."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from motorcap._io import atomic_write_text, claim
from motorcap.cli.commands.chunked import chunked
from motorcap.cli.common import gains, load, robot_spec_name, task_choice
from motorcap.cli.output import json_text, print_json
from motorcap.exceptions import InvalidParameterError
from motorcap.human.datasets import human_conditions
from motorcap.labelled import write_netcdf
from motorcap.montecarlo.sweep import SweepSpec, compute_sweep_chunk, summarize_sweep
from motorcap.report.maps import sweep_figure
from motorcap.units import INCH


def _sweep_spec(args: argparse.Namespace) -> SweepSpec:
    robot = load(args)
    if (args.dh_sd_m or args.dh_sd_rad) and robot.dh is None:
        raise InvalidParameterError("--dh-sd-m/--dh-sd-rad", (args.dh_sd_m, args.dh_sd_rad),
                                    f"{robot.name} is not a DH-table robot; DH errors need a DH .toml robot")
    conditions, _ = human_conditions(args.human, args.dataset)
    task = task_choice(args, robot).task
    distances = task.distances_m
    rows = np.stack([conditions[c] for c in ("distance_m", "width_m", "mt_s")], axis=-1)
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
    with claim(out):  # held until every file is written: a concurrent run to the folder is refused
        _write_sweep(args, spec, out)


def _write_sweep(args: argparse.Namespace, spec: SweepSpec, out: Path) -> None:
    store, computed = chunked(args, compute_sweep_chunk, spec, out)
    samples, summary = summarize_sweep(spec, store)
    write_netcdf(samples, out / "sweep.nc")
    figs = sweep_figure(samples, out)
    ran = {"samples": spec.samples, "seed": spec.seed, "mass_sd": spec.mass_sd, "friction_sd": spec.friction_sd,
           "dh_sd_m": spec.dh_sd_m, "dh_sd_rad": spec.dh_sd_rad}
    summary.update(ran=ran, out=str(out), computed_chunks=len(computed), chunks=spec.chunks,
                   files=["sweep.nc", *figs])
    atomic_write_text(out / "summary.json", json_text(summary) + "\n")
    if args.json:
        print_json(summary)
        return
    print(f"{spec.samples} samples (seed {spec.seed}) of model errors with SDs: mass and inertia {spec.mass_sd:g}, "
          f"friction {spec.friction_sd:g}, DH lengths {spec.dh_sd_m:g} m, DH angles {spec.dh_sd_rad:g} rad; written to "
          f"{out}/sweep.nc")
    for row in summary["per_distance"]:
        p = row["pIp_along_per_m_s2"]
        print(f"D = {row['distance_m'] / INCH:g} in: pI_p median {p['median']:.4g} 1/(m·s²), 95 % of samples in "
              f"[{p['p2_5']:.4g}, {p['p97_5']:.4g}]")
    if "all_conditions_feasible" in summary:
        a = summary["all_conditions_feasible"]
        print(f"P(all human conditions feasible) = {a['probability']:.3f} (95 % CI {a['ci95'][0]:.3f}-"
              f"{a['ci95'][1]:.3f})")
