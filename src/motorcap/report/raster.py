"""Heat-map figures drawn straight into pixels with Pillow, for a command whose figure is on its
critical path: importing matplotlib alone (0.75 s) takes longer than computing a 10⁵-point
capability map, and drawing the map with it another 0.3 s.  This draws the same kind of figure
in a few hundredths of a second: a panel per variable with its colour bar, masks hatched, ticks
at round numbers as matplotlib places them (:func:`nice_ticks`, :func:`tick_labels`), its font
(DejaVu Sans, from matplotlib's own files) and its colour maps (:mod:`.colormaps`).

Layout is in pixels of the finished figure (``DPI`` per inch); everything is drawn at ``SCALE``
times that and reduced, which smooths lines and text as antialiasing does.  The texts' boxes
are returned with the image (:class:`Drawn`) so that a test can check that none runs into
another or off the canvas.
"""

from __future__ import annotations

import importlib.util
import io
import math
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from motorcap.report.colormaps import colormap

DPI, SCALE = 100, 3
PANEL_IN = (4.2, 3.6)  # one panel's share of the figure (inches)
TICK_PT, TITLE_PT, SUPTITLE_PT = 10.0, 9.0, 10.0
LINE = (31, 119, 180)  # matplotlib's first colour, for a panel over one axis
HATCH_PX = 10  # spacing of hatch lines (pixels)
COMPRESSION = 3  # zlib's level for the PNG: a quarter larger than its default, in a third of the time
MINUS = "\u2212"
Box = tuple[float, float, float, float]  # x0, y0, x1, y1 in pixels of the figure, y down


@dataclass(frozen=True)
class Panel:
    """One panel: ``values`` of shape ``(len(y), len(x))`` drawn as an image with a colour bar
    (rows from the bottom up), or of shape ``(len(x),)`` drawn as a line when ``y`` is None.
    NaN is left blank.  ``limits`` are the colour scale's (None: the finite values' range);
    ``extend`` marks that values lie beyond them (arrows on the bar).  ``hatches``: boolean
    masks of ``values``' shape with their pattern, ``"xx"`` or ``"//"``."""

    values: np.ndarray
    x: np.ndarray
    y: np.ndarray | None
    title: str
    xlabel: str
    ylabel: str = ""
    cmap: str = "viridis"
    limits: tuple[float, float] | None = None
    extend: bool = False
    hatches: tuple[tuple[np.ndarray, str], ...] = ()


@dataclass(frozen=True)
class Drawn:
    """A drawn figure: ``png`` bytes, its ``size`` in pixels, every text with its box, and the
    box of every panel's plotting area."""

    png: bytes
    size: tuple[int, int]
    texts: tuple[tuple[str, Box], ...]
    panels: tuple[Box, ...] = ()


def nice_ticks(lo: float, hi: float, most: int) -> np.ndarray:
    """Ticks inside ``[lo, hi]`` at multiples of 1, 2, 2.5 or 5 times a power of ten: the
    finest step that gives at most ``most`` intervals, or a finer one should that leave fewer
    than two ticks inside.  matplotlib's ``MaxNLocator(most, steps=[1, 2, 2.5, 5, 10])`` (its
    default for linear axes), restricted to the range."""
    if not hi > lo:
        return np.array([lo])
    raw = (hi - lo) / max(most, 1)
    power = 10.0 ** math.floor(math.log10(raw))
    steps = [m * power for m in (0.1, 0.2, 0.25, 0.5, 1.0, 2.0, 2.5, 5.0, 10.0)]
    first = next(i for i, step in enumerate(steps) if step >= raw)
    mean = (lo + hi) / 2  # counted from a round offset near a range far from zero, as matplotlib
    offset = math.copysign(10.0 ** math.floor(math.log10(abs(mean))), mean) if abs(mean) >= 100 * (hi - lo) else 0.0
    for step in steps[first::-1]:
        k = np.arange(math.floor((lo - offset) / step) - 1, math.ceil((hi - offset) / step) + 2)
        ticks = offset + k * step
        ticks = ticks[(ticks >= lo) & (ticks <= hi)]
        if ticks.size >= 2:
            break
    return ticks


