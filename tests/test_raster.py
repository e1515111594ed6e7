"""The heat maps drawn straight into pixels (:mod:`motorcap.report.raster`) against matplotlib,
which they stand in for on the map's path: its colour maps, its tick positions and labels, its
rule for a value's colour; and a figure that reads right (texts apart and on the canvas, NaN
blank, masks hatched only where they are)."""

from __future__ import annotations

import io
import itertools

import matplotlib
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from motorcap.report.colormaps import colormap
from motorcap.report.raster import Drawn, Panel, heatmaps, message, nice_ticks, tick_labels

matplotlib.use("Agg")


def assert_texts_apart_and_inside(drawn: Drawn, gap: float = 2.0) -> None:
    """Every text of ``drawn`` on its canvas and at least ``gap`` pixels from every other."""
    width, height = drawn.size
    for text, (x0, y0, x1, y1) in drawn.texts:
        assert x0 >= 0 and y0 >= 0 and x1 <= width and y1 <= height, f"{text!r} is cut at the edge: {(x0, y0, x1, y1)}"
    for (ta, a), (tb, b) in itertools.combinations(drawn.texts, 2):
        apart = a[2] + gap <= b[0] or b[2] + gap <= a[0] or a[3] + gap <= b[1] or b[3] + gap <= a[1]
        assert apart, f"{ta!r} {a} runs into {tb!r} {b}"


def _pixels(drawn: Drawn) -> np.ndarray:
    image = Image.open(io.BytesIO(drawn.png))
    assert image.size == drawn.size and image.mode == "RGB"
    return np.asarray(image)


@pytest.mark.parametrize("name", ["viridis", "RdYlGn"])
def test_colour_maps_are_matplotlibs_to_the_rounding(name):
    ours = colormap(name)
    theirs = matplotlib.colormaps[name](np.linspace(0.0, 1.0, 256))[:, :3] * 255.0
    assert ours.shape == (256, 3) and ours.dtype == np.uint8 and not ours.flags.writeable
    assert np.abs(ours - theirs).max() <= 0.5


@settings(max_examples=300, deadline=None)
@given(st.floats(-1e6, 1e6), st.floats(1e-6, 1e6), st.integers(1, 9))
def test_ticks_are_matplotlibs_inside_the_range(lo, span, most):
    """The positions ``MaxNLocator(most, steps=[1, 2, 2.5, 5, 10])`` gives (matplotlib's own
    code), those inside the range; a tick within 1e-9 of the span from an end may fall either way."""
    from matplotlib.ticker import MaxNLocator

    hi = lo + span
    if not hi > lo or abs(lo) / span > 1e4:  # matplotlib would label these by an offset
        return
    theirs = MaxNLocator(most, steps=[1, 2, 2.5, 5, 10]).tick_values(lo, hi)
    ours = nice_ticks(lo, hi, most)
    tol = 1e-9 * span
    inner = theirs[(theirs >= lo + tol) & (theirs <= hi - tol)]
    assert ours.size >= 2 or theirs[(theirs >= lo - tol) & (theirs <= hi + tol)].size < 2
    assert np.all((ours >= lo) & (ours <= hi))
    np.testing.assert_allclose(ours[(ours >= lo + tol) & (ours <= hi - tol)], inner, rtol=0, atol=tol)


@pytest.mark.parametrize(("lo", "hi", "most"), [
    (-3.05, -1.45, 5), (0.5, 2.0, 6), (5.6, 9.3, 7), (-6.7e-5, 5.3e-5, 7), (0.00626, 0.00635, 7), (0.0, 1e7, 4),
    (-0.5, 0.5, 4), (12.0, 380.0, 6), (1.2e-7, 9.9e-7, 5), (-2e6, 3e6, 5), (0.0, 1.0, 9), (99.5, 100.5, 3)])
def test_tick_labels_are_what_matplotlib_prints(lo, hi, most):
    """The labels and the power-of-ten text of matplotlib's ``ScalarFormatter`` (no offset; its
    default limits) on an axis showing ``[lo, hi]`` with those ticks."""
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FixedLocator, ScalarFormatter

    ticks = nice_ticks(lo, hi, most)
    with matplotlib.rc_context({"axes.formatter.limits": [-5, 6], "axes.unicode_minus": True}):  # the defaults
        fig, ax = plt.subplots()       # (the report's figures change the limits when imported)
        ax.set_xlim(lo, hi)
        formatter = ScalarFormatter(useOffset=False)
        ax.xaxis.set_major_locator(FixedLocator(ticks))
        ax.xaxis.set_major_formatter(formatter)
        formatter.set_locs(ticks)
        theirs = [formatter(t) for t in ticks], formatter.get_offset()
        plt.close(fig)
    assert tick_labels(ticks) == theirs


def _ramp_panel(**kw):
    values = np.arange(12.0).reshape(3, 4)
    values[2, 3] = np.nan
    x, y = np.array([0.0, 1.0, 2.0, 3.0]), np.array([10.0, 20.0, 30.0])
    return Panel(values, x, y, "a ramp", "x (m)", "y (m)", limits=(0.0, 11.0), **kw)


def _cell_centre(box, shape, row, col):
    """The pixel at the centre of cell (row, col), rows counted from the bottom."""
    x0, y0, x1, y1 = box
    return (round(y1 - (row + 0.5) * (y1 - y0) / shape[0]), round(x0 + (col + 0.5) * (x1 - x0) / shape[1]))


