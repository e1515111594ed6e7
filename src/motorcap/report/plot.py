"""Figures drawn without matplotlib: panels of lines, points, bars, bands, rules, notes and heat
maps with their axes, as PNG (Pillow) and SVG, from one layout.

Importing matplotlib takes 0.5–1 s and drawing one of the report's figures with it another
0.3–1 s (making tick marks, laying out text), longer than the study they show.  This draws a
figure in a few hundredths of a second and keeps what a reader expects from matplotlib: its
tick positions (:func:`nice_ticks`) and labels (:func:`tick_labels`), decades on a log axis,
its font (DejaVu Sans, from matplotlib's own files when installed), its colour maps
(:mod:`.colormaps`) and how it picks a value's colour, and a legend placed where it covers
the fewest points.  ``tests/test_plot.py`` checks these against matplotlib itself.

A figure function builds a :class:`Figure` of :class:`Axes` (plain data) and calls
:func:`png` or :func:`svg`.  Layout is in pixels of the finished figure (``DPI`` per inch),
measured from the texts themselves, so nothing runs into anything else; a PNG is drawn at
``SCALE`` times that size and reduced, which smooths lines and text as antialiasing does.
Every text drawn is returned with its box (:class:`Drawn`) for the tests.
"""

from __future__ import annotations

import base64
import importlib.util
import itertools
import math
import struct
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cache
from html import escape
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from motorcap.report.colormaps import colormap

DPI, SCALE = 100, 2
HATCH_PX = 10  # spacing of hatch lines (pixels)
COMPRESSION = 1  # zlib's level for the PNG: a third larger than its default, in a fifth of the time
MINUS = "\u2212"
PT = DPI / 72.0  # pixels per point
GRID = (235, 235, 235)  # matplotlib's grid (grey at 30 %) on white
CYCLE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b")  # matplotlib's first colours
Box = tuple[float, float, float, float]  # x0, y0, x1, y1 in pixels of the figure, y down
Color = tuple[int, int, int]
NAMED: dict[str, Color] = {"black": (0, 0, 0), "white": (255, 255, 255), "red": (255, 0, 0), "blue": (0, 0, 255),
                           "grey": (128, 128, 128), "orange": (255, 165, 0)}


def rgb(color: str | Color) -> Color:
    """``"#rrggbb"``, a name of :data:`NAMED`, or a grey level ``"0.5"`` as 8-bit RGB."""
    if isinstance(color, tuple):
        return color
    if color.startswith("#"):
        return (int(color[1:3], 16), int(color[3:5], 16), int(color[5:7], 16))
    if color in NAMED:
        return NAMED[color]
    level = round(float(color) * 255)
    return (level, level, level)


# --- marks -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Line:
    """A line through ``(x, y)``, broken where a value is not finite; ``width`` in points; with
    ``marker`` (of :class:`Points`, ``size`` points across) at every vertex too."""

    x: np.ndarray
    y: np.ndarray
    color: str = CYCLE[0]
    width: float = 1.5
    dash: bool = False
    label: str = ""
    marker: str | None = None
    size: float = 6.0


@dataclass(frozen=True)
class Points:
    """Markers at ``(x, y)``: ``marker`` one of ``o ^ s * x .``, ``size`` in points (matplotlib's
    ``ms``); ``edge`` a colour of the outline (``color=None``: hollow)."""

    x: np.ndarray
    y: np.ndarray
    marker: str = "o"
    color: str | None = CYCLE[0]
    size: float = 6.0
    edge: str | None = None
    edge_width: float = 1.0
    label: str = ""


@dataclass(frozen=True)
class Band:
    """A vertical band from ``x0`` to ``x1`` over the panel's height."""

    x0: float
    x1: float
    color: str = "orange"
    alpha: float = 0.2
    label: str = ""


@dataclass(frozen=True)
class Rule:
    """A line across the panel at ``at`` (vertical: along y at x = ``at``)."""

    at: float
    vertical: bool = False
    color: str = "0.5"
    width: float = 1.0
    dash: bool = True
    label: str = ""


@dataclass(frozen=True)
class Bars:
    """Bars centred at ``at`` (``thickness`` across, in data units) from ``start`` to
    ``start + length``: horizontal (along x) unless ``vertical``."""

    at: np.ndarray
    start: np.ndarray
    length: np.ndarray
    color: str = "#1b9e77"
    label: str = ""
    thickness: float = 0.8
    vertical: bool = False
    alpha: float = 1.0


@dataclass(frozen=True)
class Note:
    """``text`` at ``(x, y)`` (data), its lower-left corner ``offset`` points away."""

    x: float
    y: float
    text: str
    size: float = 6.0
    offset: tuple[float, float] = (4.0, 4.0)


@dataclass(frozen=True)
class Heat:
    """``values`` of shape ``(len(y), len(x))`` over cells centred on ``x`` and ``y`` (evenly
    spaced), rows from the bottom up, with a colour bar; NaN blank.  ``limits``: the colour
    scale's (None: the finite values' range); ``extend``: arrows on the bar for values beyond
    them.  ``hatches``: boolean masks of ``values``' shape and their pattern, ``"xx"`` or ``"//"``."""

    values: np.ndarray
    x: np.ndarray
    y: np.ndarray
    cmap: str = "viridis"
    limits: tuple[float, float] | None = None
    extend: bool = False
    hatches: tuple[tuple[np.ndarray, str], ...] = ()
    label: str = ""  # the colour bar's


Mark = Line | Points | Band | Rule | Bars | Note | Heat


@dataclass
class Axes:
    """One panel (plain data a figure function fills in, then draws): its marks (drawn in
    order) and how its axes read.  ``legend``: the marks to
    list (their labels) and the font size, placed ``legend_at`` ``"best"`` (inside, over the
    fewest points) or ``"below"`` (under the panel, ``legend_columns`` wide, no frame).
    ``yticks``: fixed positions, labels and font size (a bar chart's categories)."""

    marks: list[Mark] = field(default_factory=list)
    title: str = ""
    title_size: float | None = None
    xlabel: str = ""
    ylabel: str = ""
    xlog: bool = False
    ylog: bool = False
    xlim: tuple[float, float] | None = None
    ylim: tuple[float, float] | None = None
    margins: tuple[float, float] = (0.05, 0.05)
    yticks: tuple[np.ndarray, list[str], float] | None = None
    legend: tuple[list[Mark], float] | None = None
    legend_at: str = "best"
    legend_columns: int = 1
    y_power_limits: tuple[int, int] | None = None  # the figure's otherwise

    def add(self, *marks: Mark) -> Axes:
        self.marks.extend(marks)
        return self

    def labelled(self) -> list[Mark]:
        """The marks with a label, in order."""
        return [m for m in self.marks if getattr(m, "label", "") and not isinstance(m, Heat)]

    def limits(self, vertical: bool) -> tuple[float, float]:
        """The axis' range: as set, else the marks' with the margins (in log space on a log axis)."""
        fixed = self.ylim if vertical else self.xlim
        if fixed is not None:
            return fixed
        log = self.ylog if vertical else self.xlog
        values, tight = _extent(self.marks, vertical)
        v = values[np.isfinite(values) & ((values > 0) if log else True)]
        if not v.size:
            return (1.0, 10.0) if log else (0.0, 1.0)
        lo, hi = float(v.min()), float(v.max())
        if tight:
            return _nonsingular(lo, hi, log)
        pad = self.margins[1 if vertical else 0]
        if log:
            a, b = math.log10(lo), math.log10(hi)
            d = (b - a) or 1.0
            return 10.0 ** max(a - pad * d, -307.0), 10.0 ** min(b + pad * d, 307.0)
        d = hi - lo
        padded = (lo - pad * d, hi + pad * d)
        return _nonsingular(*(padded if np.all(np.isfinite(padded)) else (lo, hi)), log)


