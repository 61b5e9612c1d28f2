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
            _or_blank(r.get("score_se_mm")),
            _or_blank(r.get("vs_chosen_mm")),
            _or_blank(r.get("vs_chosen_se_mm")),
            r["position_rms_mm"],
            "" if r["orientation_rms_mrad"] is None else r["orientation_rms_mrad"],
        ]
        for r in selection["rows"]
    ]
    unit = selection.get("unit", "mm")
    what = "reprojection" if unit == "px" else "position"
    head = [
        "error model",
        "estimated",
        f"score [{unit}]",
        f"its SE [{unit}]",
        f"minus the pick's [{unit}]",
        f"paired SE [{unit}]",
        f"{what} RMS [{unit}]",
    ]
    if all(r["orientation_rms_mrad"] is None for r in selection["rows"]):  # points, pixels
        rows = [row[:-1] for row in rows]
    else:
        head += ["orientation RMS [mrad]"]
    used = selection.get("used_for_choice") or []
    other = selection.get("not_used_for_choice")
    rule = (
        f"ties within {selection['tie_tolerance']:.0%} go to the smaller model"
        if selection.get("tie_tolerance") is not None
        else f"rule: {selection.get('rule', '')}"
    )
    return [
        f"<h2>Error-model levels on held-out data ({html.escape(how)})</h2>",
        table(head, rows),
        (
            f"<p>Used for the choice: {html.escape(', '.join(used))} (their figures are "
            "optimistic)."
            + (
                f" Not used for the choice: the pick's leave-one-configuration-out score of the "
                f"training data, {other['score_mm']:.4f} {unit}"
                + (f" ± {other['score_se_mm']:.4f}" if other.get("score_se_mm") else "")
                + ".</p>"
                if other
                else "</p>"
            )
            if used
            else ""
        ),
        f"<p>Score: {html.escape(selection['score'])}; {html.escape(rule)}. "
        + (
            f"{html.escape(selection['reason'])}</p>"
            if fitted == selection["chosen"]
            else f"The fit used {html.escape(fitted)}, as --error-model asked; this table is "
            f"for information (the pick by held-out error would be "
            f"{html.escape(selection['reason'])}).</p>"
        ),
    ]


def _or_blank(value: float | None) -> float | str:
    return "" if value is None else value


def held_out_files_section(sessions: list[dict] | None) -> list[str]:
    """Each --validate / --select-on file: its errors, the predicted band, held out or used."""
    if not sessions:
        return []
    from pinocal.report.sessions import band_words

    items = "".join(f"<li>{html.escape(band_words(s))}</li>" for s in sessions)
    return [
        "<h2>Held-out files, one by one</h2>",
        "<p>Each file's calibrated error, and the band the fit's own uncertainty and the noise "
        "predict for it (95 %). A file marked <em>used for the choice</em> chose the error model "
        "(--select-on): its figure is optimistic; the others are held out.</p>",
        f"<ul>{items}</ul>",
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
    from pinocal.fit.compliance import urdf_alone_words

    alone = urdf_alone_words(block)
    if alone:
        sections.append(f"<p><b>{html.escape(alone[0].upper() + alone[1:])}.</b></p>")
    held = [[j, why] for j, why in (block.get("held") or {}).items() if "no effect" not in why]
    if held:
        sections += ["<p>Held at 0, not compensated with:</p>", table(["joint", "why"], held)]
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
