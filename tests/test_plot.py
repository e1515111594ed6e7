"""Figures drawn without matplotlib (:mod:`motorcap.report.plot`) against matplotlib, which
they stand in for: its colour maps, tick positions and labels, log decades, its rule for a
value's colour, its legend places; and figures that read right (texts apart and on the canvas,
NaN blank, masks hatched only where they are, marks cut at their panel, the same bytes for the
same figure, SVG that parses)."""

from __future__ import annotations

import io
import itertools

import matplotlib
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from PIL import Image

from motorcap.report.colormaps import colormap
from motorcap.report.plot import (
    Axes,
    Band,
    Drawn,
    Figure,
    Heat,
    Line,
    Note,
    Points,
    log_ticks,
    message,
    nice_ticks,
    png,
    png_bytes,
    svg,
    tick_labels,
)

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
    image = Image.open(io.BytesIO(drawn.data))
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
    # a tick on an end: whether it counts is rounding, and matplotlib may then take a finer step
    assume(not np.any(np.isclose(theirs, lo, rtol=0, atol=1e-6 * span) | np.isclose(theirs, hi, rtol=0,
                                                                                      atol=1e-6 * span)))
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


def _ramp(**kw):
    values = np.arange(12.0).reshape(3, 4)
    values[2, 3] = np.nan
    x, y = np.array([0.0, 1.0, 2.0, 3.0]), np.array([10.0, 20.0, 30.0])
    return Heat(values, x, y, limits=(0.0, 11.0), **kw)


def _heatmaps(heats, title="ramp"):
    panels = [Axes([h], "a ramp", xlabel="x (m)", ylabel="y (m)") for h in heats]
    return png(Figure((4.2 * len(panels), 3.6), panels, (1, len(panels)), title, font_pt=10.0, grid=False))


def _cell_centre(box, shape, row, col):
    """The pixel at the centre of cell (row, col), rows counted from the bottom."""
    x0, y0, x1, y1 = box
    return (round(y1 - (row + 0.5) * (y1 - y0) / shape[0]), round(x0 + (col + 0.5) * (x1 - x0) / shape[1]))


def test_a_cells_colour_is_matplotlibs_for_its_value_and_nan_is_blank():
    """Each cell's centre pixel is matplotlib's ``cmap(Normalize(lo, hi)(v))`` to the 8-bit
    rounding (rows drawn from the bottom up, as ``origin="lower"``); the NaN cell is white."""
    from matplotlib.colors import Normalize

    panel = _ramp()
    drawn = _heatmaps([panel])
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
    plain = _heatmaps([_ramp()])
    drawn = _heatmaps([_ramp(hatches=((mask, "//"), (crossed, "xx")))])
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
    """Heat maps side by side, with long titles of two lines, a colour scale with a power of ten
    taken out and one with arrows: no text runs into another or off the figure; the same figure
    is the same bytes."""
    x, y = np.linspace(-3, -1.5, 8), np.linspace(0.5, 2, 5)
    wide = Heat(np.linspace(-6.7e-5, 5.3e-5, 40).reshape(5, 8), x, y)
    log = Heat(np.linspace(5.6, 9.3, 40).reshape(5, 8), x, y, limits=(6.0, 9.0), extend=True)
    margin = Heat(np.linspace(0.00626, 0.00635, 40).reshape(5, 8), x, y, cmap="RdYlGn")
    titles = ["log10 pI_p along u (1/(m·s²))\n(colour clipped to the 2–98 % range)", "intercept a' along u (m)",
              "feasibility margin W - |d| (m)"]

    def figure():
        panels = [Axes([h], t, 9.0, "j3 (rad)", "j2 (rad)") for h, t in zip([log, wide, margin][:count], titles,
                                                                           strict=False)]
        return Figure((4.2 * count, 3.6), panels, (1, count), "Capability map; xx: unreachable, //: singular",
                      font_pt=10.0, grid=False)

    drawn = png(figure())
    assert drawn.size == (420 * count, 360) and len(drawn.panels) == count
    assert_texts_apart_and_inside(drawn)
    assert ("1e−5" in [t for t, _ in drawn.texts]) == (count >= 2)  # the intercept's colour scale
    assert drawn.data == png(figure()).data