def _nonsingular(lo: float, hi: float, log: bool) -> tuple[float, float]:
    if hi > lo:
        return lo, hi
    if log:
        return lo / 10.0, hi * 10.0
    pad = 0.05 * abs(lo)
    if not lo - pad < lo:  # zero, or so small that 5 % of it is nothing
        pad = 0.5
    return lo - pad, hi + pad


def _extent(marks: list[Mark], vertical: bool) -> tuple[np.ndarray, bool]:
    """The values the marks span along one axis, and whether they fix it exactly (a heat map)."""
    out: list[np.ndarray] = []
    for m in marks:
        if isinstance(m, Heat):
            return np.array(_edges(m.y if vertical else m.x)), True
        if isinstance(m, Line | Points):
            out.append(np.asarray(m.y if vertical else m.x, dtype=float).ravel())
        elif isinstance(m, Bars):
            across = np.concatenate([m.at - m.thickness / 2, m.at + m.thickness / 2])
            along = np.concatenate([m.start, m.start + m.length])
            out.append(along if vertical == m.vertical else across)
        elif isinstance(m, Band) and not vertical:
            out.append(np.array([m.x0, m.x1]))
        elif isinstance(m, Rule) and m.vertical != vertical:
            out.append(np.array([m.at]))
    return (np.concatenate(out) if out else np.array([])), False


@dataclass
class Figure:
    """Panels, row by row on ``grid_shape`` (rows, columns; ``None``: an empty cell), in a
    figure of ``size_in`` inches, under ``title``.  ``font_pt``: tick labels and axis labels; titles
    1.2 times that.  ``power_limits``: a linear axis takes a power of ten out of its labels
    outside 10^lo..10^hi (matplotlib's ``axes.formatter.limits``).  ``grid``: grid lines."""

    size_in: tuple[float, float]
    panels: list[Axes | None]
    grid_shape: tuple[int, int] = (1, 1)
    title: str = ""
    font_pt: float = 9.0
    power_limits: tuple[int, int] = (-5, 6)
    grid: bool = True


@dataclass(frozen=True)
class Drawn:
    """A drawn figure: its bytes, its ``size`` in pixels, every text with its box, and the box of
    every panel's plotting area (in the order of :attr:`Figure.panels`, empty cells left out)."""

    data: bytes
    size: tuple[int, int]
    texts: tuple[tuple[str, Box], ...]
    panels: tuple[Box, ...]


def grid(n: int, size_in: tuple[float, float] | None = None, **kw: Any) -> Figure:
    """A figure of ``n`` panels two to a row (one alone), ``8 × 3`` inches a row by default."""
    cols = 2 if n > 1 else 1
    rows = math.ceil(n / cols)
    panels: list[Axes | None] = [Axes() for _ in range(n)]
    return Figure(size_in or (8.0, 3.0 * rows), panels, (rows, cols), **kw)


# --- ticks -------------------------------------------------------------------------------------


def nice_ticks(lo: float, hi: float, most: int) -> np.ndarray:
    """Ticks inside ``[lo, hi]`` at multiples of 1, 2, 2.5 or 5 times a power of ten: the
    finest step that gives at most ``most`` intervals, or a finer one should that leave fewer
    than two ticks inside.  matplotlib's ``MaxNLocator(most, steps=[1, 2, 2.5, 5, 10])`` (its
    default for linear axes), restricted to the range."""
    if not hi > lo or not math.isfinite(hi - lo):
        return np.array([lo, hi]) if hi > lo else np.array([lo])
    raw = (hi - lo) / max(most, 1)
    power = 10.0 ** math.floor(math.log10(raw))
    steps = [m * power for m in (0.1, 0.2, 0.25, 0.5, 1.0, 2.0, 2.5, 5.0, 10.0)]
    first = next(i for i, step in enumerate(steps) if step >= raw)
    mean = (lo + hi) / 2  # counted from a round offset near a range far from zero, as matplotlib
    offset = math.copysign(10.0 ** math.floor(math.log10(abs(mean))), mean) if abs(mean) >= 100 * (hi - lo) else 0.0
    ticks = np.array([lo])
    for step in steps[first::-1]:
        k = np.arange(math.floor((lo - offset) / step) - 1, math.ceil((hi - offset) / step) + 2)
        ticks = offset + k * step
        slack = 1e-9 * (hi - lo)  # an end that rounding put a hair outside is in
        ticks = ticks[(ticks >= lo - slack) & (ticks <= hi + slack)]
        if ticks.size >= 2:
            break
    return ticks


def tick_labels(ticks: np.ndarray, power_limits: tuple[int, int] = (-5, 6)) -> tuple[list[str], str]:
    """Labels of ``ticks`` and the power of ten taken out of them (``"1e−5"``, or ``""``): what
    matplotlib's ``ScalarFormatter`` shows without an offset.  A power of ten is taken out when
    the largest tick's is at most ``power_limits[0]`` or at least ``power_limits[1]``; the
    decimals are the fewest that print every tick to a thousandth of their range; the minus
    sign is Unicode's."""
    biggest = float(np.max(np.abs(ticks))) if ticks.size else 0.0
    power = math.floor(math.log10(biggest)) if biggest > 0 else 0
    exponent = power if power <= power_limits[0] or power >= power_limits[1] else 0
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


def log_ticks(lo: float, hi: float, most: int = 9) -> tuple[np.ndarray, list[str], np.ndarray]:
    """A log axis' labelled ticks (decades, as ``10^k``; every second, third... decade should
    there be more than ``most``, as matplotlib's ``LogLocator`` thins them), and its minor
    ticks: 2–9 of each decade, or 2 and 5 over more than two decades (unlabelled)."""
    a, b = math.floor(math.log10(lo)), math.ceil(math.log10(hi))
    decades = 10.0 ** np.arange(a, b + 1)
    inside = decades[(decades >= lo * (1 - 1e-12)) & (decades <= hi * (1 + 1e-12))]
    if inside.size > most:
        stride = math.ceil(inside.size / max(most, 1))
        inside = inside[(np.round(np.log10(inside)).astype(int) % stride) == 0] if inside.size else inside
    subs = (2.0, 5.0) if hi / lo > 100.0 else tuple(float(s) for s in range(2, 10))
    minor = np.array([d * s for d in decades for s in subs])
    minor = minor[(minor >= lo) & (minor <= hi)]
    if inside.size >= 2:
        return inside, [f"10^{round(math.log10(d))}" for d in inside], minor
    # under two decades in view: the 1, 2, 5 of each decade labelled as plain numbers
    ticks = np.array([d * s for d in decades for s in (1.0, 2.0, 5.0)])
    ticks = ticks[(ticks >= lo) & (ticks <= hi)]
    return ticks, [f"{t:g}".replace("-", MINUS) for t in ticks], minor


