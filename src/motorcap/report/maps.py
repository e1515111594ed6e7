"""Heat maps of a capability map (slices through the first two grid axes) and the sweep's
histogram; they only read the datasets."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np

from motorcap._io import atomic_write_bytes

PANELS = (("pIp_along_per_m_s2", "log10 pI_p along u (1/(m·s²))", True),
          ("intercept_along_m", "intercept a' along u (m)", False),
          ("margin_m", "feasibility margin W - |d| (m)", False))


def map_figures(ds: Any, folder: Path) -> list[str]:
    """``map_heatmaps.png``: one panel per variable over the first two axes (others at their middle)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    dims = [d for d in ds["pIp_along_per_m_s2"].dims]
    sel = {d: ds[d].values[len(ds[d]) // 2] for d in dims[2:]}
    panels = [p for p in PANELS if not np.all(np.isnan(ds[p[0]].values))]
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
        da = ds[name].sel(sel) if sel else ds[name]
        values = np.log10(da.values) if log else da.values
        if len(dims) == 1:
            ax.plot(ds[dims[0]].values, values)
            ax.set_xlabel(dims[0])
        else:
            mesh = ax.pcolormesh(ds[dims[1]].values, ds[dims[0]].values, values, shading="auto",
                                 cmap="RdYlGn" if name == "margin_m" else "viridis")
            fig.colorbar(mesh, ax=ax)
            unreach = ds["reachable"].sel(sel).values == 0 if sel else ds["reachable"].values == 0
            if unreach.any():
                ax.contourf(ds[dims[1]].values, ds[dims[0]].values, unreach.astype(float), levels=[0.5, 1.5],
                            colors="none", hatches=["xx"])
            ax.set_xlabel(dims[1])
            ax.set_ylabel(dims[0])
        ax.set_title(label, fontsize=9)
    extra = ", ".join(f"{k} = {v:.3g}" for k, v in sel.items())
    fig.suptitle("Capability map" + (f" (slice {extra})" if extra else "") + "; hatched: unreachable", fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None})
    plt.close(fig)
    atomic_write_bytes(folder / "map_heatmaps.png", buf.getvalue())
    return ["map_heatmaps.png"]


def sweep_figure(ds: Any, folder: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.6))
    for D in ds["distance_m"].values:
        x = ds["pIp_along_per_m_s2"].sel(distance_m=D).values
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
