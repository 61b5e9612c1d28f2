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

The names below are imported on first use (module ``__getattr__``): ``calibrate`` loads the
calibration report's modules, not the demo's and the plan's.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pinocal.lazy import lazy_names

# public name -> the module that defines it
_SOURCES = {
    "calibration_report": "pinocal.report.html.calibration",
    "write_calibration_report": "pinocal.report.html.calibration",
    "demo_report": "pinocal.report.html.demo",
    "write_demo_report": "pinocal.report.html.demo",
    "RELATIVE_TEXT": "pinocal.report.html.pieces",
    "VIEWS_TEXT": "pinocal.report.html.pieces",
    "table": "pinocal.report.html.pieces",
    "plan_report": "pinocal.report.html.plan",
    "write_plan_report": "pinocal.report.html.plan",
}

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

if TYPE_CHECKING:  # for type checkers and IDEs; at run time the names come from __getattr__
    from pinocal.report.html.calibration import calibration_report, write_calibration_report
    from pinocal.report.html.demo import demo_report, write_demo_report
    from pinocal.report.html.pieces import RELATIVE_TEXT, VIEWS_TEXT, table
    from pinocal.report.html.plan import plan_report, write_plan_report


__getattr__, __dir__ = lazy_names(__name__, _SOURCES, globals(), __all__)
