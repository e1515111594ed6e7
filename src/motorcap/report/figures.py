"""The report's figures, one per paper figure reproduced, as PNG and SVG.

Figures only read a :class:`~motorcap.study.pipeline.StudyResult`.  Lengths are shown in
inches (the paper's unit); ρ = 1/T_mt in 1/s.  Output is deterministic (fixed SVG
hash salt, no dates in metadata).
"""

from __future__ import annotations

import io
import multiprocessing as mp
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from motorcap.dynamics.threads import threads_deserved
from motorcap.study.pipeline import StudyResult
from motorcap.units import INCH

plt.rcParams.update({"svg.hashsalt": "motorcap", "figure.dpi": 100, "savefig.dpi": 110, "font.size": 9,
                     "axes.grid": True, "grid.alpha": 0.3,
                     "axes.formatter.limits": (-3, 4),  # tick labels of at most about 6 characters
                     "axes.titley": 1.0})  # titles placed, not moved clear of top labels (none here): a sixth quicker
COLORS = ("#1b9e77", "#d95f02", "#7570b3", "#e7298a", "#66a61e", "#e6ab02")


MICROINCH = 1e-6 * INCH  # small errors in µin: no offset label ("1e−5") to collide with a title

def _sweep(r: StudyResult, mode: str = "quasi-static") -> pd.DataFrame:
    t = r.trials
    return t[(t["mode"] == mode) & (t["speeds"] == "sweep")]


def _params(r: StudyResult, axis: str = "along") -> pd.DataFrame:
    p = r.fit.params.to_pandas()
    return p[(p["axis"] == axis) & (p["mode"] == "quasi-static")]


def _grid(n: int) -> tuple[Figure, np.ndarray]:
    cols = 2 if n > 1 else 1
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(8, 3.0 * rows), squeeze=False)
    for ax in axes.ravel()[n:]:
        ax.set_visible(False)
    return fig, axes.ravel()


def fig2_quadratic(r: StudyResult) -> Figure:
    delta, D = r.study.mass_errors[0], float(r.task.distances_m[0])
    s = _sweep(r)
    g = s[(s["mass_error"] == delta) & np.isclose(s["distance_m"], D)]
    p = _params(r)
    row = p[(p["mass_error"] == delta) & np.isclose(p["distance_m"], D)].iloc[0]
    rho = np.linspace(0, g["rho_per_s"].max() * 1.05, 200)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(g["rho_per_s"], g["d_along_m"] / INCH, "^", color=COLORS[1], ms=4, label="quasi-static trials")
    ax.plot(rho, (row["a_m"] + row["c_m_s2"] * rho**2) / INCH, color=COLORS[2],
            label=f"d = a' + ρ²/pI_p,  pI_p = {row['pIp_per_m_s2'] * INCH:.4g} 1/(in·s²)")
    ax.axhline(row["a_m"] / INCH, color="0.5", ls="--", lw=1, label=f"intercept a' = {row['a_m'] / INCH:.3e} in")
    ax.set_xlabel("ρ = 1/T_mt (1/s)")
    ax.set_ylabel("d along the motion (in)")
    ax.set_title(f"Fig. 2: quadratic speed-accuracy curve (δ = {delta:+.1%}, D = {D / INCH:g} in)")
    ax.legend(fontsize=8)
    ax.ticklabel_format(axis="y", scilimits=(-5, 6))  # inches as the paper's, no offset under the title
    _fixed_layout(fig, left_in=1.1)  # room for tick labels such as 0.00012
    return fig


