"""The report's figures, one per paper figure reproduced, as PNG and SVG.

Figures only read a :class:`~motorcap.study.pipeline.StudyResult` and describe what to draw
(:mod:`motorcap.report.plot`, no matplotlib: the ten figures take a few tenths of a second).
Lengths are shown in inches (the paper's unit); ρ = 1/T_mt in 1/s.  The files are the same
bytes for the same study (no dates, no software stamps).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator

import numpy as np
import pandas as pd

from motorcap.dynamics.threads import aside
from motorcap.report.plot import Axes, Band, Bars, Figure, Line, Mark, Note, Points, Rule, grid, png, svg
from motorcap.study.pipeline import StudyResult
from motorcap.units import INCH

COLORS = ("#1b9e77", "#d95f02", "#7570b3", "#e7298a", "#66a61e", "#e6ab02")
LIMITS = (-3, 4)  # a power of ten taken out of tick labels beyond 10^-3..10^4: at most about 6 characters
MICROINCH = 1e-6 * INCH  # small errors in µin: no power of ten to take out


SWEEP_COLUMNS = ["mass_error", "distance_m", "t_mt_s", "rho_per_s", "speed_m_per_s", "d_along_m"]
CLOSED_LOOP_COLUMNS = [*SWEEP_COLUMNS, "saturated", "qs_holds", "model_part_d_along_m", "servo_own_d_along_m"]


def _sweep(r: StudyResult, mode: str = "quasi-static") -> pd.DataFrame:
    """The sweep's trials of ``mode``, with the columns the figures read (the whole table has
    a hundred and more, which every boolean selection would copy)."""
    t = r.trials
    return t.loc[(t["mode"] == mode) & (t["speeds"] == "sweep"),
                 CLOSED_LOOP_COLUMNS if mode == "closed-loop" else SWEEP_COLUMNS]


def _params(r: StudyResult, axis: str = "along") -> pd.DataFrame:
    p = r.fit.params.to_pandas()
    return p[(p["axis"] == axis) & (p["mode"] == "quasi-static")]


def _panels(n: int, title: str) -> tuple[Figure, list[Axes]]:
    """``n`` panels two to a row under ``title`` (the report's fonts and tick labels)."""
    fig = grid(n, title=title, power_limits=LIMITS)
    return fig, [a for a in fig.panels if a is not None]


def _one_legend(axes: list[Axes], size: float = 7.0) -> None:
    """One legend on the first panel of what every panel shows (a band drawn on one panel only
    is in it too)."""
    seen: dict[str, Mark] = {}
    for ax in axes:
        for m in ax.labelled():
            seen.setdefault(str(getattr(m, "label", "")), m)
    axes[0].legend = (list(seen.values()), size)


def fig2_quadratic(r: StudyResult) -> Figure:
    delta, D = r.study.mass_errors[0], float(r.task.distances_m[0])
    s = _sweep(r)
    g = s[(s["mass_error"] == delta) & np.isclose(s["distance_m"], D)]
    p = _params(r)
    row = p[(p["mass_error"] == delta) & np.isclose(p["distance_m"], D)].iloc[0]
    rho = np.linspace(0, g["rho_per_s"].max() * 1.05, 200)
    ax = Axes([Points(g["rho_per_s"].to_numpy(), g["d_along_m"].to_numpy() / INCH, "^", COLORS[1], 4,
                      label="quasi-static trials"),
               Line(rho, (row["a_m"] + row["c_m_s2"] * rho**2) / INCH, COLORS[2],
                    label=f"d = a' + ρ²/pI_p,  pI_p = {row['pIp_per_m_s2'] * INCH:.4g} 1/(in·s²)"),
               Rule(row["a_m"] / INCH, label=f"intercept a' = {row['a_m'] / INCH:.3e} in")],
              f"Fig. 2: quadratic speed-accuracy curve (δ = {delta:+.1%}, D = {D / INCH:g} in)",
              xlabel="ρ = 1/T_mt (1/s)", ylabel="d along the motion (in)",
              y_power_limits=(-5, 6))  # inches as the paper's
    ax.legend = (ax.labelled(), 8.0)
    return Figure((6.0, 4.0), [ax], power_limits=LIMITS)


def fig3_ranking(r: StudyResult) -> Figure:
    rk = r.ranking
    rho = np.linspace(0, 1.0 / r.study.tmt_s[0], 200)
    a1 = Axes(title="intercepts subtracted: ranked by pI_p", xlabel="ρ (1/s)",
              ylabel="d − a' along the motion (µin)")  # µin: no power of ten over the title
    a2 = Axes(title="with intercepts", xlabel="ρ (1/s)", ylabel="d along the motion (in)")
    for i, row in rk.iterrows():
        color = COLORS[int(i) % len(COLORS)]  # type: ignore[call-overload]
        lab = f"#{row['rank_by_pIp']} {row['label']}"
        a1.add(Line(rho, row["c_m_s2"] * rho**2 / MICROINCH, color, label=lab))
        a2.add(Line(rho, (row["a_m"] + row["c_m_s2"] * rho**2) / INCH, color, label=lab))
    a1.legend = (a1.labelled(), 7.0)
    what = "robots × controllers × mass errors, each robot on its own task" if r.study.compare_robots else \
        "controllers × mass errors on the same task"
    return Figure((9.0, 3.8), [a1, a2], (1, 2), f"Fig. 3: {what} (D = {r.task.distances_m[0] / INCH:g} in)",
                  power_limits=LIMITS)


def fig_dx_vs_speed(r: StudyResult, delta: float, number: str) -> Figure:
    s = _sweep(r)
    p = _params(r)
    fig, axes = _panels(len(r.task.distances_m), f"Fig. {number}: velocity-dependent error vs speed, "
                        f"δ = {delta:+.1%}\n(velocity-independent terms subtracted, as in the paper)")
    for ax, D in zip(axes, r.task.distances_m, strict=False):
        g = s[(s["mass_error"] == delta) & np.isclose(s["distance_m"], D)]
        row = p[(p["mass_error"] == delta) & np.isclose(p["distance_m"], D)].iloc[0]
        v = g["speed_m_per_s"].to_numpy() / INCH
        rho = np.linspace(0, g["rho_per_s"].max(), 200)
        ax.add(Points(v, np.abs(g["d_along_m"].to_numpy() - row["a_m"]) / MICROINCH, "^", "red", 3,
                      label="simulation"),
               Line(rho * D / INCH, np.abs(row["c_m_s2"]) * rho**2 / MICROINCH, "blue", label="quadratic fit"))
        _measured_points(ax, r, D)
        ax.title = f"D = {D / INCH:g} in:  |c| = {abs(row['c_m_s2']) / INCH:.3e} in·s²"
        ax.xlabel, ax.ylabel = "ρ·D (in/s)", "|d − a'| along the motion (µin)"
    _one_legend(axes)
    return fig


def _measured_points(ax: Axes, r: StudyResult, D: float) -> None:
    """The real arm's trials at distance ``D`` on a Figs. 5–7 panel: |d - a'| with the measured
    fit's own intercept, and that fit's quadratic."""
    if r.measured is None:
        return
    m = r.measured.trials[np.isclose(r.measured.trials["distance_m"], D)]
    fit = r.measured.pip[np.isclose(r.measured.pip["distance_m"], D)]
    if m.empty or fit.empty:
        return
    a, c = float(fit["a_m"].iloc[0]), float(fit["c_m_s2"].iloc[0])
    rho = np.linspace(0, m["rho_per_s"].max(), 100)
    ax.add(Points(m["speed_m_per_s"].to_numpy() / INCH, np.abs(m["d_along_m"].to_numpy() - a) / MICROINCH, "*",
                  "black", 6, label="measured (real arm)"),
           Line(rho * D / INCH, abs(c) * rho**2 / MICROINCH, "black", 1.0, dash=True, label="measured fit"))


def fig8_coefficients(r: StudyResult) -> Figure:
    s = _sweep(r)
    p = _params(r)
    fig, axes = _panels(len(r.task.distances_m), "Fig. 8: quadratic coefficients against ρ for the mass errors")
    for ax, D in zip(axes, r.task.distances_m, strict=False):
        for j, delta in enumerate(r.study.mass_errors):
            g = s[(s["mass_error"] == delta) & np.isclose(s["distance_m"], D)]
            row = p[(p["mass_error"] == delta) & np.isclose(p["distance_m"], D)].iloc[0]
            ax.add(Line(g["rho_per_s"].to_numpy(), (g["d_along_m"].to_numpy() - row["a_m"]) / MICROINCH,
                        COLORS[j], label=f"δ = {delta:+.1%}: pI_p {row['pIp_per_m_s2'] * INCH:.3g} 1/(in·s²)"))
        ax.title, ax.xlabel, ax.ylabel = f"D = {D / INCH:g} in", "ρ (1/s)", "d − a' along the motion (µin)"
        ax.legend = (ax.labelled(), 7.0)
    return fig


def fig9_robot_vs_human(r: StudyResult) -> Figure:
    f = r.feasibility
    assert f is not None
    shown = [D for D in r.task.distances_m if np.isclose(f["distance_m"], D).any()]  # no empty panels
    fig, axes = _panels(len(shown), "Fig. 9: robot errors at Fitts' speeds against the human's "
                        f"(δ = {r.study.mass_errors[0]:+.1%})")
    for ax, D in zip(axes, shown, strict=False):
        g = f[np.isclose(f["distance_m"], D)]
        v = g["speed_m_per_s"].to_numpy() / INCH
        w = g["width_m"].to_numpy() / INCH
        ax.add(Points(v, g["robot_error_m"].to_numpy() / INCH, "o", "red",
                      label="robot |d| along the motion, predicted"),
               Points(v, w, "s", "blue", label="human: target width W"))
        if r.measured is not None:
            m = r.measured.trials[np.isclose(r.measured.trials["distance_m"], D)]
            m = m[np.isfinite(m["width_m"])]
            if not m.empty:
                ax.add(Points(m["speed_m_per_s"].to_numpy() / INCH, np.abs(m["d_along_m"].to_numpy()) / INCH, "*",
                              "black", 7, label="robot |d|, measured"))
        ax.add(*(Note(float(x), float(y), f"W={y:g}") for x, y in zip(v, w, strict=True)))
        ax.ylog, ax.margins = True, (0.15, 0.05)  # room for the notes inside the frame
        lo, hi = ax.limits(vertical=True)
        ax.ylim = (lo, hi * 3)
        ax.title, ax.xlabel, ax.ylabel = f"D = {D / INCH:g} in", "D/MT (in/s)", "error (in)"
    axes[0].legend = (axes[0].labelled(), 7.0)
    return fig


def fig_robot_fitts(r: StudyResult) -> Figure:
    assert r.human is not None and r.robot_fitts is not None
    fit = r.human.fits["fitts"]
    x = np.linspace(0, fit.ids_bits.max() + 1, 50)
    ax = Axes([Points(np.asarray(fit.ids_bits), r.human.conditions["mt_s"], "s", "blue", label="human (Fitts 1954)"),
               Line(x, fit.a_s + fit.b_s_per_bit * x, "blue", 1.0,
                    label=f"MT = {fit.a_s * 1e3:.1f} ms + {fit.b_s_per_bit * 1e3:.1f} ms/bit · ID")],
              "The robot's own Fitts' law next to the human's", xlabel="index of difficulty log2(2D/W) (bits)",
              ylabel="movement time (s)")
    rf = r.robot_fitts[np.isfinite(r.robot_fitts["t_min_s"])]
    for j, (D, g) in enumerate(rf.groupby("distance_m")):
        ax.add(Line(g["id_bits"].to_numpy(), g["t_min_s"].to_numpy(), COLORS[j % len(COLORS)], marker="o", size=4,
                    label=f"robot, D = {float(D) / INCH:g} in ({g['binding'].iloc[0]})"))  # type: ignore[arg-type]
    ax.legend = (ax.labelled(), 6.0)
    return Figure((6.0, 4.0), [ax], power_limits=LIMITS)


def fig_closed_loop(r: StudyResult) -> Figure:
    """Per distance: the closed-loop error, its model-error part and the servo's own error
    (the same trial with no model error), against the quasi-static line."""
    delta = r.study.mass_errors[0]
    fig, axes = _panels(len(r.task.distances_m), f"Closed loop against quasi-static (δ = {delta:+.1%}): the "
                        "model-error part is what the theory predicts")
    cl = _sweep(r, "closed-loop")
    cl = cl[cl["mass_error"] == delta]
    qs = _sweep(r)
    qs = qs[qs["mass_error"] == delta]
    for ax, D in zip(axes, r.task.distances_m, strict=False):
        c = cl[np.isclose(cl["distance_m"], D)]
        q = qs[np.isclose(qs["distance_m"], D)]
        sat = c["saturated"].astype(bool)
        bad = c[~c["qs_holds"].astype(bool) & ~sat]
        if sat.any():
            ax.add(Band(float(c["t_mt_s"].min()), float(c.loc[sat, "t_mt_s"].max()),
                        label="torque saturation (off scale)"))
        ax.add(Line(q["t_mt_s"].to_numpy(), q["d_along_m"].to_numpy() / INCH, "blue", label="quasi-static (theory)"),
               Points(c["t_mt_s"].to_numpy(), c["d_along_m"].to_numpy() / INCH, ".", "red", 3, label="closed loop"),
               Points(c["t_mt_s"].to_numpy(), c["model_part_d_along_m"].to_numpy() / INCH, ".", COLORS[0], 3,
                      label="its model-error part"),
               Points(c["t_mt_s"].to_numpy(), c["servo_own_d_along_m"].to_numpy() / INCH, ".", "grey", 2,
                      label="servo's own error (no model error)"),
               Points(bad["t_mt_s"].to_numpy(), bad["model_part_d_along_m"].to_numpy() / INCH, "x", "black", 4,
                      label="model-error part off > 5 %"))
        if r.measured is not None:
            m = r.measured.trials[np.isclose(r.measured.trials["distance_m"], D)]
            ax.add(Points(m["t_mt_s"].to_numpy(), m["d_along_m"].to_numpy() / INCH, "*", "black", 6,
                          label="measured (real arm)"))
        measured = (r.measured.trials.loc[np.isclose(r.measured.trials["distance_m"], D), "d_along_m"]
                    if r.measured is not None else [])
        shown = np.r_[q["d_along_m"], c.loc[~sat, "d_along_m"], c.loc[~sat, "servo_own_d_along_m"], measured] / INCH
        shown = shown[np.isfinite(shown)]
        lo, hi = (shown.min(), shown.max()) if shown.size else (-1.0, 1.0)
        pad = 0.1 * (hi - lo + 1e-12)
        ax.ylim = (float(lo - pad), float(hi + pad))
        ax.title, ax.xlabel, ax.ylabel = f"D = {D / INCH:g} in", "T_mt (s)", "d along the motion (in)"
    _one_legend(axes, 6.0)
    return fig


TORNADO_UNITS = {"relative": (0.01, "1 %"), "length": (1e-3, "1 mm"), "offset": (1e-3, "1 mrad")}


def fig_budget_tornado(r: StudyResult, bars: int = 10) -> Figure:
    """Per distance, at its tightest human condition: the error along the motion that a small error
    of each model parameter causes (1 % of a link's mass or inertia tensor or of all of them, 1 mm
    of a link length, 1 mrad of a joint offset, 1 % of a joint's friction), largest first."""
    b = r.budget
    assert b is not None
    mass = b[b["parameter"] == "all link masses and inertias"]
    tight = mass.loc[mass.groupby("distance_m")["budget_paper"].idxmin()]
    fig, axes = _panels(len(tight), "Which model errors matter: the error at G each one causes,\n"
                        "at each distance's tightest condition")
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
        at = np.arange(order.size, dtype=float)
        ax.add(Bars(at, np.full(order.size, floor), um - floor, COLORS[0]),
               Rule(w_um, vertical=True, color="red", label="the width W"))
        ax.yticks = (at, [labels[i] for i in order], 6.0)
        ax.xlog = True
        ax.xlim = (floor, 2 * max(float(um.max()), w_um) if um.size else 2 * w_um)  # the W line inside
        ax.xlabel = "|d| along the motion (µm);\ndashed: the width W"
        ax.title = (f"D = {cond['distance_m'] / INCH:g} in, W = {cond['width_m'] / INCH:g} in, "
                    f"MT = {cond['mt_s']:.3g} s")
        ax.title_size = 8.0
    return fig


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


def figure_bytes(fig: Figure, formats: tuple[str, ...] = ("png",)) -> dict[str, bytes]:
    """The figure as files of ``formats`` (``"png"``, ``"svg"``): their bytes."""
    draw = {"png": png, "svg": svg}
    return {ext: draw[ext](fig).data for ext in formats}


def render_figures(figures: dict[str, Callable[[], Figure]],
                   formats: tuple[str, ...] = ("png",)) -> Iterator[tuple[str, dict[str, bytes]]]:
    """``(stem, {"png": ..., "svg": ...})`` of every figure in ``formats``, each as it is drawn
    (not in report order).  Beside an idle core a forked process (:func:`aside`: drawing holds
    the GIL) draws figures too: each process claims the next figure not yet taken from a counter
    they share, so neither waits while the other has more to draw; each figure is drawn exactly
    as it would be here, so the files are the same bytes."""
    import multiprocessing as mp

    stems = list(figures)
    taken = mp.get_context("fork").Value("i", 0) if len(stems) >= 2 and "fork" in mp.get_all_start_methods() \
        else None

    def claim() -> str | None:
        assert taken is not None
        with taken.get_lock():
            k = taken.value
            taken.value = k + 1
        return stems[k] if k < len(stems) else None

    def draw(stem: str) -> dict[str, bytes]:
        return figure_bytes(figures[stem](), formats)

    def theirs() -> dict[str, dict[str, bytes]]:
        out = {}
        while (stem := claim()) is not None:
            out[stem] = draw(stem)
        return out

    there = aside(theirs) if taken is not None else None
    if there is None:
        yield from ((name, draw(name)) for name in stems)
        return
    try:
        while (stem := claim()) is not None:
            yield stem, draw(stem)
        yield from there.result().items()
    finally:
        there.close()