def test_a_line_has_gaps_at_nan():
    """A line (matplotlib's first colour) broken where its values are not finite."""
    values = np.sin(np.linspace(0, 3, 50))
    values[20:25] = np.nan
    drawn = png(Figure((4.2, 3.6), [Axes([Line(np.linspace(0.5, 2.0, 50), values)], "pI_p", xlabel="j2 (rad)")],
                       grid=False))
    assert_texts_apart_and_inside(drawn)
    px = _pixels(drawn).astype(int)
    blue = (np.abs(px - np.array([31, 119, 180])).sum(axis=-1) < 60)
    x0, _, x1, _ = drawn.panels[0]
    columns = np.flatnonzero(blue.any(axis=0))
    assert columns.min() < x0 + 0.1 * (x1 - x0) and columns.max() > x1 - 0.1 * (x1 - x0)
    gap = x0 + (x1 - x0) * (0.05 + 0.9 * 22 / 49)  # the middle of the NaN run (5 % margins)
    assert not blue[:, round(gap) - 2:round(gap) + 3].any()


def test_marks_are_cut_at_their_panel_and_bands_blend():
    """A line running far beyond the panel's fixed limits draws nothing outside its frame; a band
    with alpha 0.2 over white is matplotlib's blend of its colour."""
    fig = Figure((4.0, 3.0), [Axes([Band(0.2, 0.4), Line(np.array([-5.0, 5.0]), np.array([-5.0, 5.0]), "red", 6)],
                                   xlim=(0.0, 1.0), ylim=(0.0, 1.0))], grid=False)
    drawn = png(fig)
    px = _pixels(drawn).astype(int)
    x0, y0, x1, y1 = (round(v) for v in drawn.panels[0])
    red = (px[..., 0] > 200) & (px[..., 1] < 80)
    outside = red.copy()
    outside[y0 - 2:y1 + 3, x0 - 2:x1 + 3] = False
    assert red.any() and not outside.any()
    band = px[(y0 + y1) // 2 + 40, round(x0 + 0.3 * (x1 - x0))]
    expected = 0.8 * 255 + 0.2 * np.array([255, 165, 0])  # orange at 20 % over white
    assert np.abs(band - expected).max() <= 2


def test_log_axes_label_decades_as_matplotlib():
    """Decades labelled as powers of ten with minor ticks at 2–9 (2 and 5 beyond two decades); a
    range under two decades labelled at 1, 2 and 5: the positions of matplotlib's ``LogLocator``."""
    from matplotlib.ticker import LogLocator

    ticks, labels, minor = log_ticks(3e-6, 2e-1)
    theirs = LogLocator(10.0).tick_values(3e-6, 2e-1)
    np.testing.assert_allclose(ticks, theirs[(theirs >= 3e-6) & (theirs <= 2e-1)], rtol=1e-12)
    assert labels == ["10^-5", "10^-4", "10^-3", "10^-2", "10^-1"]
    assert set(np.round(minor / 10.0 ** np.floor(np.log10(minor)), 6)) == {2.0, 5.0}
    ticks, labels, minor = log_ticks(3.0, 40.0)
    assert list(ticks) == [5.0, 10.0, 20.0] and labels == ["5", "10", "20"] and len(minor) == 10


def test_the_legend_goes_where_it_covers_fewest_points():
    """Points filling the upper right: the legend is not put there (matplotlib's "best")."""
    x = np.linspace(0.5, 1.0, 30)
    ax = Axes([Points(np.repeat(x, 30), np.tile(x, 30), label="crowd"), Line(x, x, label="line")],
              xlim=(0.0, 1.0), ylim=(0.0, 1.0))
    ax.legend = (ax.labelled(), 7.0)
    drawn = png(Figure((4.0, 3.0), [ax]))
    crowd = next(b for t, b in drawn.texts if t == "crowd")
    x0, _, x1, _ = drawn.panels[0]
    assert crowd[0] < (x0 + x1) / 2  # on the left: the upper left is empty


def test_the_legend_does_not_hide_a_note():
    """The upper right is free of points but holds a note: the legend goes to the upper left."""
    x = np.linspace(0.0, 1.0, 20)
    ax = Axes([Points(x, np.zeros(20), label="floor"), Note(0.85, 0.9, "W=2")], xlim=(0.0, 1.0), ylim=(-0.1, 1.0))
    ax.legend = (ax.labelled(), 7.0)
    drawn = png(Figure((4.0, 3.0), [ax]))
    entry = next(b for t, b in drawn.texts if t == "floor")
    x0, _, x1, _ = drawn.panels[0]
    assert entry[2] < (x0 + x1) / 2


def test_notes_and_svg():
    """A note sits up and right of its point; the same figure as SVG parses, has every text once
    (the superscript of 10^k in a tspan) and the same layout's boxes."""
    import xml.etree.ElementTree as ET

    ax = Axes([Points(np.array([1.0, 2.0]), np.array([1e-3, 1e-1]), "s", "blue"), Note(1.0, 1e-3, "W=0.25")],
              "log", xlabel="x", ylabel="y", ylog=True, margins=(0.15, 0.05))
    fig = Figure((4.0, 3.0), [ax], title="a & b < c")
    drawn, vector = png(fig), svg(fig)
    assert drawn.texts == vector.texts
    note = next(b for t, b in drawn.texts if t == "W=0.25")
    x0, y0, x1, y1 = drawn.panels[0]
    assert x0 < note[0] < x1 and y0 < note[1] < y1
    root = ET.fromstring(vector.data)
    text = ["".join(t.itertext()) for t in root.iter("{http://www.w3.org/2000/svg}text")]
    assert "a & b < c" in text and "W=0.25" in text and "10−2" in text
    assert_texts_apart_and_inside(drawn)


def test_a_figure_with_nothing_to_draw_says_so(tmp_path):
    """Its sentence in the middle; a map of unreachable targets through the CLI writes it."""
    from motorcap.cli import main

    drawn = png(message("no reachable, non-singular point in this grid"))
    (text, box), = drawn.texts
    assert text == "no reachable, non-singular point in this grid"
    assert abs((box[0] + box[2]) / 2 - drawn.size[0] / 2) < 1 and abs((box[1] + box[3]) / 2 - drawn.size[1] / 2) < 1
    assert_texts_apart_and_inside(drawn)
    assert (_pixels(drawn) < 128).any()
    assert main(["map", "puma560", "--cartesian=x=5:6:3,z=5:6:3", "--out", str(tmp_path / "m")]) == 0
    assert (tmp_path / "m" / "map_heatmaps.png").read_bytes() == drawn.data


_values = st.lists(st.one_of(st.floats(-1e9, 1e9), st.sampled_from([0.0, np.nan, np.inf, -np.inf, 1e-300, 1e300])),
                   min_size=0, max_size=12)


@settings(max_examples=150, deadline=None)
@given(_values, _values, st.booleans(), st.booleans(), st.sampled_from(["o", "^", "s", "*", "x", "."]),
       st.booleans())
def test_any_values_draw_without_error_and_texts_stay_apart(xs, ys, xlog, ylog, marker, fixed):
    """Whatever a study hands a figure (no values, one, NaN, infinities, zeros on a log axis, a
    constant, 1e±300, far outside fixed limits): both files are written, every text on the
    canvas and apart."""
    n = min(len(xs), len(ys))
    x, y = np.array(xs[:n], dtype=float), np.array(ys[:n], dtype=float)
    limits = ((1.0, 10.0) if xlog else (0.0, 1.0), (1.0, 10.0) if ylog else (0.0, 1.0)) if fixed else (None, None)
    ax = Axes([Line(x, y, label="line"), Line(x, y, "black", 1.0, dash=True),
               Points(x, y, marker, "red", label="points"),
               Note(float(x[0]) if n else 0.0, float(y[0]) if n else 0.0, "W=1")],
              "a title", xlabel="x (m)", ylabel="y (m)", xlog=xlog, ylog=ylog, xlim=limits[0], ylim=limits[1])
    ax.legend = (ax.labelled(), 7.0)
    fig = Figure((4.0, 3.0), [ax], title="fuzz")
    drawn = png(fig)
    assert drawn.data.startswith(b"\x89PNG") and svg(fig).data.startswith(b"<svg ")
    labels = tuple(t for t in drawn.texts if t[0] != "W=1")  # a note goes where its point is
    assert_texts_apart_and_inside(Drawn(drawn.data, drawn.size, labels, drawn.panels))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.one_of(st.floats(-1e6, 1e6), st.just(np.nan), st.just(np.inf)), min_size=1, max_size=30),
       st.integers(1, 6), st.booleans())