def fig3_ranking(r: StudyResult) -> Figure:
    rk = r.ranking
    rho = np.linspace(0, 1.0 / r.study.tmt_s[0], 200)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.8))
    for i, row in rk.iterrows():
        color = COLORS[int(i) % len(COLORS)]  # type: ignore[call-overload]
        lab = f"#{row['rank_by_pIp']} {row['label']}"
        a1.plot(rho, row["c_m_s2"] * rho**2 / MICROINCH, color=color, label=lab)
        a2.plot(rho, (row["a_m"] + row["c_m_s2"] * rho**2) / INCH, color=color, label=lab)
    a1.set_title("intercepts subtracted: ranked by pI_p")
    a2.set_title("with intercepts")
    a1.set_ylabel("d − a' along the motion (µin)")  # µin: no offset label to run into the title
    a2.set_ylabel("d along the motion (in)")
    for ax in (a1, a2):
        ax.set_xlabel("ρ (1/s)")
    a1.legend(fontsize=7)
    what = "robots × controllers × mass errors, each robot on its own task" if r.study.compare_robots else \
        "controllers × mass errors on the same task"
    fig.suptitle(f"Fig. 3: {what} (D = {r.task.distances_m[0] / INCH:g} in)")
    _fixed_layout(fig, 1)
    return fig


def _sparse_log_minor(axis: Any) -> None:
    """Minor ticks at 2 and 5 of each decade on a log axis spanning more than two decades (the
    default's eight a decade are unlabelled there, and each tick costs its figure time to make
    and draw); narrower axes keep the default, whose minor ticks carry the labels."""
    from matplotlib.ticker import LogLocator

    lo, hi = sorted(axis.get_view_interval())
    if lo > 0 and hi / lo > 100.0:
        axis.set_minor_locator(LogLocator(base=10.0, subs=(2.0, 5.0)))


def _fixed_layout(fig: Figure, title_lines: int = 0, left_in: float = 0.95, wgap: float = 0.85,
                  bottom: float = 0.5) -> Figure:
    """Margins and gaps in inches, set without drawing the figure (``tight_layout`` draws it
    once more to measure them: a third of its time).  ``title_lines`` of figure title above the
    panels; ``tests/test_report_layout.py`` checks that nothing collides or is cut."""
    w, h = fig.get_size_inches()
    spec = fig.axes[0].get_subplotspec()
    rows, cols = spec.get_gridspec().get_geometry() if spec is not None else (1, 1)
    top, right, hgap = 0.3 + 0.2 * title_lines + 0.1, 0.15, 0.75 + (bottom - 0.5)
    axes_w = (w - left_in - right - (cols - 1) * wgap) / cols
    axes_h = (h - top - bottom - (rows - 1) * hgap) / rows
    fig.subplots_adjust(left=left_in / w, right=1 - right / w, bottom=bottom / h, top=1 - top / h,
                        wspace=wgap / axes_w, hspace=hgap / axes_h)
    return fig


def _finish(fig: Figure, legend_axes: Any, title: str, legend_size: int = 7) -> Figure:
    """One legend on ``legend_axes`` of what every panel shows (a band drawn on one panel only
    is in it too), the figure's title, a tight layout."""
    handles: dict[str, Any] = {}
    for ax in fig.axes:
        for h, label in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(label, h)
    legend_axes.legend(list(handles.values()), list(handles), fontsize=legend_size)
    fig.suptitle(title)
    return _fixed_layout(fig, title.count("\n") + 1)


def fig_dx_vs_speed(r: StudyResult, delta: float, number: str) -> Figure:
    s = _sweep(r)
    p = _params(r)
    fig, axes = _grid(len(r.task.distances_m))
    for ax, D in zip(axes, r.task.distances_m, strict=False):
        g = s[(s["mass_error"] == delta) & np.isclose(s["distance_m"], D)]
        row = p[(p["mass_error"] == delta) & np.isclose(p["distance_m"], D)].iloc[0]
        v = g["speed_m_per_s"].to_numpy() / INCH
        ax.plot(v, np.abs(g["d_along_m"] - row["a_m"]) / MICROINCH, "^", color="red", ms=3, label="simulation")
        rho = np.linspace(0, g["rho_per_s"].max(), 200)
        ax.plot(rho * D / INCH, np.abs(row["c_m_s2"]) * rho**2 / MICROINCH, color="blue", label="quadratic fit")
        _measured_points(ax, r, D)
        ax.set_title(f"D = {D / INCH:g} in:  |c| = {abs(row['c_m_s2']) / INCH:.3e} in·s²")
        ax.set_xlabel("ρ·D (in/s)")
        ax.set_ylabel("|d − a'| along the motion (µin)")
    return _finish(fig, axes[0], f"Fig. {number}: velocity-dependent error vs speed, δ = {delta:+.1%}\n"
                   "(velocity-independent terms subtracted, as in the paper)")


