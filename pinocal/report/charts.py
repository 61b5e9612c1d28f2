"""Charts as inline SVG: lines, points, error bars and bars on a linear or logarithmic y axis.

The report's figures are drawn here rather than with matplotlib: an SVG is text inside
report.html (the report stays one self-contained file, its figures searchable and sharp at any
zoom), and writing one costs about a millisecond, where importing matplotlib and rendering PNGs
cost most of a second of a ``pinocal calibrate`` run.

A figure is a grid of :class:`Panel` (axes); each holds :class:`Series` and horizontal
:class:`HLine` rules. Non-finite values are gaps; on a log axis, values <= 0 are gaps too.
"""

from __future__ import annotations

import html
import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

#: Marker shapes a series can use.
MARKERS = ("", "o", "x", "s", "*")
FONT = 'font-family="sans-serif"'
#: Average glyph width of the 11 px sans-serif font, in font sizes (for layout only).
GLYPH = 0.56


@dataclass(frozen=True)
class Series:
    """One data series.

    Attributes:
        label: Legend text ("" keeps it out of the legend).
        x: Abscissae (for a categorical panel: category indices 0..n-1).
        y: Ordinates, same length.
        colour: CSS colour.
        line: Join consecutive finite points.
        marker: One of :data:`MARKERS` ("" for none).
        yerr: Symmetric error-bar half lengths, same length as y, or None.
        bar: Draw bars from 0 (categorical panels).
        dashed: Dashed line.
    """

    label: str
    x: npt.ArrayLike
    y: npt.ArrayLike
    colour: str = "#1f77b4"
    line: bool = True
    marker: str = ""
    yerr: npt.ArrayLike | None = None
    bar: bool = False
    dashed: bool = False


@dataclass(frozen=True)
class HLine:
    """A horizontal rule across a panel at ``y`` (in the legend if ``label``)."""

    y: float
    colour: str = "#808080"
    dashed: bool = True
    label: str = ""


@dataclass(frozen=True)
class Panel:
    """One set of axes.

    Attributes:
        title: Text above the axes.
        series: What is drawn, in order.
        xlabel, ylabel: Axis texts (with their units).
        log_y: Logarithmic y axis.
        hlines: Horizontal rules.
        categories: Tick labels at x = 0..n-1 (a categorical x axis, labels turned when long).
    """

    title: str
    series: tuple[Series, ...]
    xlabel: str = ""
    ylabel: str = ""
    log_y: bool = False
    hlines: tuple[HLine, ...] = ()
    categories: tuple[str, ...] = field(default_factory=tuple)


def figure(panels: list[Panel], title: str, columns: int = 2, width: float = 540) -> str:
    """An ``<svg>`` element of ``panels`` in a grid of ``columns``, each ``width`` px wide.

    Args:
        panels: The axes, row by row.
        title: Accessible name of the figure (``<title>``, read by screen readers).
        columns: Panels per row.
        width: Width of one panel [px]; the SVG scales to the page (viewBox).
    """
    columns = max(1, min(columns, len(panels)))
    rows = [panels[i : i + columns] for i in range(0, len(panels), columns)]
    parts, top = [], 0.0
    for row in rows:
        height = max(_panel_height(p, width) for p in row)
        for i, panel in enumerate(row):
            parts.append(_panel(panel, i * width, top, width, height))
        top += height
    total = columns * width
    return (
        f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {total:.0f} {top:.0f}" '
        f'width="{total:.0f}" role="img" {FONT} font-size="11">'
        f"<title>{html.escape(title)}</title>" + "".join(parts) + "</svg>"
    )


# --- layout --------------------------------------------------------------------------------------

LEFT, RIGHT, TITLE, PLOT = 64.0, 14.0, 22.0, 210.0


def _legend_items(panel: Panel) -> list[tuple[str, str, str, bool, bool]]:
    """(label, colour, marker, line, dashed) of each labelled series and rule."""
    items = [(s.label, s.colour, s.marker, s.line or s.bar, s.dashed) for s in panel.series]
    items += [(h.label, h.colour, "", True, h.dashed) for h in panel.hlines]
    return [item for item in items if item[0]]


def _legend_rows(panel: Panel, width: float) -> list[list[tuple[str, str, str, bool, bool]]]:
    rows: list[list] = [[]]
    used, room = 0.0, width - LEFT - RIGHT
    for item in _legend_items(panel):
        size = _legend_width(item[0])
        if rows[-1] and used + size > room:
            rows.append([])
            used = 0.0
        rows[-1].append(item)
        used += size
    return [row for row in rows if row]