# --- text --------------------------------------------------------------------------------------


@cache
def _font(points: float, scale: int) -> ImageFont.FreeTypeFont:
    """DejaVu Sans at ``points``, ``scale`` pixels per figure pixel: matplotlib's own file, found
    without importing it; Pillow's bundled font should it be missing."""
    size = max(1, round(points * PT * scale))
    spec = importlib.util.find_spec("matplotlib")
    if spec is not None and spec.origin is not None:
        path = Path(spec.origin).parent / "mpl-data" / "fonts" / "ttf" / "DejaVuSans.ttf"
        if path.is_file():
            return ImageFont.truetype(str(path), size)
    return ImageFont.load_default(size)  # type: ignore[return-value]


def _parts(text: str) -> list[tuple[str, bool]]:
    """``"10^-5"`` as ``[("10", False), ("−5", True)]`` (True: a superscript); other text whole."""
    if text.startswith("10^"):
        return [("10", False), (text[3:].replace("-", MINUS), True)]
    return [(text, False)]


@cache
def text_width(text: str, points: float) -> float:
    """The width of one line of ``text`` at ``points``, in figure pixels (as drawn: at its size)."""
    return sum(_font(points * (0.7 if sup else 1.0), 1).getlength(t) for t, sup in _parts(text))


def line_height(points: float) -> float:
    return 1.2 * points * PT


# --- backends ----------------------------------------------------------------------------------


class _Backend:
    """What the layout draws with: coordinates in figure pixels."""

    def __init__(self, size: tuple[int, int]) -> None:
        self.size = size
        self.texts: list[tuple[str, Box]] = []

    def text(self, x: float, y: float, text: str, points: float, anchor: str = "mm", vertical: bool = False,
             color: Color = (0, 0, 0)) -> None:
        """``text`` (lines 1.2 font sizes apart, each aligned as the block) with its box's
        ``anchor`` at ``(x, y)``: horizontal l/m/r and vertical t/m/b."""
        lines = text.split("\n")
        h = points * PT * 1.17  # DejaVu's ascent + descent
        widths = [text_width(t, points) for t in lines]
        w, block = max(widths), h + (len(lines) - 1) * line_height(points)
        bw, bh = (block, w) if vertical else (w, block)
        x0 = x - {"l": 0.0, "m": bw / 2, "r": bw}[anchor[0]]
        y0 = y - {"t": 0.0, "m": bh / 2, "b": bh}[anchor[1]]
        for k, (line, lw) in enumerate(zip(lines, widths, strict=True)):
            shift = {"l": 0.0, "m": (w - lw) / 2, "r": w - lw}[anchor[0]]
            if vertical:
                self._text((x0 + k * line_height(points), y0 + w - shift - lw, x0 + k * line_height(points) + h,
                            y0 + w - shift), line, points, True, color)
            else:
                top = y0 + k * line_height(points)
                self._text((x0 + shift, top, x0 + shift + lw, top + h), line, points, False, color)
        self.texts.append((text, (x0, y0, x0 + bw, y0 + bh)))

    def _text(self, box: Box, text: str, points: float, vertical: bool, color: Color) -> None:
        raise NotImplementedError

    def line(self, points: Sequence[tuple[float, float]], width: float, color: Color, dash: bool = False) -> None:
        raise NotImplementedError

    def polygon(self, points: Sequence[tuple[float, float]], fill: Color | None, edge: Color | None,
                width: float = 1.0, alpha: float = 1.0) -> None:
        raise NotImplementedError

    def ellipse(self, x: float, y: float, r: float, fill: Color | None, edge: Color | None, width: float) -> None:
        raise NotImplementedError

    def image(self, box: Box, picture: Image.Image) -> None:
        raise NotImplementedError

    def clip(self, box: Box | None) -> None:
        """Marks drawn from now on are cut at ``box`` (None: no longer)."""
        raise NotImplementedError

    def finish(self, panels: list[Box]) -> Drawn:
        raise NotImplementedError

    def rect(self, box: Box, fill: Color | None, edge: Color | None, width: float = 1.0, alpha: float = 1.0) -> None:
        x0, y0, x1, y1 = box
        self.polygon([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], fill, edge, width, alpha)