def _measured_points(ax: Any, r: StudyResult, D: float) -> None:
    """The real arm's trials at distance ``D`` on a Figs. 5–7 panel: |d - a'| with the measured
    fit's own intercept, and that fit's quadratic."""
    if r.measured is None:
        return
    m = r.measured.trials[np.isclose(r.measured.trials["distance_m"], D)]
    fit = r.measured.pip[np.isclose(r.measured.pip["distance_m"], D)]
    if m.empty or fit.empty:
        return
    a, c = float(fit["a_m"].iloc[0]), float(fit["c_m_s2"].iloc[0])
    ax.plot(m["speed_m_per_s"] / INCH, np.abs(m["d_along_m"] - a) / MICROINCH, "*", color="black", ms=6,
            label="measured (real arm)")
    rho = np.linspace(0, m["rho_per_s"].max(), 100)
    ax.plot(rho * D / INCH, abs(c) * rho**2 / MICROINCH, "--", color="black", lw=1, label="measured fit")


def fig8_coefficients(r: StudyResult) -> Figure:
    s = _sweep(r)
    p = _params(r)
    fig, axes = _grid(len(r.task.distances_m))
    for ax, D in zip(axes, r.task.distances_m, strict=False):
        for j, delta in enumerate(r.study.mass_errors):
            g = s[(s["mass_error"] == delta) & np.isclose(s["distance_m"], D)]
            row = p[(p["mass_error"] == delta) & np.isclose(p["distance_m"], D)].iloc[0]
            ax.plot(g["rho_per_s"], (g["d_along_m"] - row["a_m"]) / MICROINCH, "-", color=COLORS[j],
                    label=f"δ = {delta:+.1%}: pI_p {row['pIp_per_m_s2'] * INCH:.3g} 1/(in·s²)")
        ax.set_title(f"D = {D / INCH:g} in")
        ax.set_xlabel("ρ (1/s)")
        ax.set_ylabel("d − a' along the motion (µin)")
        ax.legend(fontsize=7)
    fig.suptitle("Fig. 8: quadratic coefficients against ρ for the mass errors")
    _fixed_layout(fig, 1)
    return fig


def fig9_robot_vs_human(r: StudyResult) -> Figure:
    f = r.feasibility
    assert f is not None
    shown = [D for D in r.task.distances_m if np.isclose(f["distance_m"], D).any()]  # no empty panels
    fig, axes = _grid(len(shown))
    for ax in axes[len(shown):]:
        ax.set_visible(False)
    for ax, D in zip(axes, shown, strict=False):
        g = f[np.isclose(f["distance_m"], D)]
        v = g["speed_m_per_s"].to_numpy() / INCH
        ax.semilogy(v, g["robot_error_m"] / INCH, "o", color="red", label="robot |d| along the motion, predicted")
        ax.semilogy(v, g["width_m"] / INCH, "s", color="blue", label="human: target width W")
        if r.measured is not None:
            m = r.measured.trials[np.isclose(r.measured.trials["distance_m"], D)]
            m = m[np.isfinite(m["width_m"])]
            if not m.empty:
                ax.semilogy(m["speed_m_per_s"] / INCH, np.abs(m["d_along_m"]) / INCH, "*", color="black", ms=7,
                            label="robot |d|, measured")
        for x, w in zip(v, g["width_m"] / INCH, strict=True):
            ax.annotate(f"W={w:g}", (x, w), textcoords="offset points", xytext=(4, 4), fontsize=6)
        ax.margins(x=0.15)  # room for the labels inside the frame
        lo, hi = ax.get_ylim()
        ax.set_ylim(lo, hi * 3)
        _sparse_log_minor(ax.yaxis)
        ax.set_title(f"D = {D / INCH:g} in")
        ax.set_xlabel("D/MT (in/s)")
        ax.set_ylabel("error (in)")
    axes[0].legend(fontsize=7)
    fig.suptitle(f"Fig. 9: robot errors at Fitts' speeds against the human's (δ = {r.study.mass_errors[0]:+.1%})")
    _fixed_layout(fig, 1)
    return fig


