"""Heat maps of a capability map (slices through the first two grid axes) and the sweep's
histogram; they only read the labelled arrays."""

from __future__ import annotations

import io
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from motorcap._io import atomic_write_bytes
from motorcap.labelled import Labelled
from motorcap.report.drawing import draw_soon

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


def map_figures(ds: Labelled, folder: Path) -> Callable[[], list[str]]:
    """``map_heatmaps.png``: one panel per variable over the first two axes (others at their
    middle); drawn in the drawing process when the command started one.  Returns what waits for
    the file and gives its name (the drawing runs meanwhile)."""
    return draw_soon(_draw_map, ds, folder / "map_heatmaps.png")


def _draw_map(ds: Labelled, path: Path) -> list[str]:
    return save_png(map_figure(ds), path)


def map_figure(ds: Labelled) -> Any:
    """The heat maps' figure (fixed margins, saved as drawn)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    dims = list(ds.variables["pIp_along_per_m_s2"][0])
    middle = tuple(slice(None) if i < 2 else len(ds.coords[d]) // 2 for i, d in enumerate(dims))
    sel = {d: float(ds.coords[d][len(ds.coords[d]) // 2]) for d in dims[2:]}
    panels = [p for p in PANELS if not np.all(np.isnan(ds[p[0]]))]
    if not panels:  # no reachable point: say so in the figure instead of drawing nothing
        fig, ax = plt.subplots(figsize=(5, 2))
        ax.axis("off")
        ax.text(0.5, 0.5, "no reachable, non-singular point in this grid", ha="center", va="center")
        return fig
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.6), squeeze=False)
    for ax, (name, label, log) in zip(axes[0], panels, strict=True):
        values = ds[name][middle]
        values = np.log10(values) if log else values
        unit = {d: ds.var_attrs.get(d, {}).get("units", "") for d in dims}
        if len(dims) == 1:
            ax.plot(ds.coords[dims[0]], values)
            ax.set_xlabel(f"{dims[0]} ({unit[dims[0]]})")
        else:  # an image of the array itself: one pixel per grid point, however many points
            x, y = ds.coords[dims[1]], ds.coords[dims[0]]
            extent = _edges(x) + _edges(y)
            finite = values[np.isfinite(values)]
            vmin, vmax = np.percentile(finite, CLIP) if log and finite.size else (None, None)
            image = ax.imshow(values, origin="lower", aspect="auto", extent=extent, interpolation="nearest",
                              cmap="RdYlGn" if name == "margin_m" else "viridis", vmin=vmin, vmax=vmax)
            fig.colorbar(image, ax=ax, extend="both" if log else "neither")
            for mask, hatch in ((ds["reachable"][middle] == 0, "xx"), (ds["singular"][middle].astype(bool), "//")):
                if mask.any():
                    ax.contourf(x, y, mask.astype(float), levels=[0.5, 1.5], colors="none", hatches=[hatch])
            ax.set_xlabel(f"{dims[1]} ({unit[dims[1]]})")
            ax.set_ylabel(f"{dims[0]} ({unit[dims[0]]})")
        ax.set_title(label + (f"\n(colour clipped to the {CLIP[0]:g}–{CLIP[1]:g} % range)" if log else ""),
                     fontsize=9, y=1.0)  # placed, not moved clear of top tick labels (there are none): same bytes
    extra = ", ".join(f"{k} = {v:.3g}" for k, v in sel.items())
    fig.suptitle("Capability map" + (f" (slice {extra})" if extra else "") + "; xx: unreachable, //: singular",
                 fontsize=10)
    # fixed margins: tight_layout measures every tick label, a third of the figure's time
    fig.subplots_adjust(left=0.08, right=0.95, bottom=0.16, top=0.80, wspace=0.45)
    return fig


def _edges(v: np.ndarray) -> list[float]:
    """The outer edges of pixels centred on the values ``v`` (evenly spaced)."""
    half = 0.5 * (v[-1] - v[0]) / (len(v) - 1) if len(v) > 1 else 0.5
    return [float(v[0] - half), float(v[-1] + half)]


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
