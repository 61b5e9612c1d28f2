"""The pieces every report page is made of: tables, figures, the page, the views in words, the
error statistics, the identifiability account and the parameter units."""

from __future__ import annotations

import base64
import html
from pathlib import Path
from typing import Any

VIEWS = ("absolute", "aligned", "relative")
STATS = ("max", "rms", "mean")
#: The three views, in words; the report shows it once, under the heading of the table that
#: first lists all three.
VIEWS_TEXT = (
    "<p>Errors of the measured frame's pose are shown in three views. <b>absolute</b>: its "
    "pose in the robot base, with the parameters the data cannot identify (such as the base "
    "offset) left at nominal; it includes what no calibration of this kind can correct. "
    "<b>aligned</b>: against the truth expressed in the identified parameters (the "
    "<i>equivalent truth</i>: same poses, unidentifiable combinations moved into the identified "
    "ones); this is what the calibration achieved. <b>relative</b>: the relative pose between "
    "every pair of configurations, which needs no base at all.</p>"
)
#: The relative view alone (held-out data have no truth to align with).
RELATIVE_TEXT = (
    "<p>The relative pose between every pair of held-out configurations, predicted by each model "
    "against measured: it needs neither the base nor the fixed frame, so it shows the arm's own "
    "kinematic error.</p>"
)


# --- HTML pieces --------------------------------------------------------------------------------


def text_of(value: Any) -> str:
    """What a person reads for a value: floats with 3 decimals, yes / no, – for None."""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if value is None:
        return "–"
    return f"{value:.3f}" if isinstance(value, float) else str(value)


def table(head: list[str], rows: list[list[Any]]) -> str:
    """An HTML table (cells as :func:`text_of`, escaped)."""

    def cell(value: Any) -> str:
        return html.escape(text_of(value))

    lines = ["<table>", "<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr>"]

    def td(value: Any) -> str:
        numeric = isinstance(value, (int, float)) and not isinstance(value, bool)
        return f"<td>{cell(value)}</td>" if numeric else f'<td class="t">{cell(value)}</td>'

    lines += ["<tr>" + "".join(td(v) for v in row) + "</tr>" for row in rows]
    return "\n".join(lines + ["</table>"])


def figure(svg: str, caption: str) -> str:
    """An inline SVG figure (:mod:`pinocal.report.charts`) with its caption."""
    return f"<figure>{svg}<figcaption>{html.escape(caption)}</figcaption></figure>"


def png_figure(path: Path, caption: str) -> str:
    """A PNG file embedded as a ``data:`` URI (the page needs nothing beside it)."""
    data = base64.b64encode(path.read_bytes()).decode()
    return (
        f'<figure><img src="data:image/png;base64,{data}" alt="{html.escape(caption)}">'
        f"<figcaption>{html.escape(caption)}</figcaption></figure>"
    )


def page(title: str, sections: list[str]) -> str:
    """The whole document."""
    return _PAGE.format(title=html.escape(title), body="\n".join(sections))


_PAGE = """<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ font: 15px/1.45 sans-serif; max-width: 1100px; margin: 2em auto; padding: 0 1em; }}
table {{ border-collapse: collapse; margin: 0.6em 0 1.2em; font-size: 13px; }}
th, td {{ border: 1px solid #ccc; padding: 2px 7px; text-align: right; }}
th {{ background: #f0f2f5; }} td.t, th:first-child {{ text-align: left; }}
img, svg {{ max-width: 100%; height: auto; }}
figure {{ margin: 1em 0; }} figcaption {{ color: #555; }}
code {{ background: #f3f3f3; padding: 0 3px; }}
</style></head>
<body>
<h1>{title}</h1>
{body}
</body></html>
"""


def stats_rows(
    label: str, reference: dict[str, dict[str, dict[str, float]]], views: tuple[str, ...] = VIEWS
) -> list[list[Any]]:
    """Rows (view, model, 6 figures) of {model: {view: ErrorStats dict}}."""
    rows = []
    for view in views:
        for model, by_view in reference.items():
            if view not in by_view:
                continue
            s = by_view[view]
            rows.append(
                [label, view, model]
                + [s.get(f"position_{k}_mm", "–") for k in STATS]
                + [s.get(f"orientation_{k}_mrad", "–") for k in STATS]
            )
    return rows


STATS_HEAD = [
    "solver",
    "view",
    "model",
    "pos max [mm]",
    "pos RMS [mm]",
    "pos mean [mm]",
    "ori max [mrad]",
    "ori RMS [mrad]",
    "ori mean [mrad]",
]


def identifiability_section(
    n_total: int, identified: list[str], dropped: dict[str, str], rank_tol: float | None
) -> str:
    """How many parameters the data identify, and why each dropped one is not."""
    tol = f", relative pivot threshold {rank_tol:g}" if rank_tol is not None else ""
    rows = [[name, reason] for name, reason in dropped.items()]
    return (
        f"<p>{len(identified)} of {n_total} parameters are identifiable (numerical rank "
        f"{len(identified)}{tol}, QR with column pivoting of the column-normalised residual "
        "Jacobian). The others are fixed at their nominal value:</p>"
        + table(["dropped parameter", "reason"], rows)
    )


#: How a parameter unit is shown: (label, factor from SI); m and rad as mm and mrad, a joint
#: compliance in micro-units per N m (per N).
DISPLAY_UNITS = {
    "m": ("mm", 1e3),
    "rad": ("mrad", 1e3),
    "rad/(N m)": ("µrad/(N m)", 1e6),
    "m/N": ("µm/N", 1e6),
}


def display_unit(unit: str) -> tuple[str, float]:
    """(label, factor) of a parameter unit in the report (:data:`DISPLAY_UNITS`)."""
    return DISPLAY_UNITS.get(unit, ("mrad", 1e3))


def parameter_rows(
    names: list[str],
    units: dict[str, str],
    estimates: dict[str, dict[str, float]],
    errors: dict[str, dict[str, float]],
    truth: dict[str, float] | None,
) -> list[list[Any]]:
    """One row per parameter: unit, truth, each estimate (± standard error) in mm / mrad."""
    rows = []
    for name in names:
        unit, k = display_unit(units[name])
        row: list[Any] = [name, unit]
        if truth is not None:
            row.append(k * truth.get(name, 0.0))
        for label, values in estimates.items():
            se = errors.get(label, {}).get(name)
            value = k * values[name]
            row.append(f"{value:.3f} ± {k * se:.3f}" if se is not None else value)
        rows.append(row)
    return rows