def test_a_cells_colour_is_matplotlibs_for_its_value_and_nan_is_blank():
    """Each cell's centre pixel is matplotlib's ``cmap(Normalize(lo, hi)(v))`` to the 8-bit
    rounding (rows drawn from the bottom up, as ``origin="lower"``); the NaN cell is white."""
    from matplotlib.colors import Normalize

    panel = _ramp_panel()
    drawn = heatmaps([panel], "ramp")
    px = _pixels(drawn)
    expected = matplotlib.colormaps["viridis"](Normalize(0.0, 11.0)(panel.values))[..., :3] * 255.0
    for row, col in np.ndindex(panel.values.shape):
        got = px[_cell_centre(drawn.panels[0], panel.values.shape, row, col)]
        if np.isnan(panel.values[row, col]):
            assert tuple(got) == (255, 255, 255)
        else:
            assert np.abs(got - expected[row, col]).max() <= 1.0, (row, col, got, expected[row, col])


def test_masks_are_hatched_where_they_are_and_nowhere_else():
    mask = np.zeros((3, 4), dtype=bool)
    mask[0, 1] = True
    crossed = np.zeros((3, 4), dtype=bool)
    crossed[1, 2] = True
    plain = heatmaps([_ramp_panel()], "ramp")
    drawn = heatmaps([_ramp_panel(hatches=((mask, "//"), (crossed, "xx")))], "ramp")
    a, b = _pixels(plain).astype(int), _pixels(drawn).astype(int)
    x0, y0, x1, y1 = drawn.panels[0]
    changed = np.zeros(a.shape[:2], dtype=bool)
    changed[round(y0) + 2:round(y1) - 2, round(x0) + 2:round(x1) - 2] = True
    changed &= np.abs(a - b).sum(axis=-1) > 30
    cells = np.zeros_like(changed)
    for m in (mask, crossed):
        (row, col), = np.argwhere(m)
        r0, c0 = _cell_centre(drawn.panels[0], m.shape, row, col)
        h, w = (y1 - y0) / 3, (x1 - x0) / 4
        rows, cols = (round(r0 - h / 2), round(r0 + h / 2)), (round(c0 - w / 2), round(c0 + w / 2))
        cells[rows[0] - 1:rows[1] + 2, cols[0] - 1:cols[1] + 2] = True
        assert changed[rows[0] + 2:rows[1] - 2, cols[0] + 2:cols[1] - 2].sum() > 50
    assert not (changed & ~cells).any()  # the other cells as without hatching


@pytest.mark.parametrize("count", [1, 2, 3])
def test_panels_texts_are_apart_and_on_the_canvas(count):
    """Panels side by side, with long titles of two lines, a colour scale with a power of ten taken
    out and one with arrows: no text runs into another or off the figure."""
    wide = Panel(np.linspace(-6.7e-5, 5.3e-5, 40).reshape(5, 8), np.linspace(-3, -1.5, 8), np.linspace(0.5, 2, 5),
                 "intercept a' along u (m)", "j3 (rad)", "j2 (rad)")
    log = Panel(np.linspace(5.6, 9.3, 40).reshape(5, 8), np.linspace(-3, -1.5, 8), np.linspace(0.5, 2, 5),
                "log10 pI_p along u (1/(m·s²))\n(colour clipped to the 2–98 % range)", "j3 (rad)", "j2 (rad)",
                limits=(6.0, 9.0), extend=True)
    margin = Panel(np.linspace(0.00626, 0.00635, 40).reshape(5, 8), np.linspace(-3, -1.5, 8),
                   np.linspace(0.5, 2, 5), "feasibility margin W - |d| (m)", "j3 (rad)", "j2 (rad)", cmap="RdYlGn")
    drawn = heatmaps([log, wide, margin][:count], "Capability map; xx: unreachable, //: singular")
    assert drawn.size == (420 * count, 360) and len(drawn.panels) == count
    assert_texts_apart_and_inside(drawn)
    assert ("1e−5" in [t for t, _ in drawn.texts]) == (count >= 2)  # the intercept's colour scale
    assert drawn.png == heatmaps([log, wide, margin][:count], "Capability map; xx: unreachable, //: singular").png


def test_a_one_axis_map_is_a_line_with_gaps_at_nan():
    """Over one axis the values are a line (matplotlib's first colour), broken where not finite."""
    values = np.sin(np.linspace(0, 3, 50))
    values[20:25] = np.nan
    drawn = heatmaps([Panel(values, np.linspace(0.5, 2.0, 50), None, "pI_p", "j2 (rad)")], "line")
    assert_texts_apart_and_inside(drawn)
    px = _pixels(drawn).astype(int)
    blue = (np.abs(px - np.array([31, 119, 180])).sum(axis=-1) < 60)
    x0, _, x1, _ = drawn.panels[0]
    columns = np.flatnonzero(blue.any(axis=0))
    assert columns.min() < x0 + 0.1 * (x1 - x0) and columns.max() > x1 - 0.1 * (x1 - x0)
    gap = x0 + (x1 - x0) * (0.05 + 0.9 * 22 / 49)  # the middle of the NaN run (5 % margins)
    assert not blue[:, round(gap) - 2:round(gap) + 3].any()


def test_a_figure_with_nothing_to_draw_says_so():
    drawn = message("no reachable, non-singular point in this grid")
    assert [t for t, _ in drawn.texts] == ["no reachable, non-singular point in this grid"]
    assert_texts_apart_and_inside(drawn)
    assert (_pixels(drawn) < 128).any()

