"""The placement search in words and in a figure (reads :mod:`motorcap.capability.placement`'s results)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from motorcap._io import atomic_write_bytes
from motorcap.capability.placement import Placement
from motorcap.report.plot import Axes, Figure, Heat, Points, png


def _axis_name(u: np.ndarray) -> str:
    k = int(np.argmax(np.abs(u)))
    if np.isclose(abs(u[k]), 1.0):
        return ("-" if u[k] < 0 else "+") + "xyz"[k]
    return "[" + ", ".join(f"{x:.3g}" for x in u) + "]"


def advice(best: Placement, default: Placement | None) -> str:
    """The best placement against the robot's own task, in words."""
    where = "[" + ", ".join(f"{x:.3f}" for x in best.position_m) + "] m"
    if default is None:
        return (f"put G at {where} and move along {_axis_name(best.direction)}: pI_p {best.pip:.4g} 1/(m·s²) "
                "(the robot's own task is not admissible for this task's distance)")
    move = best.position_m - default.position_m
    k = int(np.argmax(np.abs(move)))
    shift = (f"move G {100 * np.linalg.norm(move):.1f} cm (mostly {'+' if move[k] > 0 else '-'}{'xyz'[k]})"
             if np.linalg.norm(move) > 1e-4 else "keep G")
    turn = ("keep the direction" if np.allclose(best.direction, default.direction)
            else f"point the motion along {_axis_name(best.direction)}")
    return (f"{shift} and {turn}: {best.pip / default.pip:.3g}x the pI_p of the robot's own task "
            f"({best.pip:.4g} against {default.pip:.4g} 1/(m·s²)); margin {1000 * best.margin_m:.3g} mm against "
            f"{1000 * default.margin_m:.3g} mm")


def place_summary(robot: str, spec: Any, top: list[Placement], default: Placement | None,
                  seconds: float) -> dict[str, Any]:
    return {"robot": robot, "task": {"distance_m": spec.task[0], "width_m": spec.task[1], "mt_s": spec.task[2]},
            "region_m": [list(r) for r in spec.region], "directions": [list(d) for d in spec.directions],
            "objective": "pIp = 1/max|c| of the whole error along the motion (1/(m s^2))" if spec.objective == "pip"
            else "margin W - |u.d| (m)", "coarse_points": spec.points,
            "placements": [p.as_dict() for p in top], "default": None if default is None else default.as_dict(),
            "advice": advice(top[0], default) if top else "no admissible placement in the region",
            "seconds": seconds}


def format_place(summary: dict[str, Any]) -> str:
    lines = [f"{summary['robot']}: placements for D = {summary['task']['distance_m'] / 0.0254:g} in, "
             f"W = {summary['task']['width_m'] / 0.0254:g} in, MT = {summary['task']['mt_s']:g} s "
             f"({summary['coarse_points']} coarse points, then a local search; {summary['seconds']:.1f} s)"]
    for i, p in enumerate(summary["placements"], 1):
        lines.append(f"{i}. G at [{', '.join(f'{x:.4f}' for x in p['position_m'])}] m along "
                     f"{_axis_name(np.array(p['direction']))}: pI_p {p['pIp_per_m_s2']:.4g} 1/(m·s²) "
                     f"(along u {p['pIp_along_per_m_s2']:.4g}), margin {1000 * p['margin_m']:.4g} mm, "
                     f"condition number at most {p['condition_max']:.3g} along the motion")
    lines.append(summary["advice"])
    return "\n".join(lines)


def place_figure(slice_: dict[str, np.ndarray], top: list[Placement], default: Placement | None,
                 folder: Path) -> str:
    """``place_slice.png``: log10 pI_p of the best direction over the horizontal slice through the
    best placement, the placements and the robot's own target marked."""
    x, y, pip = slice_["x_m"], slice_["y_m"], slice_["pIp_per_m_s2"]
    ax = Axes(xlabel="x (m)", ylabel="y (m)", title_size=10.0, legend_at="below", legend_columns=2)
    ax.title = (f"pI_p (worst along the motion) of moves along {_axis_name(top[0].direction)}, slice "
                f"z = {float(slice_['z_m']):.3f} m" if top else "no admissible placement")
    if len(x) > 1 and len(y) > 1 and np.any(np.isfinite(pip)):
        with np.errstate(divide="ignore", invalid="ignore"):
            ax.add(Heat(np.log10(pip).T, x, y, label="log10 pI_p (1/(m·s²)); blank: not admissible"))
    for i, p in enumerate(top, 1):
        ax.add(Points(p.position_m[:1], p.position_m[1:2], "*", "red" if i == 1 else "orange", 14, edge="white",
                      label=f"placement {i} (z = {p.position_m[2]:.3f} m, along {_axis_name(p.direction)})"))
    if default is not None:
        ax.add(Points(default.position_m[:1], default.position_m[1:2], "o", None, 9, edge="black", edge_width=2,
                      label=f"the robot's own target (z = {default.position_m[2]:.3f} m)"))
    ax.legend = (ax.labelled(), 7.0)
    path = folder / "place_slice.png"
    atomic_write_bytes(path, png(Figure((7.2, 5.0), [ax], font_pt=10.0, grid=False)).data)
    return path.name
