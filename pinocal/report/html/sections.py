"""The sections of a calibration report that a block of calibration.json gets: the model
selection, the compliance, the significance of the estimates, the equivalent truth."""

from __future__ import annotations

import html
from typing import Any

from pinocal.report.html.pieces import display_unit, table


def selection_section(selection: dict | None, fitted: str | None = None) -> list[str]:
    """The ladder: held-out errors of each error-model level (and prior), and the pick.

    ``fitted``: the label of the model the fit used (the table's pick if None). A fitted model
    that is not the pick (``--error-model`` given) is marked "(fitted)", and the table is then
    for information.
    """
    if not selection:
        return []
    how = {
        "cv": f"{selection['folds']}-fold cross-validation",
        "validate": "held-out files",
        "loo": "leave-one-configuration-out",
    }.get(selection.get("protocol", ""), "held-out files")
    fitted = selection["chosen"] if fitted is None else fitted
    mark = " (chosen)" if fitted == selection["chosen"] else " (fitted)"
    rows = [
        [
            r["label"] + (mark if r["label"] == fitted else ""),
            r["n_estimated"],
            r["score_mm"],
            r["position_rms_mm"],
            "" if r["orientation_rms_mrad"] is None else r["orientation_rms_mrad"],
        ]
        for r in selection["rows"]
    ]
    unit = selection.get("unit", "mm")
    what = "reprojection" if unit == "px" else "position"
    head = ["error model", "estimated", f"score [{unit}]", f"{what} RMS [{unit}]"]
    if all(r["orientation_rms_mrad"] is None for r in selection["rows"]):  # points, pixels
        rows = [row[:-1] for row in rows]
    else:
        head += ["orientation RMS [mrad]"]
    return [
        f"<h2>Error-model levels on held-out data ({html.escape(how)})</h2>",
        table(head, rows),
        f"<p>Score: {html.escape(selection['score'])}; ties within "
        f"{selection['tie_tolerance']:.0%} go to the smaller model. "
        + (
            f"{html.escape(selection['reason'])}</p>"
            if fitted == selection["chosen"]
            else f"The fit used {html.escape(fitted)}, as --error-model asked; this table is "
            f"for information (the pick by held-out error would be "
            f"{html.escape(selection['reason'])}).</p>"
        ),
    ]


def compliance_section(block: dict | None) -> list[str]:
    """The calibrated joint compliances and the deflection gravity gives at each configuration
    (the ``compliance`` block of calibration.json)."""
    if not block:
        return []
    joints = []
    for name, entry in block["joints"].items():
        unit, k = display_unit(entry["unit"])
        se = entry["standard_error"]
        value = k * entry["value"]
        shown = f"{value:.3f} ± {k * se:.3f}" if se is not None else f"{value:.3f} (not estimated)"
        joints.append([name, unit, shown])
    payload = block.get("payload")
    carried = (
        "no payload"
        if payload is None
        else (
            f"a payload of {payload['mass']:g} kg at {payload['com']} m in {payload.get('frame')}"
        )
    )
    sections = [
        "<h2>Joint compliance under gravity</h2>",
        f"<p>The arm reaches q' = q + c ⊙ τ_g(q) at joint readings q (τ_g from the URDF's "
        f"inertias, gravity {block['gravity']} m/s², {html.escape(carried)}). The corrected URDF "
        "is geometric: use <code>pinocal compensate</code> or "
        "<code>pinocal.compliance</code> for the deflection.</p>",
        table(["joint", "unit", "compliance ± SE"], joints),
    ]
    deflection = block.get("deflection")
    if deflection:
        rows = [[k, a, b] for k, (a, b) in enumerate(deflection["per_configuration"])]
        sections += [
            f"<p>Deflection of the measured frame at each calibration configuration (its pose "
            f"with the compliance against the calibrated geometry alone): largest "
            f"{deflection['position_max_mm']:.3f} mm, {deflection['orientation_max_mrad']:.3f} "
            f"mrad; RMS {deflection['position_rms_mm']:.3f} mm.</p>",
            table(["configuration", "position [mm]", "orientation [mrad]"], rows),
        ]
    return sections


def significance_section(rows: list[dict] | None) -> list[str]:
    """Estimate, standard error and significance of each estimated parameter, with warnings."""
    if not rows:
        return []

    def scaled(row: dict, key: str) -> Any:
        value = row[key]
        return "" if value is None else display_unit(row["unit"])[1] * value

    body = [
        [
            r["name"],
            display_unit(r["unit"])[0],
            scaled(r, "estimate"),
            scaled(r, "standard_error"),
            "" if r["significance"] is None else r["significance"],
            r["warning"] or "",
        ]
        for r in rows
    ]
    head = ["parameter", "unit", "estimate", "standard error", "|estimate| / SE", "warning"]
    return [
        "<h2>Parameter significance</h2>",
        "<p>Below about 2, the data do not distinguish a parameter error from zero; an estimate "
        "beyond 20 mm or 5 deg is more likely a wrong frame or a data problem.</p>",
        table(head, body),
    ]


EQUIVALENT_TEXT = (
    "<p>The raw truth is defined only up to the combinations the measurements cannot see (the "
    "base pose, and errors that add up along an axis): a raw truth can lie many standard errors "
    "from an estimate that predicts the same poses. The estimates are therefore compared with "
    "the <b>equivalent truth</b>, the truth expressed in the identified parameters (the others "
    "at zero), fitted to the true poses at the reference configurations; it is what a perfect "
    "calibration would return. The last column, (estimate − equivalent truth) / standard error, "
    "should mostly lie within ±2.</p>"
)


def truth_table(rows: list[dict]) -> str:
    """Parameters against the truth and the equivalent truth, in mm / mrad, with the difference
    in standard errors (rows of a ``truth_comparison``)."""
    body = []
    for r in rows:
        se = r["standard_error"]
        unit, k = display_unit(r["unit"])
        estimate = k * r["estimate"]
        body.append(
            [
                r["name"],
                unit,
                k * r["truth"],
                k * r["equivalent_truth"],
                f"{estimate:.3f} ± {k * se:.3f}" if se is not None else estimate,
                "" if r["normalised_error"] is None else r["normalised_error"],
            ]
        )
    head = [
        "parameter",
        "unit",
        "truth",
        "equivalent truth",
        "estimate ± SE",
        "(estimate − equivalent) / SE",
    ]
    return table(head, body)