def fig_robot_fitts(r: StudyResult) -> Figure:
    fig, ax = plt.subplots(figsize=(6, 4))
    assert r.human is not None and r.robot_fitts is not None
    fit = r.human.fits["fitts"]
    ax.plot(fit.ids_bits, r.human.conditions["mt_s"], "s", color="blue", label="human (Fitts 1954)")
    x = np.linspace(0, fit.ids_bits.max() + 1, 50)
    ax.plot(x, fit.a_s + fit.b_s_per_bit * x, color="blue", lw=1,
            label=f"MT = {fit.a_s * 1e3:.1f} ms + {fit.b_s_per_bit * 1e3:.1f} ms/bit · ID")
    rf = r.robot_fitts[np.isfinite(r.robot_fitts["t_min_s"])]
    for j, (D, g) in enumerate(rf.groupby("distance_m")):
        ax.plot(g["id_bits"], g["t_min_s"], "o-", color=COLORS[j % len(COLORS)], ms=4,
                label=f"robot, D = {float(D) / INCH:g} in ({g['binding'].iloc[0]})")  # type: ignore[arg-type]
    ax.set_xlabel("index of difficulty log2(2D/W) (bits)")
    ax.set_ylabel("movement time (s)")
    ax.set_title("The robot's own Fitts' law next to the human's")
    ax.legend(fontsize=6)
    _fixed_layout(fig)
    return fig


def fig_closed_loop(r: StudyResult) -> Figure:
    """Per distance: the closed-loop error, its model-error part and the servo's own error
    (the same trial with no model error), against the quasi-static line."""
    t = r.trials
    delta = r.study.mass_errors[0]
    fig, axes = _grid(len(r.task.distances_m))
    cl = t[(t["mode"] == "closed-loop") & (t["mass_error"] == delta)]
    qs = _sweep(r)
    qs = qs[qs["mass_error"] == delta]
    for ax, D in zip(axes, r.task.distances_m, strict=False):
        c = cl[np.isclose(cl["distance_m"], D)]
        q = qs[np.isclose(qs["distance_m"], D)]
        ax.plot(q["t_mt_s"], q["d_along_m"] / INCH, "-", color="blue", label="quasi-static (theory)")
        ax.plot(c["t_mt_s"], c["d_along_m"] / INCH, ".", color="red", ms=3, label="closed loop")
        ax.plot(c["t_mt_s"], c["model_part_d_along_m"] / INCH, ".", color=COLORS[0], ms=3,
                label="its model-error part")
        ax.plot(c["t_mt_s"], c["servo_own_d_along_m"] / INCH, ".", color="grey", ms=2,
                label="servo's own error (no model error)")
        sat = c["saturated"].astype(bool)
        bad = c[~c["qs_holds"].astype(bool) & ~sat]
        ax.plot(bad["t_mt_s"], bad["model_part_d_along_m"] / INCH, "x", color="black", ms=4,
                label="model-error part off > 5 %")
        if r.measured is not None:
            m = r.measured.trials[np.isclose(r.measured.trials["distance_m"], D)]
            ax.plot(m["t_mt_s"], m["d_along_m"] / INCH, "*", color="black", ms=6, label="measured (real arm)")
        measured = (r.measured.trials.loc[np.isclose(r.measured.trials["distance_m"], D), "d_along_m"]
                    if r.measured is not None else [])
        shown = np.r_[q["d_along_m"], c.loc[~sat, "d_along_m"], c.loc[~sat, "servo_own_d_along_m"], measured] / INCH
        shown = shown[np.isfinite(shown)]
        lo, hi = (shown.min(), shown.max()) if shown.size else (-1.0, 1.0)
        pad = 0.1 * (hi - lo + 1e-12)
        ax.set_ylim(lo - pad, hi + pad)
        if sat.any():
            ax.axvspan(c["t_mt_s"].min(), c.loc[sat, "t_mt_s"].max(), color="orange", alpha=0.2,
                       label="torque saturation (off scale)")
        ax.set_title(f"D = {D / INCH:g} in")
        ax.set_xlabel("T_mt (s)")
        ax.set_ylabel("d along the motion (in)")
    return _finish(fig, axes[0], f"Closed loop against quasi-static (δ = {delta:+.1%}): the model-error part is "
                   "what the theory predicts", legend_size=6)