def tick_labels(ticks: np.ndarray) -> tuple[list[str], str]:
    """Labels of ``ticks`` and the power of ten taken out of them (``"1e−5"``, or ``""``): what
    matplotlib's ``ScalarFormatter`` shows without an offset.  A power of ten is taken out when
    the largest tick is below 10⁻⁴ or from 10⁶ on; the decimals are the fewest that print every
    tick to a thousandth of their range; the minus sign is Unicode's."""
    biggest = float(np.max(np.abs(ticks))) if ticks.size else 0.0
    power = math.floor(math.log10(biggest)) if biggest > 0 else 0
    exponent = power if power <= -5 or power >= 6 else 0
    scaled = ticks / 10.0**exponent
    spread = float(np.ptp(scaled)) if scaled.size > 1 else 0.0
    spread = spread or (float(np.max(np.abs(scaled))) if scaled.size else 0.0) or 1.0
    oom = math.floor(math.log10(spread))
    decimals = max(0, 3 - oom)
    while decimals >= 0 and np.max(np.abs(scaled - np.round(scaled, decimals))) < 1e-3 * 10.0**oom:
        decimals -= 1
    decimals += 1
    labels = [f"{0.0 if abs(v) < 1e-8 else v:.{decimals}f}".replace("-", MINUS) for v in scaled]
    return labels, f"1e{exponent}".replace("-", MINUS) if exponent else ""


@cache
def _font(points: float) -> ImageFont.FreeTypeFont:
    """DejaVu Sans at ``points`` (in drawing pixels): matplotlib's own file, found without
    importing it; Pillow's bundled font should it be missing."""
    size = round(points * DPI / 72.0 * SCALE)
    spec = importlib.util.find_spec("matplotlib")
    if spec is not None and spec.origin is not None:
        path = Path(spec.origin).parent / "mpl-data" / "fonts" / "ttf" / "DejaVuSans.ttf"
        if path.is_file():
            return ImageFont.truetype(str(path), size)
    return ImageFont.load_default(size)  # type: ignore[return-value]


def _width(text: str, points: float) -> float:
    return _font(points).getlength(text) / SCALE


def _height(points: float) -> float:
    return points * DPI / 72.0


class _Canvas:
    """The figure being drawn at ``SCALE``; coordinates in pixels of the finished figure."""

    def __init__(self, width: int, height: int) -> None:
        self.size = (width, height)
        self.image = Image.new("RGB", (width * SCALE, height * SCALE), "white")
        self.draw = ImageDraw.Draw(self.image)
        self.texts: list[tuple[str, Box]] = []
        self.panels: list[Box] = []

    def text(self, x: float, y: float, text: str, points: float, anchor: str = "mm") -> None:
        """``text`` with its anchor (Pillow's two letters: l/m/r, t/m/b) at ``(x, y)``."""
        font = _font(points)
        at = (x * SCALE, y * SCALE)
        self.draw.text(at, text, fill="black", font=font, anchor=anchor)
        x0, y0, x1, y1 = self.draw.textbbox(at, text, font=font, anchor=anchor)
        self.texts.append((text, (x0 / SCALE, y0 / SCALE, x1 / SCALE, y1 / SCALE)))

    def vertical_text(self, x: float, y: float, text: str, points: float) -> None:
        """``text`` turned a quarter left (reading upwards), centred at ``(x, y)``."""
        font = _font(points)
        l, t, r, b = (round(v) for v in font.getbbox(text))
        strip = Image.new("L", (r - l + 2, b - t + 2), 0)
        ImageDraw.Draw(strip).text((1 - l, 1 - t), text, fill=255, font=font)
        turned = strip.rotate(90, expand=True)
        w, h = turned.size
        x0, y0 = round(x * SCALE - w / 2), round(y * SCALE - h / 2)
        self.image.paste((0, 0, 0), (x0, y0, x0 + w, y0 + h), turned)
        self.texts.append((text, (x0 / SCALE, y0 / SCALE, (x0 + w) / SCALE, (y0 + h) / SCALE)))

    def line(self, points: list[tuple[float, float]], width: float, fill: object = "black") -> None:
        self.draw.line([(x * SCALE, y * SCALE) for x, y in points], fill=fill,  # type: ignore[arg-type]
                       width=max(1, round(width * SCALE)), joint="curve")

    def frame(self, box: Box) -> None:
        x0, y0, x1, y1 = (round(v * SCALE) for v in box)
        self.draw.rectangle((x0, y0, x1, y1), outline="black", width=max(1, round(0.8 * DPI / 72 * SCALE)))

    def pixels(self, box: Box, image: Image.Image | np.ndarray) -> None:
        """``image`` (or ``(rows, columns, 3)`` of ``uint8``) at the corner of ``box``, its own size."""
        picture = image if isinstance(image, Image.Image) else Image.fromarray(image, "RGB")
        self.image.paste(picture, (round(box[0] * SCALE), round(box[1] * SCALE)))

    def png(self) -> Drawn:
        buf = io.BytesIO()
        self.image.reduce(SCALE).save(buf, format="PNG", compress_level=COMPRESSION)
        return Drawn(buf.getvalue(), self.size, tuple(self.texts), tuple(self.panels))