class _Png(_Backend):
    """Pillow at ``SCALE`` times the size.  A panel's marks are drawn on a copy of its area (cut
    at its edges, colours with alpha blended) pasted back; texts are drawn at their own size
    onto the reduced image."""

    def __init__(self, size: tuple[int, int]) -> None:
        super().__init__(size)
        self.base = Image.new("RGB", (size[0] * SCALE, size[1] * SCALE), "white")
        self.target, self.corner = self.base, (0, 0)  # what is drawn on, and its place on the figure
        self.draw = ImageDraw.Draw(self.base, "RGBA")
        self.pending: list[tuple[Box, str, float, bool, Color]] = []

    def _xy(self, x: float, y: float) -> tuple[float, float]:
        return (x * SCALE - self.corner[0], y * SCALE - self.corner[1])

    def _text(self, box: Box, text: str, points: float, vertical: bool, color: Color) -> None:
        self.pending.append((box, text, points, vertical, color))  # drawn on the reduced image

    @staticmethod
    def _draw_text(image: Image.Image, draw: ImageDraw.ImageDraw, box: Box, text: str, points: float,
                   vertical: bool, color: Color) -> None:
        """One text onto the finished image, at its own size: FreeType's hinting and antialiasing
        (text drawn large and reduced would look thinner, and cost four times the glyphs)."""
        font, small = _font(points, 1), _font(points * 0.7, 1)
        ascent = float(font.getmetrics()[0])
        if vertical:
            strip = Image.new("L", (round(text_width(text, points)) + 2, round(points * PT * 1.17) + 2), 0)
            _glyphs(ImageDraw.Draw(strip), 1.0, 1.0 + ascent, text, font, small, 255)
            strip = strip.rotate(90, expand=True)
            at = (round(box[0]), round(box[1]))
            image.paste(color, (at[0], at[1], at[0] + strip.width, at[1] + strip.height), strip)
        else:
            _glyphs(draw, box[0], box[1] + ascent, text, font, small, color)

    def line(self, points: Sequence[tuple[float, float]], width: float, color: Color, dash: bool = False) -> None:
        px = [self._xy(x, y) for x, y in points]
        w = max(1, round(width * PT * SCALE))
        for run in (_dashes(px, 3.7 * width * PT * SCALE, 1.6 * width * PT * SCALE) if dash else [px]):
            if len(run) > 1:
                self.draw.line(run, fill=color, width=w, joint="curve")

    def polygon(self, points: Sequence[tuple[float, float]], fill: Color | None, edge: Color | None,
                width: float = 1.0, alpha: float = 1.0) -> None:
        px = [self._xy(x, y) for x, y in points]
        a = round(255 * alpha)
        self.draw.polygon(px, fill=None if fill is None else (*fill, a),
                             outline=None if edge is None else (*edge, 255), width=max(1, round(width * PT * SCALE)))

    def ellipse(self, x: float, y: float, r: float, fill: Color | None, edge: Color | None, width: float) -> None:
        cx, cy = self._xy(x, y)
        rr = r * SCALE
        self.draw.ellipse((cx - rr, cy - rr, cx + rr, cy + rr), fill=fill, outline=edge,
                             width=max(1, round(width * PT * SCALE)) if edge is not None else 0)

    def image(self, box: Box, picture: Image.Image) -> None:
        x0, y0, x1, y1 = (round(v * SCALE) for v in box)
        picture = picture.resize((x1 - x0, y1 - y0), Image.Resampling.NEAREST)
        self.target.paste(picture, (x0 - self.corner[0], y0 - self.corner[1]))

    def clip(self, box: Box | None) -> None:
        if box is None:
            self.base.paste(self.target, self.corner)
            self.target, self.corner = self.base, (0, 0)
        else:
            x0, y0, x1, y1 = (round(v * SCALE) for v in box)
            self.target, self.corner = self.base.crop((x0, y0, x1, y1)), (x0, y0)
        self.draw = ImageDraw.Draw(self.target, "RGBA")

    def finish(self, panels: list[Box]) -> Drawn:
        image = self.base.reduce(SCALE)
        draw = ImageDraw.Draw(image)
        for args in self.pending:
            self._draw_text(image, draw, *args)
        return Drawn(png_bytes(image), self.size, tuple(self.texts), tuple(panels))


def png_bytes(image: Image.Image) -> bytes:
    """The PNG file of an RGB or RGBA image, no metadata: every row filtered "Up" (its bytes less
    the row above's, modulo 256: the figures' white and their horizontal runs become zeros) and
    deflated at :data:`COMPRESSION`.  Half the time of Pillow's encoder, whose adaptive filter
    tries five per row, for files 4 % larger."""
    rgb = image if image.mode in ("RGB", "RGBA") else image.convert("RGB")
    pixels = np.asarray(rgb)
    height, width = pixels.shape[:2]
    rows = pixels.reshape(height, -1)
    filtered = np.empty((height, rows.shape[1] + 1), dtype=np.uint8)
    filtered[:, 0] = 2  # the filter of every row: Up
    filtered[0, 1:] = rows[0]
    np.subtract(rows[1:], rows[:-1], out=filtered[1:, 1:])  # uint8 wraps as PNG's filter does

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    header = struct.pack(">IIBBBBB", width, height, 8, 6 if rgb.mode == "RGBA" else 2, 0, 0, 0)
    data = zlib.compress(filtered.tobytes(), COMPRESSION)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", data) + chunk(b"IEND", b"")


def _glyphs(draw: ImageDraw.ImageDraw, x: float, baseline: float, text: str, font: ImageFont.FreeTypeFont,
            small: ImageFont.FreeTypeFont, fill: Color | int) -> None:
    """``text`` from ``x`` on ``baseline``; a superscript (of ``10^k``) in ``small``, raised."""
    raise_by = 0.62 * float(font.getmetrics()[0])
    for part, sup in _parts(text):
        f = small if sup else font
        draw.text((x, baseline - (raise_by if sup else 0.0)), part, fill=fill, font=f, anchor="ls")
        x += f.getlength(part)


def _dashes(points: list[tuple[float, float]], on: float, off: float) -> list[list[tuple[float, float]]]:
    """A polyline cut into dashes ``on`` long with gaps ``off`` (matplotlib's ``--``)."""
    runs: list[list[tuple[float, float]]] = [[]]
    phase, drawing = 0.0, True
    for (ax, ay), (bx, by) in itertools.pairwise(points):
        length = math.hypot(bx - ax, by - ay)
        at = 0.0
        while at < length:
            left = (on if drawing else off) - phase
            step = min(left, length - at)
            x0, y0 = ax + (bx - ax) * at / length, ay + (by - ay) * at / length
            x1, y1 = ax + (bx - ax) * (at + step) / length, ay + (by - ay) * (at + step) / length
            if drawing:
                if not runs[-1]:
                    runs[-1].append((x0, y0))
                runs[-1].append((x1, y1))
            at += step
            phase += step
            if phase >= (on if drawing else off) - 1e-9:
                phase, drawing = 0.0, not drawing
                if not drawing:
                    runs.append([])
    return [r for r in runs if len(r) > 1]


def _hex(c: Color) -> str:
    return "#{:02x}{:02x}{:02x}".format(*c)


