"""Heat maps of a capability map (slices through the first two grid axes, drawn straight into
pixels) and the sweep's histogram (matplotlib); they only read the labelled arrays."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np

from motorcap._io import atomic_write_bytes
from motorcap.labelled import Labelled
from motorcap.report.raster import Drawn, Panel, heatmaps, message

PANELS = (("pIp_along_per_m_s2", "log10 pI_p along u (1/(m·s²))", True),
          ("intercept_along_m", "intercept a' along u (m)", False),
          ("margin_m", "feasibility margin W - |d| (m)", False))
CLIP = (2.0, 98.0)  # percentiles the colour scale spans: pI_p has ridges where c -> 0 that would take it all


def save_png(fig: Any, path: Path) -> list[str]:
    """The figure as drawn into ``path`` (PNG, no software stamp), atomically; then closed."""
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None})
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
    return [path.name]


def map_figures(ds: Labelled, folder: Path) -> list[str]:
    """``map_heatmaps.png``: one panel per variable over the first two axes (others at their
    middle), drawn with :mod:`motorcap.report.raster` (no matplotlib on the map's path);
    returns the file's name."""
    path = folder / "map_heatmaps.png"
    atomic_write_bytes(path, map_figure(ds).png)
    return [path.name]


def map_figure(ds: Labelled) -> Drawn:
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
    panels = []
    for name, label, log in shown:
        values = np.log10(ds[name][middle]) if log else np.asarray(ds[name][middle], dtype=float)
        finite = values[np.isfinite(values)]
        clip = np.percentile(finite, CLIP) if log and finite.size else None
        limits = None if clip is None else (float(clip[0]), float(clip[1]))
        clipped = log and len(dims) > 1  # a line is not clipped
        title = label + (f"\n(colour clipped to the {CLIP[0]:g}–{CLIP[1]:g} % range)" if clipped else "")
        if len(dims) == 1:
            panels.append(Panel(values, ds.coords[dims[0]], None, title, f"{dims[0]} ({unit[dims[0]]})"))
        else:
            panels.append(Panel(values, ds.coords[dims[1]], ds.coords[dims[0]], title, f"{dims[1]} ({unit[dims[1]]})",
                                f"{dims[0]} ({unit[dims[0]]})", "RdYlGn" if name == "margin_m" else "viridis",
                                limits, extend=log,
                                hatches=tuple((m, h) for m, h in masks if m.any())))
    extra = ", ".join(f"{k} = {v:.3g}" for k, v in sel.items())
    return heatmaps(panels, "Capability map" + (f" (slice {extra})" if extra else "")
                    + ("; xx: unreachable, //: singular" if len(dims) > 1 else ""))


def sweep_figure(ds: Labelled, folder: Path) -> list[str]:
    """``sweep_pip_histogram.png``: the distribution of pI_p per distance."""
    return save_png(sweep_histogram(ds), folder / "sweep_pip_histogram.png")


def sweep_histogram(ds: Labelled) -> Any:
    """The histogram's figure (fixed margins, saved as drawn)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.6))
    for j, D in enumerate(ds["distance_m"]):
        x = ds["pIp_along_per_m_s2"][:, j]
        ax.hist(np.log10(x[np.isfinite(x)]), bins=40, alpha=0.5, label=f"D = {D / 0.0254:g} in")
    ax.set_xlabel("log10 pI_p along u (1/(m·s²))")
    ax.set_ylabel("samples")
    ax.legend(fontsize=7)
    ax.set_title("Distribution of pI_p under the model-error distributions", y=1.0)
    fig.subplots_adjust(left=0.11, right=0.97, bottom=0.16, top=0.9)  # the x label inside the figure
    return fig