def test_any_heat_map_draws(values, cols, extend):
    """All NaN, constant, infinite or a single cell: a heat map and its colour bar still draw."""
    v = np.array(values + [np.nan] * (-len(values) % cols), dtype=float).reshape(-1, cols)
    heat = Heat(v, np.arange(cols, dtype=float), np.arange(v.shape[0], dtype=float), extend=extend,
                hatches=((~np.isfinite(v), "xx"),))
    drawn = png(Figure((4.2, 3.6), [Axes([heat], "heat", xlabel="x", ylabel="y")], grid=False))
    assert_texts_apart_and_inside(drawn)


def test_a_line_is_cut_to_its_panel_where_it_crosses_the_edges():
    """A polyline leaving and re-entering the box comes back as the parts inside, their ends on
    the edges (the closed form of each crossing); a segment that misses the box is dropped."""
    from motorcap.report.plot import _inside

    box = (0.0, 0.0, 10.0, 10.0)
    parts = _inside([(-10.0, 5.0), (5.0, 5.0), (5.0, 20.0), (20.0, 20.0), (15.0, 5.0), (5.0, 5.0)], box, 0.0)
    assert parts == [[(0.0, 5.0), (5.0, 5.0), (5.0, 10.0)], [(10.0, 5.0), (5.0, 5.0)]]
    assert _inside([(-5.0, -5.0), (-1.0, 20.0)], box, 0.0) == []
    far = _inside([(5.0, 5.0), (5.0 + 1e300, 5.0 + 1e300)], box, 1.0)
    np.testing.assert_allclose(far, [[(5.0, 5.0), (11.0, 11.0)]])


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 40), st.integers(1, 40), st.sampled_from(["RGB", "RGBA"]), st.integers(0, 2**32 - 1),
       st.booleans())
def test_png_bytes_decode_to_the_pixels_in_pillow(width, height, mode, seed, flat):
    """motorcap's PNG writer (rows filtered Up, wrapping modulo 256) read back by Pillow's decoder:
    the same pixels, for noise (every byte difference wraps somewhere) and for flat runs."""
    rng = np.random.default_rng(seed)
    channels = len(mode)
    pixels = (np.full((height, width, channels), rng.integers(0, 256), dtype=np.uint8) if flat
              else rng.integers(0, 256, (height, width, channels), dtype=np.uint8))
    data = png_bytes(Image.fromarray(pixels))
    back = Image.open(io.BytesIO(data))
    back.load()
    assert back.mode == mode and back.size == (width, height)
    np.testing.assert_array_equal(np.asarray(back), pixels)