class _Svg(_Backend):
    """SVG elements in figure pixels (text as text, in DejaVu Sans: the layout's metrics)."""

    def __init__(self, size: tuple[int, int]) -> None:
        super().__init__(size)
        self.out: list[str] = []
        self.labels: list[str] = []  # texts: written last, over every mark and unclipped, as in the PNG
        self.clips = 0

    def _text(self, box: Box, text: str, points: float, vertical: bool, color: Color) -> None:
        size = points * PT
        parts = "".join(f'<tspan font-size="{0.7 * size:.2f}" dy="{-0.4 * size:.2f}">{escape(t)}</tspan>' if sup
                        else escape(t) for t, sup in _parts(text))
        if vertical:
            x, y = box[0] + 0.93 * size, box[3]
            self.labels.append(f'<text x="{x:.2f}" y="{y:.2f}" font-size="{size:.2f}" fill="{_hex(color)}" '
                               f'transform="rotate(-90 {x:.2f} {y:.2f})">{parts}</text>')
        else:
            self.labels.append(f'<text x="{box[0]:.2f}" y="{box[1] + 0.93 * size:.2f}" font-size="{size:.2f}" '
                               f'fill="{_hex(color)}">{parts}</text>')

    def line(self, points: Sequence[tuple[float, float]], width: float, color: Color, dash: bool = False) -> None:
        d = " ".join(f"{x:.2f},{y:.2f}" for x, y in points)
        style = f' stroke-dasharray="{3.7 * width * PT:.2f},{1.6 * width * PT:.2f}"' if dash else ""
        self.out.append(f'<polyline points="{d}" fill="none" stroke="{_hex(color)}" stroke-width="{width * PT:.2f}" '
                        f'stroke-linejoin="round"{style}/>')

    def polygon(self, points: Sequence[tuple[float, float]], fill: Color | None, edge: Color | None,
                width: float = 1.0, alpha: float = 1.0) -> None:
        d = " ".join(f"{x:.2f},{y:.2f}" for x, y in points)
        self.out.append(f'<polygon points="{d}" fill="{"none" if fill is None else _hex(fill)}" '
                        f'fill-opacity="{alpha:g}" stroke="{"none" if edge is None else _hex(edge)}" '
                        f'stroke-width="{width * PT:.2f}"/>')

    def ellipse(self, x: float, y: float, r: float, fill: Color | None, edge: Color | None, width: float) -> None:
        face, line = "none" if fill is None else _hex(fill), "none" if edge is None else _hex(edge)
        self.out.append(f'<circle cx="{x:.2f}" cy="{y:.2f}" r="{r:.2f}" fill="{face}" stroke="{line}" '
                        f'stroke-width="{width * PT:.2f}"/>')

    def image(self, box: Box, picture: Image.Image) -> None:
        data = base64.b64encode(png_bytes(picture)).decode()
        self.out.append(f'<image x="{box[0]:.2f}" y="{box[1]:.2f}" width="{box[2] - box[0]:.2f}" '
                        f'height="{box[3] - box[1]:.2f}" preserveAspectRatio="none" style="image-rendering:pixelated" '
                        f'href="data:image/png;base64,{data}"/>')

    def clip(self, box: Box | None) -> None:
        if box is None:
            self.out.append("</g>")
            return
        self.clips += 1
        x0, y0, x1, y1 = box
        self.out.append(f'<clipPath id="c{self.clips}"><rect x="{x0:.2f}" y="{y0:.2f}" width="{x1 - x0:.2f}" '
                        f'height="{y1 - y0:.2f}"/></clipPath><g clip-path="url(#c{self.clips})">')

    def finish(self, panels: list[Box]) -> Drawn:
        w, h = self.size
        head = (f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" '
                'font-family="DejaVu Sans, Bitstream Vera Sans, sans-serif">'
                f'<rect width="{w}" height="{h}" fill="white"/>')
        body = "".join(self.out) + "".join(self.labels)
        return Drawn((head + body + "</svg>\n").encode(), self.size, tuple(self.texts), tuple(panels))


# --- layout and drawing ------------------------------------------------------------------------


TICK, PAD = 3.5 * PT, 3.5 * PT  # tick length, gap to its label (pixels)
LEGEND_ROW = 1.17 + 0.5  # a legend entry: its text, and half a font size apart (matplotlib's labelspacing)


@dataclass
class _Scale:
    """One axis: data to pixels."""

    lo: float
    hi: float
    start: float  # pixel of lo
    end: float  # pixel of hi
    log: bool

    def __call__(self, values: Any) -> np.ndarray:
        v = np.array(values, dtype=float, ndmin=1)
        if self.log:
            with np.errstate(divide="ignore", invalid="ignore"):
                f = (np.log10(v) - math.log10(self.lo)) / (math.log10(self.hi) - math.log10(self.lo))
        else:
            f = (v - self.lo) / (self.hi - self.lo)
        out: np.ndarray = self.start + f * (self.end - self.start)
        out[~np.isfinite(out)] = np.nan  # not drawn
        clipped: np.ndarray = np.clip(out, -1e6, 1e6)  # far outside the figure: cut there, its direction kept
        return clipped


@dataclass
class _Ticks:
    at: np.ndarray
    labels: list[str]
    exponent: str
    minor: np.ndarray
    size: float


def _axis_ticks(ax: Axes, vertical: bool, lo: float, hi: float, length: float, fig: Figure) -> _Ticks:
    if vertical and ax.yticks is not None:
        fixed, names, size = ax.yticks
        return _Ticks(np.asarray(fixed, dtype=float), list(names), "", np.array([]), size)
    if ax.ylog if vertical else ax.xlog:
        size = fig.font_pt
        most = _tick_count(length, size, vertical)
        while True:
            at, labels, minor = log_ticks(lo, hi, most)
            if most == 1 or _apart(at, labels, size, vertical, length, _Scale(lo, hi, 0.0, 1.0, True)):
                return _Ticks(at, labels, "", minor, size)
            most -= 1
    limits = ax.y_power_limits if vertical and ax.y_power_limits else fig.power_limits
    return _linear_ticks(lo, hi, length, vertical, limits, fig.font_pt)


def _linear_ticks(lo: float, hi: float, length: float, vertical: bool, limits: tuple[int, int],
                  size: float) -> _Ticks:
    """matplotlib's count of ticks (:func:`_tick_count`), fewer should their labels then touch."""
    most = _tick_count(length, size, vertical)
    while True:
        at = nice_ticks(lo, hi, most)
        labels, exponent = tick_labels(at, limits)
        if most == 1 or _apart(at, labels, size, vertical, length, _Scale(lo, hi, 0.0, 1.0, False)):
            return _Ticks(at, labels, exponent, np.array([]), size)
        most -= 1


def _tick_count(length: float, size: float, vertical: bool) -> int:
    """matplotlib's most ticks on an axis: its length over three label heights across, two up,
    at most nine."""
    return min(max(int(length / PT / (size * (2 if vertical else 3))), 1), 9)


def _apart(at: np.ndarray, labels: list[str], size: float, vertical: bool, length: float, unit: _Scale) -> bool:
    """Whether tick labels at ``at`` keep 4 pixels apart on an axis ``length`` long (``unit``:
    the axis' data to 0..1)."""
    if at.size < 2:
        return True
    gaps = np.diff(unit(at)) * length
    across = [line_height(size)] * len(labels) if vertical else [text_width(t, size) for t in labels]
    need = (np.array(across[:-1]) + np.array(across[1:])) / 2 + 4
    return bool(np.all(np.abs(gaps) >= need))


def _exponent_gap(points: float) -> float:
    """Between a power of ten over an axis and the axis' top: clear of its top tick label's upper half."""
    return 0.6 * points * PT * 1.17 + 2


def _heat(ax: Axes) -> Heat | None:
    return next((m for m in ax.marks if isinstance(m, Heat)), None)


def _draw(fig: Figure, out: _Backend) -> Drawn:
    W, H = out.size
    font = fig.font_pt
    title_pt = 1.2 * font
    top = 0.0
    if fig.title and not fig.panels:  # a figure that only says something says it in its middle
        out.text(W / 2, H / 2, fig.title, title_pt, "mm")
    elif fig.title:
        out.text(W / 2, 6, fig.title, title_pt, "mt")
        top = 6 + (fig.title.count("\n") + 1) * line_height(title_pt) + 4
    rows, cols = fig.grid_shape
    boxes: list[Box] = []
    for i, ax in enumerate(fig.panels):
        if ax is None:
            continue
        r, c = divmod(i, cols)
        cell = (c * W / cols, top + r * (H - top) / rows, (c + 1) * W / cols, top + (r + 1) * (H - top) / rows)
        boxes.append(_panel(fig, ax, cell, out))
    return out.finish(boxes)


