"""Heat maps of a capability map (slices through the first two grid axes) and the sweep's
histogram (:mod:`motorcap.report.plot`); they only read the labelled arrays."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from motorcap._io import atomic_write_bytes
from motorcap.labelled import Labelled
from motorcap.report.plot import CYCLE, Axes, Bars, Figure, Heat, Line, message, png

PANELS = (("pIp_along_per_m_s2", "log10 pI_p along u (1/(m·s²))", True),
          ("intercept_along_m", "intercept a' along u (m)", False),
          ("margin_m", "feasibility margin W - |d| (m)", False))
CLIP = (2.0, 98.0)  # percentiles the colour scale spans: pI_p has ridges where c -> 0 that would take it all


def map_figures(ds: Labelled, folder: Path) -> list[str]:
    """``map_heatmaps.png``: one panel per variable over the first two axes (others at their
    middle), drawn with :mod:`motorcap.report.plot` (no matplotlib on the map's path);
    returns the file's name."""
    path = folder / "map_heatmaps.png"
    atomic_write_bytes(path, png(map_figure(ds)).data)
    return [path.name]


def map_figure(ds: Labelled) -> Figure:
    """The heat maps' figure: a panel per variable that has a finite value, unreachable points
    hatched ``xx`` and singular ones ``//``; pI_p on a log colour scale clipped to the
    ``CLIP`` percentiles."""
    dims = list(ds.variables["pIp_along_per_m_s2"][0])
    middle = tuple(slice(None) if i < 2 else len(ds.coords[d]) // 2 for i, d in enumerate(dims))
    sel = {d: float(ds.coords[d][len(ds.coords[d]) // 2]) for d in dims[2:]}
    shown = [p for p in PANELS if not np.all(np.isnan(ds[p[0]]))]
    if not shown:  # no reachable point: say so in the figure instead of drawing nothing
        return message("no reachable, non-singular point in this grid")
    unit = {d: ds.var_attrs.get(d, {}).get("units", "") for d in dims}
    masks = ((ds["reachable"][middle] == 0, "xx"), (ds["singular"][middle].astype(bool), "//"))
    panels: list[Axes | None] = []
    for name, label, log in shown:
        values = np.log10(ds[name][middle]) if log else np.asarray(ds[name][middle], dtype=float)
        finite = values[np.isfinite(values)]
        clip = np.percentile(finite, CLIP) if log and finite.size else None
        limits = None if clip is None else (float(clip[0]), float(clip[1]))
        clipped = log and len(dims) > 1  # a line is not clipped
        title = label + (f"\n(colour clipped to the {CLIP[0]:g}–{CLIP[1]:g} % range)" if clipped else "")
        if len(dims) == 1:
            panels.append(Axes([Line(ds.coords[dims[0]], values)], title, 9.0, f"{dims[0]} ({unit[dims[0]]})"))
        else:
            heat = Heat(values, ds.coords[dims[1]], ds.coords[dims[0]], "RdYlGn" if name == "margin_m" else "viridis",
                        limits, extend=log, hatches=tuple((m, h) for m, h in masks if m.any()))
            panels.append(Axes([heat], title, 9.0, f"{dims[1]} ({unit[dims[1]]})", f"{dims[0]} ({unit[dims[0]]})"))
    extra = ", ".join(f"{k} = {v:.3g}" for k, v in sel.items())
    title = ("Capability map" + (f" (slice {extra})" if extra else "")
             + ("; xx: unreachable, //: singular" if len(dims) > 1 else ""))
    return Figure((4.2 * len(panels), 3.6), panels, (1, len(panels)), title, font_pt=10.0, grid=False)


def sweep_figure(ds: Labelled, folder: Path) -> list[str]:
    """``sweep_pip_histogram.png``: the distribution of pI_p per distance."""
    path = folder / "sweep_pip_histogram.png"
    atomic_write_bytes(path, png(sweep_histogram(ds)).data)
    return [path.name]


def sweep_histogram(ds: Labelled) -> Figure:
    """The histogram's figure: log10 pI_p in 40 bins per distance, half transparent."""
    ax = Axes(title="Distribution of pI_p under the model-error distributions", xlabel="log10 pI_p along u (1/(m·s²))",
              ylabel="samples")
    for j, D in enumerate(ds["distance_m"]):
        x = ds["pIp_along_per_m_s2"][:, j]
        counts, edges = np.histogram(np.log10(x[np.isfinite(x)]), bins=40)
        ax.add(Bars((edges[:-1] + edges[1:]) / 2, np.zeros(counts.size), counts.astype(float), CYCLE[j % len(CYCLE)],
                    f"D = {D / 0.0254:g} in", float(edges[1] - edges[0]), vertical=True, alpha=0.5))
    ax.legend = (ax.labelled(), 7.0)
    return Figure((6.0, 3.6), [ax], font_pt=10.0)
