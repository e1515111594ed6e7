"""The report's figures read right: no title, axis label or offset text of a panel runs into
another, annotations (Fig. 9's W= labels) stay inside their panel, and everything drawn lies on
the canvas (the files are saved as laid out, without a tight bounding box to grow it)."""

from __future__ import annotations

import itertools

import matplotlib

matplotlib.use("Agg")

import pytest

from motorcap.report import figures as F


def _texts(fig):
    """(what, bbox) of the texts a reader reads: titles, axis labels, offset texts, annotations."""
    renderer = fig.canvas.get_renderer()
    out = []
    for t in fig.texts:
        if t.get_text():
            out.append(("figure title", t.get_window_extent(renderer)))
    for i, ax in enumerate(fig.axes):
        if not ax.get_visible():
            continue
        for what, t in (("title", ax.title), ("x label", ax.xaxis.label), ("y label", ax.yaxis.label),
                        ("x offset", ax.xaxis.get_offset_text()), ("y offset", ax.yaxis.get_offset_text())):
            if t.get_text() and t.get_visible():
                out.append((f"panel {i} {what}", t.get_window_extent(renderer)))
        for child in ax.texts:
            if child.get_text():
                out.append((f"panel {i} annotation {child.get_text()!r}", child.get_window_extent(renderer)))
    return out


def _inside_canvas(fig, what: str) -> None:
    drawn = fig.get_tightbbox(fig.canvas.get_renderer())  # inches: everything drawn, ticks and colour bars
    size = fig.get_size_inches()
    assert drawn.x0 >= -0.01 and drawn.y0 >= -0.01 and drawn.x1 <= size[0] + 0.01 and drawn.y1 <= size[1] + 0.01, \
        f"{what}: something drawn is cut at the figure's edge ({drawn} in a {size} in figure)"


@pytest.mark.parametrize("stem", ["fig2_quadratic", "fig3_ranking", "fig5_dx_vs_speed_1pct",
                                  "fig8_quadratic_coefficients", "fig9_robot_vs_human", "model_budget_tornado",
                                  "robot_fitts_law", "closed_loop_vs_quasi_static"])
def test_figure_texts_do_not_collide(quick_result, stem):
    fig = F.all_figures(quick_result)[stem]()
    fig.canvas.draw()
    _inside_canvas(fig, stem)
    texts = _texts(fig)
    assert texts
    headings = [(w, b) for w, b in texts if "annotation" not in w]
    for (wa, a), (wb, b) in itertools.combinations(headings, 2):
        assert not a.padded(4).overlaps(b.padded(4)), f"{stem}: {wa} runs into {wb}"  # 8 px apart at least
    for ax in fig.axes:  # annotations (the W= labels of Fig. 9) inside their panel
        frame = ax.get_window_extent()
        for child in ax.texts:
            box = child.get_window_extent()
            assert frame.x0 <= box.x0 and box.x1 <= frame.x1 + 1 and box.y1 <= frame.y1 + 1, \
                f"{stem}: {child.get_text()!r} is cut by the panel frame"
    matplotlib.pyplot.close(fig)


@pytest.fixture(scope="module")
def map_and_sweep(tmp_path_factory):
    """A joint map with a task (singular and unreachable points in it) and a small sweep, through the
    CLI; the arrays their figures were drawn from."""
    from motorcap.cli import main
    from motorcap.cli.commands import chunked, sweep

    seen = []
    folder = tmp_path_factory.mktemp("layout")
    with pytest.MonkeyPatch.context() as mp:
        for module, name in ((chunked, "map_figures"), (sweep, "sweep_figure")):
            real = getattr(module, name)
            mp.setattr(module, name, lambda ds, out, real=real: seen.append(ds) or real(ds, out))
        assert main(["map", "puma560", "--joints=j2=-1.5:1.5:21,j3=-3:-0.5:21", "--task", "2,0.25,0.5",
                     "--out", str(folder / "m")]) == 0
        assert main(["sweep", "puma560", "--samples", "200", "--out", str(folder / "s")]) == 0
    return seen


def test_the_sweeps_texts_lie_inside_the_figure(map_and_sweep):
    """Saved as drawn (fixed margins): everything drawn, tick labels included, inside the canvas,
    and the headings apart."""
    from motorcap.report.maps import sweep_histogram

    fig = sweep_histogram(map_and_sweep[1])
    fig.canvas.draw()
    _inside_canvas(fig, "sweep")
    headings = [(w, b) for w, b in _texts(fig) if "annotation" not in w]
    for (wa, a), (wb, b) in itertools.combinations(headings, 2):
        assert not a.padded(4).overlaps(b.padded(4)), f"sweep: {wa} runs into {wb}"
    matplotlib.pyplot.close(fig)


def test_the_maps_texts_lie_inside_the_figure_and_apart(map_and_sweep):
    """The map's heat maps (drawn by :mod:`motorcap.report.raster`, three panels with a task):
    every text inside the canvas and at least 2 px from every other."""
    from motorcap.report.maps import map_figure
    from tests.test_raster import assert_texts_apart_and_inside

    drawn = map_figure(map_and_sweep[0])
    assert_texts_apart_and_inside(drawn)
    assert sum("(rad)" in t for t, _ in drawn.texts) == 6  # x and y label of each of the three panels