def _panel(fig: Figure, ax: Axes, cell: Box, out: _Backend) -> Box:
    """Lay out and draw one panel in ``cell``; returns its plotting area."""
    font = fig.font_pt
    title_pt = ax.title_size or 1.2 * font
    heat = _heat(ax)
    ylo, yhi = ax.limits(vertical=True)
    xlo, xhi = ax.limits(vertical=False)
    title_lines = ax.title.split("\n") if ax.title else []
    below = ax.legend is not None and ax.legend_at == "below"
    legend_h = _legend_size(ax)[1] if below else 0.0
    x_label_lines = ax.xlabel.split("\n") if ax.xlabel else []
    y0 = cell[1] + 6 + len(title_lines) * line_height(title_pt) + 4
    x_power = bool(_axis_ticks(ax, False, xlo, xhi, 0.8 * (cell[2] - cell[0]), fig).exponent)
    y1 = cell[3] - (TICK + PAD + line_height(font) + (len(x_label_lines) + x_power) * line_height(font) + 8
                    + legend_h)
    def vertical_ticks() -> tuple[_Ticks, _Ticks | None]:  # the y axis', the colour bar's
        return (_axis_ticks(ax, True, ylo, yhi, y1 - y0, fig),
                None if heat is None else _bar_ticks(heat, y1 - y0, fig))

    yt, bt = vertical_ticks()
    exponent_room = bool(yt.exponent or (bt is not None and bt.exponent))
    if exponent_room:  # the power of ten's line above the axis; the ticks again for the shorter axis
        y0 += line_height(font) + _exponent_gap(font)
        yt, bt = vertical_ticks()
    label_w = max((text_width(t, yt.size) for t in yt.labels), default=0.0)
    x0 = cell[0] + 8 + (line_height(font) + 4 if ax.ylabel else 0.0) + label_w + TICK + PAD
    x1 = cell[2] - 12
    bar: tuple[Box, _Ticks, tuple[float, float]] | None = None
    if heat is not None and bt is not None:
        limits = _heat_limits(heat)
        bar_w = 0.0375 * (cell[2] - cell[0])
        right = x1 - max((text_width(t, font) for t in bt.labels), default=0.0) - TICK - PAD
        if heat.label:
            right -= line_height(font) + 4
        bar = ((right - bar_w, y0, right, y1), bt, limits)
        x1 = right - bar_w - 0.05 * (cell[2] - cell[0])
    xt = _axis_ticks(ax, False, xlo, xhi, x1 - x0, fig)
    if xt.labels and xhi > xlo:  # the last tick label inside the figure: the axis made shorter
        at = x0 + (x1 - x0) * float(_Scale(xlo, xhi, 0.0, 1.0, ax.xlog)(xt.at[-1])[0])
        over = at + text_width(xt.labels[-1], xt.size) / 2 - (cell[2] - 2)
        if over > 0:
            x1 -= over
            xt = _axis_ticks(ax, False, xlo, xhi, x1 - x0, fig)
    box = (x0, y0, x1, y1)
    xs, ys = _Scale(xlo, xhi, x0, x1, ax.xlog), _Scale(ylo, yhi, y1, y0, ax.ylog)
    black = (0, 0, 0)
    if fig.grid and heat is None:
        for t in xt.at:
            out.line([(float(xs(t)[0]), y0), (float(xs(t)[0]), y1)], 0.8, GRID)
        if ax.yticks is None:
            for t in yt.at:
                out.line([(x0, float(ys(t)[0])), (x1, float(ys(t)[0]))], 0.8, GRID)
    out.clip(box)
    for m in ax.marks:
        _mark(m, xs, ys, box, out)
    out.clip(None)
    out.rect(box, None, black, 0.8)
    for t, label in zip(xt.at, xt.labels, strict=True):
        x = float(xs(t)[0])
        out.line([(x, y1), (x, y1 + TICK)], 0.8, black)
        out.text(x, y1 + TICK + PAD, label, xt.size, "mt")
    for t in xt.minor:
        x = float(xs(t)[0])
        out.line([(x, y1), (x, y1 + 0.57 * TICK)], 0.6, black)
    for t, label in zip(yt.at, yt.labels, strict=True):
        y = float(ys(t)[0])
        out.line([(x0, y), (x0 - TICK, y)], 0.8, black)
        out.text(x0 - TICK - PAD, y, label, yt.size, "rm")
    for t in yt.minor:
        y = float(ys(t)[0])
        out.line([(x0, y), (x0 - 0.57 * TICK, y)], 0.6, black)
    if yt.exponent:
        out.text(x0, y0 - _exponent_gap(font), yt.exponent, font, "lb")
    below_ticks = y1 + TICK + PAD + line_height(xt.size) + 2  # under the x tick labels
    if xt.exponent:
        out.text(x1, below_ticks, xt.exponent, font, "rt")
        below_ticks += line_height(font)
    above = y0 - 5 - (line_height(font) + _exponent_gap(font) if exponent_room else 0.0)
    if ax.title:
        out.text((x0 + x1) / 2, above, ax.title, title_pt, "mb")
    if ax.xlabel:
        out.text((x0 + x1) / 2, below_ticks, ax.xlabel, font, "mt")
    if ax.ylabel:
        out.text(cell[0] + 8, (y0 + y1) / 2, ax.ylabel, font, "lm", vertical=True)
    if bar is not None and heat is not None:
        _colour_bar(heat, *bar, fig, out)
    if ax.legend is not None and ax.legend[0]:
        _legend(ax, box, xs, ys, out, below_ticks + len(x_label_lines) * line_height(font) + 4)
    return box