TORNADO_UNITS = {"relative": (0.01, "1 %"), "length": (1e-3, "1 mm"), "offset": (1e-3, "1 mrad")}


def fig_budget_tornado(r: StudyResult, bars: int = 10) -> Figure:
    """Per distance, at its tightest human condition: the error along the motion that a small error
    of each model parameter causes (1 % of a link's mass or inertia tensor or of all of them, 1 mm
    of a link length, 1 mrad of a joint offset, 1 % of a joint's friction), largest first."""
    b = r.budget
    assert b is not None
    mass = b[b["parameter"] == "all link masses and inertias"]
    tight = mass.loc[mass.groupby("distance_m")["budget_paper"].idxmin()]
    fig, axes = _grid(len(tight))
    for ax in axes[len(tight):]:
        ax.set_visible(False)
    friction = {j.name: (j.viscous, max(j.coulomb_pos, -j.coulomb_neg)) for j in r.robot.joints}
    for ax, (_, cond) in zip(axes, tight.iterrows(), strict=False):
        g = b[(b["distance_m"] == cond["distance_m"]) & (b["width_m"] == cond["width_m"])
              & (b["mt_s"] == cond["mt_s"])]
        labels, values = [], []
        for row in g.itertuples():
            name = str(row.parameter)
            if row.kind == "relative":
                step, unit = TORNADO_UNITS["relative"]
            elif name.startswith("length"):
                step, unit = TORNADO_UNITS["length"]
            elif name.startswith("offset"):
                step, unit = TORNADO_UNITS["offset"]
            elif name.startswith(("viscous", "Coulomb")):
                joint = name.split(" of ")[-1]
                step = 0.01 * friction[joint][0 if name.startswith("viscous") else 1]
                unit = "1 %"
            else:
                continue
            value = abs(float(row.sensitivity_m_per_unit)) * step
            if value > 0:
                labels.append(f"{name} ({unit})")
                values.append(value)
        order = np.argsort(values)[::-1][:bars][::-1]
        um = np.array(values)[order] * 1e6
        w_um = cond["width_m"] * 1e6
        floor = min(float(um.min()), w_um) / 3 if um.size else w_um / 3  # log axis: bars from here
        ax.barh(np.arange(order.size), um - floor, left=floor, color=COLORS[0])
        ax.set_yticks(np.arange(order.size), [labels[i] for i in order], fontsize=6)
        ax.axvline(w_um, color="red", ls="--", lw=1, label="the width W")
        ax.set_xscale("log")
        ax.set_xlim(floor, 2 * max(float(um.max()), w_um) if um.size else 2 * w_um)  # the W line inside
        _sparse_log_minor(ax.xaxis)
        ax.set_xlabel("|d| along the motion (µm);\ndashed: the width W")
        ax.set_title(f"D = {cond['distance_m'] / INCH:g} in, W = {cond['width_m'] / INCH:g} in, "
                     f"MT = {cond['mt_s']:.3g} s", fontsize=8)
    fig.suptitle("Which model errors matter: the error at G each one causes,\nat each distance's tightest condition")
    names = [t.get_text() for ax in axes for t in ax.get_yticklabels()]
    left = 1.05 * _text_width_in(names, 6) + 0.3  # the longest parameter name (measured alone), the ticks
    return _fixed_layout(fig, 2, left_in=left, wgap=left + 0.25, bottom=0.65)