def _span(box: Box) -> tuple[int, int, int, int]:
    """``box`` in drawing pixels: its first column and row, and its width and height."""
    x0, y0, x1, y1 = (round(v * SCALE) for v in box)
    return x0, y0, x1 - x0, y1 - y0


def _cells(n: int, length: int) -> np.ndarray:
    """For each of ``length`` drawing pixels along an axis of ``n`` equal cells, its cell."""
    return np.minimum(((np.arange(length) + 0.5) * n / length).astype(np.intp), n - 1)


def _image(panel: Panel, box: Box, limits: tuple[float, float]) -> Image.Image:
    """The panel's values as an image filling ``box``: a cell's colour is the colour map's entry
    as matplotlib picks it (``floor(256·(v - lo)/(hi - lo))``, clipped), NaN white, each cell a
    block of pixels (nearest, rows from the bottom up); masks hatched in black."""
    x0, y0, w, h = _span(box)
    lo, hi = limits
    v = panel.values[::-1]  # the first row at the bottom
    index = np.clip(np.floor((v - lo) / (hi - lo) * 256.0), 0, 255)
    cells = colormap(panel.cmap)[np.where(np.isfinite(v), index, 0).astype(np.intp)]
    cells[~np.isfinite(v)] = 255
    image = Image.fromarray(cells, "RGB").resize((w, h), Image.Resampling.NEAREST)
    if panel.hatches:
        period, width = HATCH_PX * SCALE, max(1, round(DPI / 72 * SCALE))  # lines 1 pt wide
        x, y = np.arange(x0, x0 + w)[None, :], np.arange(y0, y0 + h)[:, None]
        lines = {"//": (x + y) % period < width}
        lines["xx"] = lines["//"] | ((x - y) % period < width)
        for mask, pattern in panel.hatches:
            where = Image.fromarray(np.ascontiguousarray(mask[::-1], dtype=np.uint8) * 255, "L")
            hatched = np.asarray(where.resize((w, h), Image.Resampling.NEAREST)) & lines[pattern]
            image.paste((0, 0, 0), (0, 0), Image.fromarray(hatched.astype(np.uint8) * 255, "L"))
    return image


