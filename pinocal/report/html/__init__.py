"""report.html: what a person reads after ``pinocal demo`` or ``pinocal calibrate``.

The report states the setup, the identifiability account (what was dropped and why), tables of
the max / RMS / mean position [mm] and orientation [mrad] errors, nominal against identified, in
the absolute, aligned and relative views (:data:`VIEWS_TEXT`), the estimates against the
equivalent truth when the truth is known (:mod:`pinocal.report.truth`), and its figures.

Each report is one self-contained file: the figures are inline SVG (:mod:`pinocal.report.plots`),
drawn once each and only when shown; a PNG already in the folder (the demo's) is embedded as a
``data:`` URI. Table cells show yes / no for booleans and – for missing values, never a Python
``True`` or ``None``.

The modules: ``pieces`` (tables, figures, the page, the views in words, units), ``demo``,
``calibration`` and its ``sections`` (one per block of calibration.json), ``plan``; the package
holds the front doors (the three reports) and the texts a reader may quote, the rest stays in its
module.
"""

from __future__ import annotations

from pinocal.report.html.calibration import calibration_report, write_calibration_report
from pinocal.report.html.demo import demo_report, write_demo_report
from pinocal.report.html.pieces import RELATIVE_TEXT, VIEWS_TEXT, table
from pinocal.report.html.plan import plan_report, write_plan_report

__all__ = [
    "RELATIVE_TEXT",
    "VIEWS_TEXT",
    "calibration_report",
    "demo_report",
    "plan_report",
    "table",
    "write_calibration_report",
    "write_demo_report",
    "write_plan_report",
]
