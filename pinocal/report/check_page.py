"""The history page of a calibration's checks: ``DIR/checks.html`` from ``DIR/checks.jsonl``.

Self-contained (inline SVG, no script, no network): the RMS position error of each check
against its date, with the band the calibration predicts (the RMS it expects at those poses) and
the nominal robot's error, the verdict of each run and its likeliest cause in a table.
"""

from __future__ import annotations

import datetime
import html
from pathlib import Path

from pinocal.io import write_text_atomic

PAGE = "checks.html"
WIDTH, HEIGHT, MARGIN = 720, 300, 56


def write_check_page(folder: str | Path, entries: list[dict]) -> Path:
    """Write ``folder/checks.html`` from the log's ``entries``
    (:func:`pinocal.check.log.read_log`); returns its path."""
    folder = Path(folder)
    return write_text_atomic(folder / PAGE, check_page(entries, folder.name))


def check_page(entries: list[dict], title: str) -> str:
    """The page's HTML for the log ``entries`` (oldest first)."""
    rows = "\n".join(_row(e) for e in reversed(entries))
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>pinocal checks: {html.escape(title)}</title>
<style>body{{font-family:sans-serif;margin:2em;max-width:60em}}
table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:.2em .5em;text-align:right}}
td.t{{text-align:left}}.drifted{{color:#b00;font-weight:bold}}.valid{{color:#070}}</style>
</head><body>
<h1>Checks of the calibration {html.escape(title)}</h1>
<p>Each <code>pinocal check</code> re-fits only the fixed frame of new measurements with the
calibrated robot held fixed. Dots: RMS position error of the check's poses [mm] (red: drifted);
grey bars: the RMS the calibration predicts there (its covariance plus the sensor noise);
crosses: the nominal robot on the same data.</p>
{history_svg(entries)}
<table><tr><th>date (UTC)</th><th>data</th><th>poses</th><th>position RMS [mm]</th>
<th>band [mm]</th><th>nominal [mm]</th><th>&chi;&sup2; / dof</th><th>p</th><th>verdict</th>
<th>likeliest cause</th></tr>
{rows}
</table></body></html>
"""


def _row(e: dict) -> str:
    cause = e.get("cause") or {}
    verdict = str(e.get("verdict", ""))
    css = "drifted" if verdict == "drifted" else "valid"
    words = ""
    if cause:
        words = f"{cause.get('group', '')}: {cause.get('change', '')}"
        words += " (its re-fit explains the data)" if cause.get("explains") else ""
    return (
        f"<tr><td class=t>{html.escape(str(e.get('date', '')))}</td>"
        f"<td class=t>{html.escape(Path(str(e.get('data', ''))).name)}</td>"
        f"<td>{e.get('n_poses', '')}</td><td>{_num(e.get('position_rms_mm'))}</td>"
        f"<td>{_num(e.get('band_position_rms_mm'))}</td>"
        f"<td>{_num(e.get('nominal_position_rms_mm'))}</td>"
        f"<td>{_num(e.get('chi2'), 1)} / {e.get('dof', '')}</td>"
        f"<td>{_num(e.get('p_value'), 3, 'g')}</td>"
        f"<td class='{css}'>{html.escape(verdict)}</td><td class=t>{html.escape(words)}</td></tr>"
    )


def _num(value: object, digits: int = 3, style: str = "f") -> str:
    if not isinstance(value, (int, float)):
        return ""
    return f"{value:.{digits}{style}}"


def _time(entry: dict) -> float | None:
    try:
        return datetime.datetime.fromisoformat(str(entry["date"])).timestamp()
    except (KeyError, ValueError):
        return None


def history_svg(entries: list[dict]) -> str:
    """The error-against-date plot (inline SVG); a note when there is nothing to plot."""
    points = [
        (t, e)
        for e in entries
        if (t := _time(e)) is not None and isinstance(e.get("position_rms_mm"), (int, float))
    ]
    if not points:
        return "<p>(no checks logged yet)</p>"
    times = [t for t, _ in points]
    values = [e["position_rms_mm"] for _, e in points]
    values += [e.get("band_position_rms_mm") or 0.0 for _, e in points]
    top = max(values) * 1.15 or 1.0
    t0, t1 = min(times), max(times)
    span = (t1 - t0) or 1.0

    def x(t: float) -> float:
        return MARGIN + (WIDTH - 2 * MARGIN) * ((t - t0) / span if t1 > t0 else 0.5)

    def y(v: float) -> float:
        return HEIGHT - MARGIN + (2 * MARGIN - HEIGHT) * min(v / top, 1.0)

    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{HEIGHT}" '
        f'role="img" aria-label="check history">',
        f'<line x1="{MARGIN}" y1="{HEIGHT - MARGIN}" x2="{WIDTH - MARGIN}" '
        f'y2="{HEIGHT - MARGIN}" stroke="#000"/>',
        f'<line x1="{MARGIN}" y1="{MARGIN}" x2="{MARGIN}" y2="{HEIGHT - MARGIN}" stroke="#000"/>',
        f'<text x="8" y="{MARGIN - 12}" font-size="12">position RMS [mm]</text>',
    ]
    for k in range(5):
        v = top * k / 4
        parts.append(
            f'<text x="{MARGIN - 6}" y="{y(v) + 4:.1f}" font-size="11" '
            f'text-anchor="end">{v:.2g}</text>'
        )
    for t, e in points:
        band = e.get("band_position_rms_mm")
        if isinstance(band, (int, float)):
            parts.append(
                f'<rect x="{x(t) - 6:.1f}" y="{y(band):.1f}" width="12" '
                f'height="{y(0) - y(band):.1f}" fill="#ddd"/>'
            )
        nominal = e.get("nominal_position_rms_mm")
        if isinstance(nominal, (int, float)) and nominal <= top:
            parts.append(
                f'<text x="{x(t):.1f}" y="{y(nominal) + 4:.1f}" font-size="12" '
                'text-anchor="middle" fill="#777">×</text>'
            )
        colour = "#b00" if e.get("verdict") == "drifted" else "#070"
        parts.append(
            f'<circle cx="{x(t):.1f}" cy="{y(e["position_rms_mm"]):.1f}" r="4" '
            f'fill="{colour}"><title>{html.escape(str(e.get("date")))}: '
            f"{e['position_rms_mm']:.3f} mm, {html.escape(str(e.get('verdict')))}"
            "</title></circle>"
        )
    for t in sorted({t0, t1}):
        label = datetime.datetime.fromtimestamp(t, datetime.timezone.utc).strftime("%Y-%m-%d %H:%M")
        parts.append(
            f'<text x="{x(t):.1f}" y="{HEIGHT - MARGIN + 18}" font-size="11" '
            f'text-anchor="middle">{label}</text>'
        )
    parts.append("</svg>")
    return "\n".join(parts)