def _bar(panel: Panel, box: Box, limits: tuple[float, float], canvas: _Canvas) -> None:
    """The colour bar in ``box``; with ``extend``, a triangle of the end colours at either end."""
    lut = colormap(panel.cmap)
    x0, y0, x1, y1 = box
    end = 0.05 * (y1 - y0) if panel.extend else 0.0
    inner = (x0, y0 + end, x1, y1 - end)
    *_, w, h = _span(inner)
    index = np.floor((np.arange(h)[::-1] + 0.5) / h * 256.0).astype(np.intp)
    canvas.pixels(inner, np.repeat(lut[index][:, None, :], w, axis=1))
    if panel.extend:
        mid = (x0 + x1) / 2
        for tip, base, color in ((y0, y0 + end, lut[255]), (y1, y1 - end, lut[0])):
            outline = [(x0 * SCALE, base * SCALE), (mid * SCALE, tip * SCALE), (x1 * SCALE, base * SCALE)]
            canvas.draw.polygon(outline, fill=tuple(int(c) for c in color), outline="black")
    canvas.frame(inner)


def _ticks_along(lo: float, hi: float, length_px: float, horizontal: bool) -> np.ndarray:
    """matplotlib's automatic tick count: the axis length over three (x) or two (y) tick-label
    heights, at most nine intervals."""
    room = length_px * 72.0 / DPI / (TICK_PT * (3 if horizontal else 2))
    return nice_ticks(lo, hi, min(max(int(room), 1), 9))


def _limits(values: np.ndarray, limits: tuple[float, float] | None) -> tuple[float, float]:
    finite = values[np.isfinite(values)]
    lo, hi = limits if limits is not None else ((float(finite.min()), float(finite.max())) if finite.size
                                                else (0.0, 1.0))
    if not hi > lo:  # one value: a scale around it, as matplotlib widens a singular one
        pad = 0.001 * abs(lo) if lo else 1.0
        lo, hi = lo - pad, hi + pad
    return float(lo), float(hi)


def _axis_ticks(canvas: _Canvas, ticks: np.ndarray, at: np.ndarray, side: str, edge: float, top: float = 0.0) -> None:
    """Tick marks and their labels at the figure positions ``at`` along ``edge`` (``side``:
    "bottom", "left" or "right"), with a common power of ten written above a vertical axis,
    whose upper end is at ``top``."""
    labels, exponent = tick_labels(ticks)
    length, gap = 3.5 * DPI / 72, 3.5 * DPI / 72
    for pos, label in zip(at, labels, strict=True):
        if side == "bottom":
            canvas.line([(pos, edge), (pos, edge + length)], 0.8 * DPI / 72)
            canvas.text(pos, edge + length + gap, label, TICK_PT, "mt")
        else:
            sign = -1 if side == "left" else 1
            canvas.line([(edge, pos), (edge + sign * length, pos)], 0.8 * DPI / 72)
            canvas.text(edge + sign * (length + gap), pos, label, TICK_PT, "rm" if side == "left" else "lm")
    if exponent:  # above the axis' upper end (a horizontal axis' labels have no room for it)
        canvas.text(edge, top - 4, exponent, TICK_PT, "lb")


def _label_width(ticks: np.ndarray) -> float:
    return max(_width(t, TICK_PT) for t in tick_labels(ticks)[0])


