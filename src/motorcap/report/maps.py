"""Heat maps of a capability map (slices through the first two grid axes) and the sweep's
histogram; they only read the labelled arrays."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from motorcap._io import atomic_write_bytes
from motorcap.labelled import Labelled

PANELS = (("pIp_along_per_m_s2", "log10 pI_p along u (1/(m·s²))", True),
          ("intercept_along_m", "intercept a' along u (m)", False),
          ("margin_m", "feasibility margin W - |d| (m)", False))


def map_figures(ds: Labelled, folder: Path) -> list[str]:
    """``map_heatmaps.png``: one panel per variable over the first two axes (others at their middle)."""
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
        buf = io.BytesIO()
        fig.savefig(buf, format="png", metadata={"Software": None})
        plt.close(fig)
        atomic_write_bytes(folder / "map_heatmaps.png", buf.getvalue())
        return ["map_heatmaps.png"]
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.6), squeeze=False)
    for ax, (name, label, log) in zip(axes[0], panels, strict=True):
        values = ds[name][middle]
        values = np.log10(values) if log else values
        if len(dims) == 1:
            ax.plot(ds.coords[dims[0]], values)
            ax.set_xlabel(dims[0])
        else:  # an image of the array itself: one pixel per grid point, however many points
            x, y = ds.coords[dims[1]], ds.coords[dims[0]]
            extent = _edges(x) + _edges(y)
            image = ax.imshow(values, origin="lower", aspect="auto", extent=extent, interpolation="nearest",
                              cmap="RdYlGn" if name == "margin_m" else "viridis")
            fig.colorbar(image, ax=ax)
            unreach = ds["reachable"][middle] == 0
            if unreach.any():
                ax.contourf(x, y, unreach.astype(float), levels=[0.5, 1.5], colors="none", hatches=["xx"])
            ax.set_xlabel(dims[1])
            ax.set_ylabel(dims[0])
        ax.set_title(label, fontsize=9)
    extra = ", ".join(f"{k} = {v:.3g}" for k, v in sel.items())
    fig.suptitle("Capability map" + (f" (slice {extra})" if extra else "") + "; hatched: unreachable", fontsize=10)
    # fixed margins: tight_layout measures every tick label, a third of the figure's time
    fig.subplots_adjust(left=0.07, right=0.97, bottom=0.14, top=0.84, wspace=0.35)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None})
    plt.close(fig)
    atomic_write_bytes(folder / "map_heatmaps.png", buf.getvalue())
    return ["map_heatmaps.png"]


def _edges(v: np.ndarray) -> list[float]:
    """The outer edges of pixels centred on the values ``v`` (evenly spaced)."""
    half = 0.5 * (v[-1] - v[0]) / (len(v) - 1) if len(v) > 1 else 0.5
    return [float(v[0] - half), float(v[-1] + half)]


def sweep_figure(ds: Labelled, folder: Path) -> list[str]:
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
    ax.set_title("Distribution of pI_p under the model-error distributions")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None})
    plt.close(fig)
    atomic_write_bytes(folder / "sweep_pip_histogram.png", buf.getvalue())
    return ["sweep_pip_histogram.png"]