def _legend_width(label: str) -> float:
    return 26 + GLYPH * 11 * len(label) + 12


def _tick_room(panel: Panel) -> float:
    """Height [px] below the axes for tick labels and the x label."""
    if not panel.categories:
        return 34.0 + (14 if panel.xlabel else 0)
    longest = max(len(c) for c in panel.categories)
    turned = _turned(panel)
    text = GLYPH * 9 * longest * (math.sin(math.radians(60)) if turned else 0.0) + 12
    return max(text, 20.0) + 10 + (14 if panel.xlabel else 0)


def _turned(panel: Panel) -> bool:
    """Turn the category labels when they would not fit side by side."""
    slot = PLOT * 2.2 / max(len(panel.categories), 1)
    return any(GLYPH * 9 * len(c) > slot for c in panel.categories)


def _panel_height(panel: Panel, width: float) -> float:
    return TITLE + 16 * len(_legend_rows(panel, width)) + 6 + PLOT + _tick_room(panel)


# --- scales --------------------------------------------------------------------------------------


def _finite(values: npt.ArrayLike, log: bool) -> np.ndarray:
    a = np.asarray(values, dtype=float).ravel()
    keep = np.isfinite(a) & ((a > 0) if log else True)
    return a[keep]


def _y_extent(panel: Panel) -> tuple[float, float]:
    values = [_finite([h.y for h in panel.hlines], panel.log_y)]
    for s in panel.series:
        y = np.asarray(s.y, dtype=float)
        values.append(_finite(y, panel.log_y))
        if s.yerr is not None:
            err = np.nan_to_num(np.asarray(s.yerr, dtype=float))
            values += [_finite(y - err, panel.log_y), _finite(y + err, panel.log_y)]
        if s.bar and not panel.log_y:
            values.append(np.zeros(1))
    every = np.concatenate(values) if values else np.zeros(0)
    if not len(every):
        return (1.0, 10.0) if panel.log_y else (0.0, 1.0)
    return float(every.min()), float(every.max())


def nice_ticks(low: float, high: float, count: int = 5, integer: bool = False) -> np.ndarray:
    """About ``count`` round tick values (1, 2, 2.5, 5 × 10^k steps) covering [low, high];
    ``integer``: whole numbers only (steps 1, 2, 5 × 10^k, at least 1), for counts such as
    configuration numbers and iterations."""
    if high <= low:
        low, high = low - 0.5 * (abs(low) or 1.0), high + 0.5 * (abs(high) or 1.0)
    raw = max((high - low) / count, 1.0) if integer else (high - low) / count
    power = 10 ** math.floor(math.log10(raw))
    steps = (1, 2, 5, 10) if integer else (1, 2, 2.5, 5, 10)
    step = next(m * power for m in steps if m * power >= raw)
    first = math.floor(low / step + 1e-9) * step
    last = math.ceil(high / step - 1e-9) * step
    return np.round(np.arange(first, last + step / 2, step), 12)


def log_ticks(low: float, high: float) -> np.ndarray:
    """Tick values of a log axis covering [low, high] > 0: decades, with 2 and 5 when few."""
    lo, hi = math.floor(math.log10(low)), math.ceil(math.log10(high))
    hi = max(hi, lo + 1)
    stride = max(1, math.ceil((hi - lo) / 8))
    decades = [10.0**k for k in range(lo, hi + 1, stride)]
    if hi - lo > 2:
        return np.array(decades)
    return np.array([m * d for d in decades for m in (1, 2, 5) if m * d <= 10.0**hi])


class _Axis:
    """Maps data values to pixels along one direction."""

    def __init__(self, low: float, high: float, start: float, end: float, log: bool) -> None:
        self.log, self.start, self.end = log, start, end
        self.low, self.high = (math.log10(low), math.log10(high)) if log else (low, high)
        if self.high <= self.low:
            self.high = self.low + 1.0

    def __call__(self, value: np.ndarray | float) -> np.ndarray:
        v = np.asarray(value, dtype=float)
        if self.log:
            with np.errstate(divide="ignore", invalid="ignore"):
                v = np.where(v > 0, np.log10(np.where(v > 0, v, 1.0)), np.nan)
        return self.start + (v - self.low) / (self.high - self.low) * (self.end - self.start)


def _tick_label(value: float, log: bool) -> str:
    if log:
        exponent = math.log10(value)
        if abs(exponent - round(exponent)) < 1e-9 and not 0 <= round(exponent) <= 3:
            return f'10<tspan dy="-5" font-size="8">{round(exponent)}</tspan>'
    return html.escape(f"{value:.6g}")