def heatmaps(panels: list[Panel], suptitle: str) -> Drawn:
    """The figure of ``panels`` side by side under ``suptitle``."""
    width, height = round(PANEL_IN[0] * DPI * len(panels)), round(PANEL_IN[1] * DPI)
    canvas = _Canvas(width, height)
    canvas.text(width / 2, 10, suptitle, SUPTITLE_PT, "mt")
    lines = max(p.title.count("\n") + 1 for p in panels)
    top = 10 + _height(SUPTITLE_PT) * 1.2 + 12 + lines * _height(TITLE_PT) * 1.25 + 14
    tick = 3.5 * DPI / 72
    bottom = height - (8 + _height(TICK_PT) * 1.2 + 4 + _height(TICK_PT) * 1.2 + tick + 3.5 * DPI / 72)
    for i, p in enumerate(panels):
        cell0, cell1 = i * width / len(panels), (i + 1) * width / len(panels)
        image = p.y is not None
        lo_y, hi_y = _edges(p.y) if p.y is not None else _padded(_limits(p.values, None))
        yticks = _ticks_along(lo_y, hi_y, bottom - top, horizontal=False)
        left = cell0 + 12 + _height(TICK_PT) * 1.2 + 6 + _label_width(yticks) + 2 * tick
        right = cell1 - 16
        limits = _limits(p.values, p.limits)
        if image:
            bar_ticks = _ticks_along(*limits, bottom - top, horizontal=False)
            bar_right = right - _label_width(bar_ticks) - 2 * tick
            bar_left = bar_right - 0.05 * (cell1 - cell0) * 0.75
            right = bar_left - 0.05 * (cell1 - cell0)
            _bar(p, (bar_left, top, bar_right, bottom), limits, canvas)
            span = (bottom - top) * (0.9 if p.extend else 1.0)
            inner_top = top + (bottom - top - span) / 2
            at = inner_top + span * (limits[1] - bar_ticks) / (limits[1] - limits[0])
            _axis_ticks(canvas, bar_ticks, at, "right", bar_right, top)
        lo_x, hi_x = _edges(p.x) if image else _padded((float(p.x[0]), float(p.x[-1])))
        box = (left, top, right, bottom)
        canvas.panels.append(box)
        if image:
            canvas.pixels(box, _image(p, box, limits))
        else:
            _polyline(canvas, p, box, (lo_x, hi_x), (lo_y, hi_y))
        canvas.frame(box)
        xticks = _ticks_along(lo_x, hi_x, right - left, horizontal=True)
        _axis_ticks(canvas, xticks, left + (right - left) * (xticks - lo_x) / (hi_x - lo_x), "bottom", bottom)
        _axis_ticks(canvas, yticks, bottom - (bottom - top) * (yticks - lo_y) / (hi_y - lo_y), "left", left, top)
        for k, line in enumerate(p.title.split("\n")[::-1]):
            canvas.text((left + right) / 2, top - 6 - k * _height(TITLE_PT) * 1.25, line, TITLE_PT, "mb")
        canvas.text((left + right) / 2, height - 8, p.xlabel, TICK_PT, "mb")
        if p.ylabel:
            canvas.vertical_text(cell0 + 12 + _height(TICK_PT) * 0.6, (top + bottom) / 2, p.ylabel, TICK_PT)
    return canvas.png()


def message(text: str) -> Drawn:
    """A small figure that says ``text`` (a map with nothing to draw)."""
    canvas = _Canvas(500, 200)
    canvas.text(250, 100, text, TICK_PT, "mm")
    return canvas.png()


def _edges(v: np.ndarray) -> tuple[float, float]:
    """The outer edges of cells centred on the evenly spaced values ``v``."""
    half = 0.5 * (v[-1] - v[0]) / (len(v) - 1) if len(v) > 1 else 0.5
    return float(v[0] - half), float(v[-1] + half)


def _padded(limits: tuple[float, float]) -> tuple[float, float]:
    """A line's data range widened by 5 % each side (matplotlib's default margins)."""
    lo, hi = limits
    pad = 0.05 * (hi - lo) if hi > lo else 0.5
    return lo - pad, hi + pad


def _polyline(canvas: _Canvas, p: Panel, box: Box, xs: tuple[float, float], ys: tuple[float, float]) -> None:
    """The values as a line in ``box``, broken where they are not finite."""
    x0, y0, x1, y1 = box
    px = x0 + (x1 - x0) * (np.asarray(p.x, dtype=float) - xs[0]) / (xs[1] - xs[0])
    py = y1 - (y1 - y0) * (p.values - ys[0]) / (ys[1] - ys[0])
    run: list[tuple[float, float]] = []
    for a, b in [*zip(px, py, strict=True), (np.nan, np.nan)]:
        if np.isfinite(b):
            run.append((float(a), float(b)))
        elif run:
            canvas.line(run if len(run) > 1 else run * 2, 1.5 * DPI / 72, LINE)
            run = []