def _mark(m: Mark, xs: _Scale, ys: _Scale, box: Box, out: _Backend) -> None:
    if isinstance(m, Heat):
        out.image(box, _heat_image(m, box))
    elif isinstance(m, Band):
        a, b = float(xs(m.x0)[0]), float(xs(m.x1)[0])
        if math.isfinite(a) and math.isfinite(b):
            out.rect((a, box[1], b, box[3]), rgb(m.color), None, 0.0, m.alpha)
    elif isinstance(m, Rule):
        at = float((xs if m.vertical else ys)(m.at)[0])
        if math.isfinite(at):
            ends = [(at, box[1]), (at, box[3])] if m.vertical else [(box[0], at), (box[2], at)]
            out.line(ends, m.width, rgb(m.color), m.dash)
    elif isinstance(m, Bars):
        half = m.thickness / 2
        for at, start, length in zip(m.at, m.start, m.length, strict=True):
            if m.vertical:
                corners = (xs(at - half)[0], ys(start + length)[0], xs(at + half)[0], ys(start)[0])
            else:
                corners = (xs(start)[0], ys(at + half)[0], xs(start + length)[0], ys(at - half)[0])
            if all(math.isfinite(c) for c in corners):
                out.rect(tuple(float(c) for c in corners), rgb(m.color), None, 0.0, m.alpha)  # type: ignore[arg-type]
    elif isinstance(m, Line):
        px, py = xs(m.x), ys(m.y)
        run: list[tuple[float, float]] = []
        for a, b in [*zip(px, py, strict=True), (math.nan, math.nan)]:
            if math.isfinite(a) and math.isfinite(b):
                run.append((float(a), float(b)))
            elif run:
                for part in _inside(run if len(run) > 1 else run * 2, box, m.width * PT):
                    out.line(part, m.width, rgb(m.color), m.dash)
                run = []
        if m.marker is not None:
            _mark(Points(m.x, m.y, m.marker, m.color, m.size), xs, ys, box, out)
    elif isinstance(m, Points):
        for a, b in zip(xs(m.x), ys(m.y), strict=True):
            if math.isfinite(a) and math.isfinite(b):
                _marker(out, float(a), float(b), m)
    elif isinstance(m, Note):
        x, y = float(xs(m.x)[0]), float(ys(m.y)[0])
        if math.isfinite(x) and math.isfinite(y):
            out.text(x + m.offset[0] * PT, y - m.offset[1] * PT, m.text, m.size, "lb")


def _inside(points: list[tuple[float, float]], box: Box, pad: float) -> list[list[tuple[float, float]]]:
    """The parts of a polyline within ``box`` widened by ``pad`` (Liang–Barsky, segment by
    segment): what is drawn of a line, and all that is dashed."""
    x0, y0, x1, y1 = box[0] - pad, box[1] - pad, box[2] + pad, box[3] + pad
    runs: list[list[tuple[float, float]]] = [[]]
    for (ax, ay), (bx, by) in itertools.pairwise(points):
        dx, dy, t0, t1 = bx - ax, by - ay, 0.0, 1.0
        for p, q in ((-dx, ax - x0), (dx, x1 - ax), (-dy, ay - y0), (dy, y1 - ay)):
            if p == 0.0:
                t0, t1 = (t0, t1) if q >= 0.0 else (1.0, 0.0)
            elif p < 0.0:
                t0 = max(t0, q / p)
            else:
                t1 = min(t1, q / p)
        if t0 > t1:  # this segment misses the box
            if runs[-1]:
                runs.append([])
            continue
        start, end = (ax + t0 * dx, ay + t0 * dy), (ax + t1 * dx, ay + t1 * dy)
        if runs[-1] and runs[-1][-1] != start:  # it re-enters: a new part
            runs.append([])
        if not runs[-1]:
            runs[-1].append(start)
        runs[-1].append(end)
    return [r for r in runs if len(r) > 1]


def _marker(out: _Backend, x: float, y: float, m: Points) -> None:
    """One marker of ``m`` centred at ``(x, y)``, ``m.size`` points across (matplotlib's sizes)."""
    face = None if m.color is None else rgb(m.color)
    edge = rgb(m.edge) if m.edge is not None else face
    # matplotlib strokes a filled marker's outline (1 pt) in its face colour: half of it outside
    r = m.size * PT / 2 * (0.5 if m.marker == "." else 1.0) + (0.5 * m.edge_width * PT if m.edge is None else 0.0)
    if m.marker in "o.":
        out.ellipse(x, y, r, face, edge if m.edge is not None else None, m.edge_width)
    elif m.marker == "x":
        for dx in (-r, r):
            out.line([(x - dx * 0.7, y - r * 0.7), (x + dx * 0.7, y + r * 0.7)], m.edge_width, edge or (0, 0, 0))
    else:
        shape = {"^": [(0.0, -1.0), (0.866, 0.5), (-0.866, 0.5)],
                 "s": [(-0.707, -0.707), (0.707, -0.707), (0.707, 0.707), (-0.707, 0.707)],
                 "*": [(math.sin(k * math.pi / 5) * (1.0 if k % 2 == 0 else 0.382),
                        -math.cos(k * math.pi / 5) * (1.0 if k % 2 == 0 else 0.382)) for k in range(10)]}[m.marker]
        out.polygon([(x + r * a, y + r * b) for a, b in shape], face, edge if m.edge is not None else None,
                    m.edge_width)


def _legend(ax: Axes, box: Box, xs: _Scale, ys: _Scale, out: _Backend, below_at: float) -> None:
    """The legend's entries (handle, label) in a frame placed where it covers the fewest points
    (matplotlib's ``"best"``, in its order of places), or under the panel without a frame."""
    assert ax.legend is not None
    marks, size = ax.legend
    rows = math.ceil(len(marks) / ax.legend_columns)
    row_h, handle = LEGEND_ROW * size * PT, 2.0 * size * PT
    col_w, (w, h) = _legend_column(ax), _legend_size(ax)
    if ax.legend_at == "below":
        x0, y0, frame = box[0], below_at, False
    else:
        x0, y0 = _best_place(ax, box, xs, ys, (w, h))
        frame = True
    if frame:
        out.rect((x0, y0, x0 + w, y0 + h), (255, 255, 255), (204, 204, 204), 0.8, 0.8)
    for k, m in enumerate(marks):
        col, row = divmod(k, rows) if ax.legend_columns > 1 else (0, k)
        ex, ey = x0 + 0.4 * size * PT + col * col_w, y0 + 0.4 * size * PT + (row + 0.5) * row_h
        _handle(out, m, ex, ey, handle)
        out.text(ex + handle + 0.8 * size * PT, ey, _label(m), size, "lm")


def _legend_column(ax: Axes) -> float:
    """The width of a legend column: a handle, a gap, the longest label, a gap to the next."""
    assert ax.legend is not None
    marks, size = ax.legend
    return 2.8 * size * PT + max(text_width(_label(m), size) for m in marks) + 1.5 * size * PT


def _legend_size(ax: Axes) -> tuple[float, float]:
    """The legend's width and height (pixels), its frame's padding included."""
    if ax.legend is None or not ax.legend[0]:
        return 0.0, 0.0
    marks, size = ax.legend
    rows = math.ceil(len(marks) / ax.legend_columns)
    return (_legend_column(ax) * ax.legend_columns - 0.7 * size * PT,
            rows * LEGEND_ROW * size * PT + 0.8 * size * PT)


def _label(m: Mark) -> str:
    return str(getattr(m, "label", ""))


def _handle(out: _Backend, m: Mark, x: float, y: float, length: float) -> None:
    if isinstance(m, Line | Rule):
        out.line([(x, y), (x + length, y)], m.width, rgb(m.color), m.dash)
        if isinstance(m, Line) and m.marker is not None:
            _marker(out, x + length / 2, y, Points(np.array([]), np.array([]), m.marker, m.color, m.size))
    elif isinstance(m, Points):
        _marker(out, x + length / 2, y, m)
    elif isinstance(m, Band | Bars):
        out.rect((x, y - 0.35 * length / 2, x + length, y + 0.35 * length / 2), rgb(m.color), None, 0.0,
                 getattr(m, "alpha", 1.0))