# --- drawing -------------------------------------------------------------------------------------


def _panel(panel: Panel, x0: float, y0: float, width: float, height: float) -> str:
    legend = _legend_rows(panel, width)
    top = y0 + TITLE + 16 * len(legend) + 6
    left, right, bottom = x0 + LEFT, x0 + width - RIGHT, top + PLOT
    low, high = _y_extent(panel)
    if panel.log_y:
        ticks = log_ticks(low, high)
        y = _Axis(ticks[0], ticks[-1], bottom, top, log=True)
    else:
        pad = 0.04 * (high - low or abs(high) or 1.0)
        ticks = nice_ticks(low - pad, high + pad)
        y = _Axis(ticks[0], ticks[-1], bottom, top, log=False)
    x, xticks = _x_axis(panel, left, right)
    out = [
        f'<text x="{x0 + width / 2:.1f}" y="{y0 + 15:.1f}" text-anchor="middle" '
        f'font-size="12" font-weight="bold">{html.escape(panel.title)}</text>',
        _legend(legend, left, y0 + TITLE + 8),
        f'<rect x="{left:.1f}" y="{top:.1f}" width="{right - left:.1f}" height="{PLOT:.1f}" '
        'fill="white" stroke="#666"/>',
    ]
    for t in ticks:
        py = float(y(t))
        out.append(
            f'<line x1="{left:.1f}" x2="{right:.1f}" y1="{py:.1f}" y2="{py:.1f}" stroke="#ddd"/>'
        )
        out.append(
            f'<text x="{left - 4:.1f}" y="{py + 4:.1f}" text-anchor="end">'
            f"{_tick_label(t, panel.log_y)}</text>"
        )
    out += _x_ticks(panel, x, xticks, bottom)
    if panel.ylabel:
        cy = (top + bottom) / 2
        out.append(
            f'<text transform="translate({x0 + 13:.1f},{cy:.1f}) rotate(-90)" '
            f'text-anchor="middle">{html.escape(panel.ylabel)}</text>'
        )
    if panel.xlabel:
        out.append(
            f'<text x="{(left + right) / 2:.1f}" y="{y0 + height - 6:.1f}" '
            f'text-anchor="middle">{html.escape(panel.xlabel)}</text>'
        )
    for h in panel.hlines:
        if np.isfinite(py := float(y(h.y))):
            dash = ' stroke-dasharray="5,3"' if h.dashed else ""
            out.append(
                f'<line x1="{left:.1f}" x2="{right:.1f}" y1="{py:.1f}" y2="{py:.1f}" '
                f'stroke="{h.colour}"{dash}/>'
            )
    for s in panel.series:
        out.append(_series(s, x, y, panel, (right - left) / max(len(panel.categories), 1)))
    return "<g>" + "".join(out) + "</g>"


def _x_axis(panel: Panel, left: float, right: float) -> tuple[_Axis, np.ndarray]:
    if panel.categories:
        n = len(panel.categories)
        return _Axis(-0.5, n - 0.5, left, right, log=False), np.arange(n, dtype=float)
    xs = [_finite(s.x, log=False) for s in panel.series]
    every = np.concatenate(xs) if xs else np.zeros(0)
    low, high = (float(every.min()), float(every.max())) if len(every) else (0.0, 1.0)
    whole = len(every) > 0 and bool(np.all(every == np.round(every)))  # numbers of things
    ticks = nice_ticks(low, high, integer=whole)
    ticks = ticks[(ticks >= low - 1e-9) & (ticks <= high + 1e-9)] if high > low else ticks
    pad = 0.03 * (high - low or 1.0)
    return _Axis(low - pad, high + pad, left, right, log=False), ticks


def _x_ticks(panel: Panel, x: _Axis, ticks: np.ndarray, bottom: float) -> list[str]:
    out = []
    turned = bool(panel.categories) and _turned(panel)
    for i, t in enumerate(ticks):
        px = float(x(t))
        out.append(
            f'<line x1="{px:.1f}" x2="{px:.1f}" y1="{bottom:.1f}" y2="{bottom + 4:.1f}" '
            'stroke="#666"/>'
        )
        if panel.categories:
            text = html.escape(panel.categories[i])
            if turned:
                out.append(
                    f'<text transform="translate({px + 3:.1f},{bottom + 8:.1f}) '
                    f'rotate(-60)" text-anchor="end" font-size="9">{text}</text>'
                )
            else:
                out.append(
                    f'<text x="{px:.1f}" y="{bottom + 16:.1f}" text-anchor="middle" '
                    f'font-size="9">{text}</text>'
                )
        else:
            out.append(
                f'<text x="{px:.1f}" y="{bottom + 16:.1f}" text-anchor="middle">'
                f"{_tick_label(t, False)}</text>"
            )
    return out


