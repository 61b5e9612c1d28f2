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
``calibration`` and its ``sections`` (one per block of calibration.json), ``plan``.
"""

# ruff: noqa: F401 - the package re-exports the names its modules define
from __future__ import annotations

from pinocal.report.html.calibration import (
    _converged_text,
    _noise_text,
    calibration_figures,
    calibration_report,
    fit_quality_sections,
    resolved,
    truth_of,
    write_calibration_report,
)
from pinocal.report.html.demo import (
    demo_figures,
    demo_report,
    write_demo_report,
)
from pinocal.report.html.pieces import (
    _PAGE,
    DISPLAY_UNITS,
    RELATIVE_TEXT,
    STATS,
    STATS_HEAD,
    VIEWS,
    VIEWS_TEXT,
    display_unit,
    figure,
    identifiability_section,
    page,
    parameter_rows,
    png_figure,
    stats_rows,
    table,
    text_of,
)
from pinocal.report.html.plan import (
    plan_report,
    planned_configurations,
    write_plan_report,
)
from pinocal.report.html.sections import (
    EQUIVALENT_TEXT,
    compliance_section,
    held_out_files_section,
    selection_section,
    significance_section,
    truth_table,
)