def _best_place(ax: Axes, box: Box, xs: _Scale, ys: _Scale, size: tuple[float, float]) -> tuple[float, float]:
    """The corner of the legend box in the place of matplotlib's list (upper right, upper left,
    lower left, lower right, right, centre left, centre right, lower centre, upper centre,
    centre) that covers the fewest of the panel's points and line vertices, and of its notes
    (each as many as a whole line: a legend must not hide a label)."""
    px: list[np.ndarray] = []
    py: list[np.ndarray] = []
    notes: list[Box] = []
    for m in ax.marks:
        if isinstance(m, Line | Points):
            px.append(np.asarray(xs(m.x)).ravel())
            py.append(np.asarray(ys(m.y)).ravel())
        elif isinstance(m, Note):
            nx, ny = float(xs(m.x)[0]) + m.offset[0] * PT, float(ys(m.y)[0]) - m.offset[1] * PT
            notes.append((nx, ny - m.size * PT * 1.17, nx + text_width(m.text, m.size), ny))
    x, y = (np.concatenate(px), np.concatenate(py)) if px else (np.array([]), np.array([]))
    x0, y0, x1, y1 = box
    w, h = size
    pad = 5.0
    left, middle, right = x0 + pad, (x0 + x1 - w) / 2, x1 - pad - w
    upper, centre, lower = y0 + pad, (y0 + y1 - h) / 2, y1 - pad - h
    places = [(right, upper), (left, upper), (left, lower), (right, lower), (right, centre), (left, centre),
              (right, centre), (middle, lower), (middle, upper), (middle, centre)]
    counts = [int(np.sum((x >= a) & (x <= a + w) & (y >= b) & (y <= b + h)))
              + (x.size + 1) * sum(n[0] < a + w and a < n[2] and n[1] < b + h and b < n[3] for n in notes)
              for a, b in places]
    return places[int(np.argmin(counts))]


def _edges(v: np.ndarray) -> tuple[float, float]:
    """The outer edges of cells centred on the evenly spaced values ``v``."""
    half = 0.5 * (v[-1] - v[0]) / (len(v) - 1) if len(v) > 1 else 0.5
    return float(v[0] - half), float(v[-1] + half)


def _heat_limits(h: Heat) -> tuple[float, float]:
    if h.limits is not None:
        return h.limits
    finite = h.values[np.isfinite(h.values)]
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    return _nonsingular(lo, hi, False)


def _bar_ticks(h: Heat, length: float, fig: Figure) -> _Ticks:
    return _linear_ticks(*_heat_limits(h), length, True, fig.power_limits, fig.font_pt)


def _heat_image(h: Heat, box: Box) -> Image.Image:
    """The values as an image of ``box``'s size at ``SCALE``: a cell's colour the colour map's
    entry as matplotlib picks it (``floor(256·(v - lo)/(hi - lo))``, clipped), NaN white, each
    cell a block of pixels (nearest), masks hatched in black."""
    x0, y0, x1, y1 = (round(v * SCALE) for v in box)
    w, hgt = x1 - x0, y1 - y0
    lo, hi = _heat_limits(h)
    v = h.values[::-1]  # the first row at the bottom
    index = np.clip(np.floor((v - lo) / (hi - lo) * 256.0), 0, 255)
    cells = colormap(h.cmap)[np.where(np.isfinite(v), index, 0).astype(np.intp)]
    cells[~np.isfinite(v)] = 255
    image = Image.fromarray(cells, "RGB").resize((w, hgt), Image.Resampling.NEAREST)
    if h.hatches:
        period, width = HATCH_PX * SCALE, max(1, round(PT * SCALE))  # lines 1 pt wide
        x, y = np.arange(x0, x1)[None, :], np.arange(y0, y1)[:, None]
        lines = {"//": (x + y) % period < width}
        lines["xx"] = lines["//"] | ((x - y) % period < width)
        for mask, pattern in h.hatches:
            where = Image.fromarray(np.ascontiguousarray(mask[::-1], dtype=np.uint8) * 255, "L")
            hatched = np.asarray(where.resize((w, hgt), Image.Resampling.NEAREST)) & lines[pattern]
            image.paste((0, 0, 0), (0, 0), Image.fromarray(hatched.astype(np.uint8) * 255, "L"))
    return image


def _colour_bar(h: Heat, box: Box, ticks: _Ticks, limits: tuple[float, float], fig: Figure,
                out: _Backend) -> None:
    """The colour bar in ``box``; with ``extend``, a triangle of the end colours at either end."""
    lut = colormap(h.cmap)
    x0, y0, x1, y1 = box
    end = 0.05 * (y1 - y0) if h.extend else 0.0
    inner = (x0, y0 + end, x1, y1 - end)
    out.image(inner, Image.fromarray(np.ascontiguousarray(lut[::-1][:, None, :]), "RGB"))
    black = (0, 0, 0)
    if h.extend:
        mid = (x0 + x1) / 2
        for tip, base, color in ((y0, y0 + end, lut[255]), (y1, y1 - end, lut[0])):
            out.polygon([(x0, base), (mid, tip), (x1, base)], tuple(int(c) for c in color), black, 0.8)  # type: ignore[arg-type]
    out.rect(inner, None, black, 0.8)
    scale = _Scale(limits[0], limits[1], inner[3], inner[1], False)
    for t, label in zip(ticks.at, ticks.labels, strict=True):
        y = float(scale(t)[0])
        out.line([(x1, y), (x1 + TICK, y)], 0.8, black)
        out.text(x1 + TICK + PAD, y, label, ticks.size, "lm")
    if ticks.exponent:  # over the bar, moved left should it not fit on the figure
        left = min(x0, out.size[0] - 2 - text_width(ticks.exponent, fig.font_pt))
        out.text(left, y0 - _exponent_gap(fig.font_pt), ticks.exponent, fig.font_pt, "lb")
    if h.label:
        right = x1 + TICK + PAD + max(text_width(t, ticks.size) for t in ticks.labels) + 4
        out.text(right, (y0 + y1) / 2, h.label, fig.font_pt, "lm", vertical=True)


def png(fig: Figure) -> Drawn:
    """``fig`` as PNG bytes (no metadata: the same figure is the same bytes)."""
    return _draw(fig, _Png((round(fig.size_in[0] * DPI), round(fig.size_in[1] * DPI))))


def svg(fig: Figure) -> Drawn:
    """``fig`` as SVG (text as text in DejaVu Sans, heat maps as embedded PNG)."""
    return _draw(fig, _Svg((round(fig.size_in[0] * DPI), round(fig.size_in[1] * DPI))))


def message(text: str, size_in: tuple[float, float] = (5.0, 2.0)) -> Figure:
    """A small figure that says ``text`` in its middle (a figure with nothing to draw)."""
    return Figure(size_in, [], title=text, font_pt=10.0 / 1.2)
