"""Every figure motorcap writes reads right: no text (title, axis or tick label, power of ten,
legend entry, note) runs into another or off the canvas, notes (Fig. 9's W= labels) stay inside
their panel, every panel shows data, and the PNG and the SVG are the same layout."""

from __future__ import annotations

import pytest

from motorcap.report import figures as F
from motorcap.report.plot import Line, Points, png, svg
from tests.test_plot import assert_texts_apart_and_inside

STEMS = ["fig2_quadratic", "fig3_ranking", "fig5_dx_vs_speed_1pct", "fig6_dx_vs_speed_0.6pct",
         "fig7_dx_vs_speed_0.2pct", "fig8_quadratic_coefficients", "fig9_robot_vs_human", "model_budget_tornado",
         "robot_fitts_law", "closed_loop_vs_quasi_static"]


@pytest.mark.parametrize("stem", STEMS)
def test_figure_texts_do_not_collide(quick_result, stem):
    fig = F.all_figures(quick_result)[stem]()
    drawn = png(fig)
    assert_texts_apart_and_inside(drawn)
    assert svg(fig).texts == drawn.texts  # one layout for both files
    panels = [p for p in fig.panels if p is not None]
    assert len(drawn.panels) == len(panels)
    for ax, (x0, y0, x1, _) in zip(panels, drawn.panels, strict=True):
        assert any(isinstance(m, Line | Points) and len(m.x) for m in ax.marks) or stem == "model_budget_tornado", \
            f"{stem}: an empty panel ({ax.title})"
        if ax.title:
            box = next(b for t, b in drawn.texts if t == ax.title)
            centre = (box[0] + box[2]) / 2
            assert box[3] <= y0 and x0 - 1 <= centre <= x1 + 1, f"{stem}: {ax.title!r} not over its panel"
    notes = [b for t, b in drawn.texts if t.startswith("W=")]
    assert bool(notes) == (stem == "fig9_robot_vs_human")
    for box in notes:  # inside the panel they annotate
        assert any(x0 <= box[0] and box[2] <= x1 + 1 and y0 - 1 <= box[1] and box[3] <= y1 for x0, y0, x1, y1 in
                   drawn.panels), f"{stem}: a note is cut by its panel's frame: {box}"


def test_the_tornados_parameter_names_are_its_tick_labels(quick_result):
    """The budget's bars are labelled by their parameters, at 6 pt, left of their panel."""
    drawn = png(F.all_figures(quick_result)["model_budget_tornado"]())
    names = [(t, b) for t, b in drawn.texts if t.endswith(("(1 %)", "(1 mm)", "(1 mrad)"))]
    assert len(names) >= 4 * 5
    for _, box in names:
        assert any(box[2] <= x0 and y0 <= (box[1] + box[3]) / 2 <= y1 for x0, y0, _, y1 in drawn.panels)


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
    return seen, folder


def test_the_sweeps_texts_lie_inside_the_figure(map_and_sweep):
    from motorcap.report.maps import sweep_histogram

    (_, ds), folder = map_and_sweep
    drawn = png(sweep_histogram(ds))
    assert_texts_apart_and_inside(drawn)
    assert (folder / "s" / "sweep_pip_histogram.png").read_bytes() == drawn.data


def test_the_maps_texts_lie_inside_the_figure_and_apart(map_and_sweep):
    """The map's heat maps (three panels with a task): every text inside the canvas and at least
    2 px from every other; the file the command wrote is this figure."""
    from motorcap.report.maps import map_figure

    (ds, _), folder = map_and_sweep
    drawn = png(map_figure(ds))
    assert_texts_apart_and_inside(drawn)
    assert sum("(rad)" in t for t, _ in drawn.texts) == 6  # x and y label of each of the three panels
    assert (folder / "m" / "map_heatmaps.png").read_bytes() == drawn.data