def _legend(rows: list[list[tuple[str, str, str, bool, bool]]], left: float, top: float) -> str:
    out = []
    for r, row in enumerate(rows):
        x, y = left, top + 16 * r
        for label, colour, marker, line, dashed in row:
            if line:
                dash = ' stroke-dasharray="5,3"' if dashed else ""
                out.append(
                    f'<line x1="{x:.1f}" x2="{x + 20:.1f}" y1="{y:.1f}" y2="{y:.1f}" '
                    f'stroke="{colour}" stroke-width="2"{dash}/>'
                )
            if marker:
                out.append(_marker(marker, x + 10, y, colour))
            out.append(f'<text x="{x + 25:.1f}" y="{y + 4:.1f}">{html.escape(label)}</text>')
            x += _legend_width(label)
    return "".join(out)


def _marker(shape: str, x: float, y: float, colour: str) -> str:
    if shape == "o":
        return f'<circle cx="{x:.1f}" cy="{y:.1f}" r="3" fill="{colour}"/>'
    if shape == "s":
        return f'<rect x="{x - 3:.1f}" y="{y - 3:.1f}" width="6" height="6" fill="{colour}"/>'
    if shape == "x":
        return (
            f'<path d="M{x - 4:.1f},{y - 4:.1f}L{x + 4:.1f},{y + 4:.1f}M{x - 4:.1f},'
            f'{y + 4:.1f}L{x + 4:.1f},{y - 4:.1f}" stroke="{colour}" stroke-width="1.6"/>'
        )
    if shape == "*":
        angles = np.deg2rad(np.arange(10) * 36.0 - 90.0)
        radii = np.where(np.arange(10) % 2, 3.2, 8.0)
        points = " ".join(
            f"{x + r * math.cos(a):.1f},{y + r * math.sin(a):.1f}"
            for r, a in zip(radii, angles, strict=True)
        )
        return f'<polygon points="{points}" fill="{colour}" stroke="black" stroke-width="0.5"/>'
    raise ValueError(f"marker {shape!r} is not one of {MARKERS}")


def _series(s: Series, x: _Axis, y: _Axis, panel: Panel, slot: float) -> str:
    px = x(np.asarray(s.x, dtype=float))
    py = y(np.asarray(s.y, dtype=float))
    ok = np.isfinite(px) & np.isfinite(py)
    out = []
    if s.bar:
        base = float(y(0.0)) if not panel.log_y else y.start
        w = 0.7 * slot
        for u, v in zip(px[ok], py[ok], strict=True):
            out.append(
                f'<rect x="{u - w / 2:.1f}" y="{min(v, base):.1f}" width="{w:.1f}" '
                f'height="{abs(base - v):.1f}" fill="{s.colour}"/>'
            )
    if s.yerr is not None:
        yv, err = np.asarray(s.y, dtype=float), np.asarray(s.yerr, dtype=float)
        low, high = y(yv - err), y(yv + err)
        for u, a, b in zip(px, low, high, strict=True):
            if np.isfinite(u) and np.isfinite(a) and np.isfinite(b):
                out.append(
                    f'<path d="M{u:.1f},{a:.1f}V{b:.1f}M{u - 3:.1f},{a:.1f}H{u + 3:.1f}'
                    f'M{u - 3:.1f},{b:.1f}H{u + 3:.1f}" stroke="{s.colour}"/>'
                )
    if s.line and not s.bar:
        dash = ' stroke-dasharray="5,3"' if s.dashed else ""
        for run in _runs(ok):
            points = " ".join(f"{px[i]:.1f},{py[i]:.1f}" for i in run)
            out.append(
                f'<polyline points="{points}" fill="none" stroke="{s.colour}" '
                f'stroke-width="1.6"{dash}/>'
            )
    if s.marker:
        out += [_marker(s.marker, u, v, s.colour) for u, v in zip(px[ok], py[ok], strict=True)]
    return "".join(out)


def _runs(ok: np.ndarray) -> list[list[int]]:
    """Index runs of consecutive True values."""
    runs: list[list[int]] = []
    for i, good in enumerate(ok):
        if good and runs and runs[-1][-1] == i - 1:
            runs[-1].append(i)
        elif good:
            runs.append([i])
    return runs