def _text_width_in(texts: list[str], size: float) -> float:
    """The width of the widest of ``texts`` at ``size`` points, in inches (the font's own metrics,
    no figure drawn)."""
    from matplotlib.font_manager import FontProperties
    from matplotlib.textpath import text_to_path

    prop = FontProperties(size=size)
    return max((text_to_path.get_text_width_height_descent(t, prop, ismath=False)[0] for t in texts),
               default=0.0) / 72.0


def all_figures(r: StudyResult) -> dict[str, Callable[[], Figure]]:
    """Figure builders by file stem, in report order (those the data allow)."""
    figs: dict[str, Callable[[], Figure]] = {"fig2_quadratic": lambda: fig2_quadratic(r),
                                             "fig3_ranking": lambda: fig3_ranking(r)}
    def dx_figure(delta: float, number: str) -> Callable[[], Figure]:
        return lambda: fig_dx_vs_speed(r, delta, number)

    for i, delta in enumerate(r.study.mass_errors):
        number = str(5 + i) if i < 3 else f"5-7 ({i + 1})"
        figs[f"fig{5 + i}_dx_vs_speed_{abs(delta) * 100:g}pct"] = dx_figure(delta, number)
    figs["fig8_quadratic_coefficients"] = lambda: fig8_coefficients(r)
    if r.feasibility is not None:
        figs["fig9_robot_vs_human"] = lambda: fig9_robot_vs_human(r)
    if r.budget is not None and not r.budget.empty:
        figs["model_budget_tornado"] = lambda: fig_budget_tornado(r)
    if r.robot_fitts is not None and r.human is not None:
        figs["robot_fitts_law"] = lambda: fig_robot_fitts(r)
    if (r.trials["mode"] == "closed-loop").any():
        figs["closed_loop_vs_quasi_static"] = lambda: fig_closed_loop(r)
    return figs


FORMATS = {"png": {"Software": None}, "svg": {"Date": None, "Creator": None}}  # and their metadata left out


def figure_bytes(fig: Figure, formats: tuple[str, ...] = ("png",)) -> dict[str, bytes]:
    """The figure as files of ``formats`` (PNG, SVG: their bytes, no date or software stamp), then
    closed.  Saved as laid out by its builder (fixed margins): a tight bounding box would lay
    every text out once more per file, a third of the report's drawing time."""
    out: dict[str, bytes] = {}
    for ext in formats:
        meta = FORMATS[ext]
        buf = io.BytesIO()
        fig.savefig(buf, format=ext, metadata=meta)
        out[ext] = buf.getvalue()
    plt.close(fig)
    return out


_PENDING: dict[str, Callable[[], Figure]] = {}  # the figures a forked renderer draws
_PENDING_FORMATS: list[tuple[str, ...]] = [("png",)]


def _render(stem: str) -> tuple[str, dict[str, bytes]]:
    return stem, figure_bytes(_PENDING[stem](), _PENDING_FORMATS[0])


def render_figures(figures: dict[str, Callable[[], Figure]],
                   formats: tuple[str, ...] = ("png",)) -> Iterator[tuple[str, dict[str, bytes]]]:
    """``(stem, {"png": ..., "svg": ...})`` of every figure in ``formats``, in order.  Beside idle cores the
    figures are drawn in forked processes (matplotlib holds the GIL: threads would not help);
    each is drawn exactly as it would be here, so the files are the same bytes."""
    workers = threads_deserved(len(figures), seconds_each=0.3) if "fork" in mp.get_all_start_methods() else 1
    if workers == 1:
        for stem, build in figures.items():
            yield stem, figure_bytes(build(), formats)
        return
    _PENDING.clear()
    _PENDING.update(figures)
    _PENDING_FORMATS[0] = formats
    try:
        with ProcessPoolExecutor(workers, mp_context=mp.get_context("fork")) as pool:
            yield from pool.map(_render, list(figures))
    finally:
        _PENDING.clear()
